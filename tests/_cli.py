"""Helpers of the command-line tests: run a command in this process, list a directory tree."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from typer.testing import CliRunner

from dtclab.edge.cli import app

#: A short run (about 150 periods) with the default scenario otherwise.
SHORT = ["--set", "operation.duration=0.02", "--set", "operation.settle=0.01"]


def invoke(*args: str) -> tuple[int, str, list[str]]:
    """``dtclab ARGS`` in this process: (exit code, stdout, the non-empty lines of stderr)."""
    res = CliRunner().invoke(app, [str(a) for a in args])
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise res.exception
    return res.exit_code, res.stdout, [ln for ln in res.stderr.splitlines() if ln.strip()]


def tree(root: "str | Path") -> dict[str, str]:
    """Every entry under ``root`` (hidden ones too), relative path -> content digest of a file,
    ``dir`` for a directory, ``link -> target`` for a symbolic link."""
    root = Path(root)
    out = {}
    for base, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(base) / name
            rel = p.relative_to(root).as_posix()
            if p.is_symlink():
                out[rel] = f"link -> {os.readlink(p)}"
            elif p.is_dir():
                out[rel] = "dir"
            else:
                out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def leftovers(root: "str | Path") -> list[str]:
    """Staging directories and files of dtclab anywhere under ``root`` (none may be left)."""
    return [p for p in tree(root) if p.rsplit("/", 1)[-1].endswith((".partial", ".old"))]
