"""Write a result directory whole or not at all.

Files are written into a fresh sibling directory; only when everything is written is it renamed
onto the target (an existing target is moved aside first and removed afterwards). A crash or an
error mid-way leaves the previous contents — or nothing — never a half-written directory.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import secrets
import shutil
from pathlib import Path
from typing import Any, Callable, Iterator

from .errors import DtclabInputError


#: Every result directory dtclab writes carries this marker; only such directories are replaced.
MARKER = ".dtclab"


def check_replaceable(target: Path, key: str = "--out") -> None:
    """Refuse to overwrite anything dtclab did not write: a file, or a non-empty directory
    without the marker (a typo in ``--out`` must never delete someone's work)."""
    if target.exists() and not target.is_dir():
        raise DtclabInputError(key, f"{target} is a file, not a directory")
    check_parents(target, key)
    if target.is_dir() and any(target.iterdir()) and not (target / MARKER).is_file():
        raise DtclabInputError(key, f"{target} exists and was not written by dtclab (no {MARKER} marker); "
                               "choose another directory or remove it")


def check_parents(target: Path, key: str = "--out") -> None:
    """The nearest existing parent of ``target`` must be a directory (not a file)."""
    for parent in target.parents:
        if parent.exists():
            if not parent.is_dir():
                raise DtclabInputError(key, f"{parent} is a file: {target} cannot be created inside it")
            return


def mark(directory: Path, kind: str) -> None:
    """Write the marker that identifies ``directory`` as a dtclab result of ``kind``."""
    (directory / MARKER).write_text(json.dumps({"kind": kind}) + "\n", encoding="utf-8")


def _fresh_sibling(target: Path, create: Callable[[Path], None]) -> Path:
    """A new hidden ``.partial`` sibling of ``target``, made by ``create`` (which fails with
    ``FileExistsError`` on a taken name) with the permissions the umask gives any new file or
    directory (``tempfile``'s would be private, 0600 / 0700, and the result would keep them)."""
    while True:
        path = target.with_name(f".{target.name}.{secrets.token_hex(6)}.partial")
        try:
            create(path)
            return path
        except FileExistsError:
            continue


@contextlib.contextmanager
def atomic_directory(target: "str | Path", kind: str = "result") -> Iterator[Path]:
    """Yield a staging directory that replaces ``target`` when the block succeeds.

    Raises
    ------
    DtclabInputError
        ``target`` is a file, or a non-empty directory that dtclab did not write.
    """
    target = Path(target).resolve()
    check_replaceable(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    stage = _fresh_sibling(target, os.mkdir)
    try:
        yield stage
        mark(stage, kind)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    old = None
    if target.exists():
        old = target.with_name(f".{target.name}.old-{os.getpid()}")
        if old.exists():
            shutil.rmtree(old)
        target.rename(old)
    stage.rename(target)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def atomic_file(target: "str | Path") -> Iterator[Path]:
    """Yield a temporary path next to ``target`` that replaces it when the block succeeds (and is
    removed when it fails): readers see the old file or the whole new one, never a part."""
    tmp = _fresh_sibling(Path(target), lambda p: os.close(os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)))
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def json_ready(value: Any) -> Any:
    """Replace non-finite floats by None and numpy scalars by Python numbers, recursively."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        try:
            value = value.item()
        except (TypeError, ValueError):
            pass
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: "str | Path", data: Any) -> None:
    """Write ``data`` as indented, strictly valid JSON (no NaN/Infinity)."""
    Path(path).write_text(json.dumps(json_ready(data), indent=2, allow_nan=False) + "\n", encoding="utf-8")
