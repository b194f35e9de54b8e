"""The project's tools stay in step with the code they act on."""

from pathlib import Path

from conftest import load_tool as _tool

ROOT = Path(__file__).resolve().parents[1]


def test_every_mutant_applies_once_and_names_tests_that_exist():
    """Each mutant's text occurs exactly once in its file (a reformatted line would make
    the mutant silently vanish) and every test file it names exists."""
    mutants = _tool("mutants")
    listed = mutants.load_mutants()  # raises on a find that is not exactly once
    assert len(listed) >= 25
    for m in listed:
        for t in m["tests"]:
            assert (ROOT / t.split("::")[0]).is_file(), (m["id"], t)
