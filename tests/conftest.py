"""Shared fixtures: the reproduced studies are run once per session and reused."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest


def pytest_sessionstart(session):
    """Start ``tests/_warmup.py`` (kernels later tests need, compiled on the other core)."""
    if os.environ.get("DTCLAB_NO_WARMUP") != "1":
        session.config.dtclab_warmup = subprocess.Popen(
            [sys.executable, str(Path(__file__).with_name("_warmup.py"))],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def pytest_sessionfinish(session, exitstatus):
    warmup = getattr(session.config, "dtclab_warmup", None)
    if warmup is not None and warmup.poll() is None:
        warmup.kill()
    if warmup is not None:
        warmup.wait()


@pytest.fixture(scope="session")
def reproduced(tmp_path_factory):
    """``dtclab reproduce`` into a temporary directory: (directory, {study: summary})."""
    from dtclab.studies import STUDIES

    out = tmp_path_factory.mktemp("reproduce")
    return out, {name: mod.run(out) for name, mod in STUDIES.items()}
