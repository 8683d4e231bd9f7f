"""The version is written once (``src/dtclab/_version.py``): the installed metadata, the citation
file and the changelog's latest release all say the same."""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path

import dtclab

ROOT = Path(__file__).resolve().parents[1]


def test_the_package_version_is_the_installed_metadata():
    assert dtclab.__version__ == importlib.metadata.version("dtclab")


def test_the_citation_and_the_changelog_name_the_same_version():
    cff = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert re.search(r"^version: (\S+)$", cff, flags=re.M).group(1) == dtclab.__version__
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert re.search(r"^## \[([^\]]+)\]", changelog, flags=re.M).group(1) == dtclab.__version__


def test_the_command_line_prints_the_installed_version():
    from _cli import invoke

    code, out, _ = invoke("--version")
    assert code == 0 and out.strip() == f"dtclab {importlib.metadata.version('dtclab')}"
