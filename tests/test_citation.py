"""CITATION.cff and CHANGELOG.md: present, and naming the package's own version."""

from __future__ import annotations

import re
from pathlib import Path

import quadsmc

ROOT = Path(__file__).resolve().parents[1]


def test_citation_names_the_package_version_and_the_paper():
    text = (ROOT / "CITATION.cff").read_text()
    assert re.search(r"^cff-version: 1\.2\.0$", text, re.M)
    assert re.search(rf"^version: {re.escape(quadsmc.__version__)}$", text, re.M), text
    assert "Majlesi Journal of Electrical Engineering" in text


def test_the_changelog_has_an_entry_for_this_version():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert f"## {quadsmc.__version__}" in text
