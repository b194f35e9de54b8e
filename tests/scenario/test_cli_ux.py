"""What a user of the command line sees: ``show`` keeps the scenario file's comments and
prints short lists on one line, ``scenarios`` and ``controllers`` align their columns, and
every argument of every subcommand has a help text."""

from __future__ import annotations

import argparse

import pytest

import quadsmc
from conftest import run_cli
from quadsmc.cli.parser import _parser


# ------------------------------------------------------------------ listings' columns
@pytest.mark.parametrize("command", ["scenarios", "controllers"])
def test_listing_columns_are_aligned(command):
    """Every description starts in the same column, two spaces after the longest name
    (``model_error_minus30`` is longer than the 16 columns the list once had)."""
    rc, stdout, _ = run_cli([command])
    assert rc == 0
    lines = [line for line in stdout.splitlines() if line.strip()]
    names = [line.split()[0] for line in lines]
    width = max(map(len, names)) + 2
    for line, name in zip(lines, names):
        assert line[:width].rstrip() == name, line
        assert line[width] != " ", line  # the text starts in the column, not after it
    if command == "scenarios":
        assert names == list(quadsmc.builtin_scenarios())
        assert names.index("paper") < names.index("paper-realistic")  # sorted by name


# ------------------------------------------------------------------------- help texts
def _actions(parser: argparse.ArgumentParser, prog: str):
    """(command path, action) of every argument of ``parser`` and its subcommands."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:  # the subcommand's line in the list
                yield f"{prog} {choice.dest}", choice
            for name, sub in action.choices.items():
                yield from _actions(sub, f"{prog} {name}")
        else:
            yield prog, action


def test_every_argument_has_help():
    """Every option and positional argument of every subcommand (``-h`` aside) says what
    it is in ``--help``; every subcommand has its line in ``quadsmc --help``."""
    seen = list(_actions(_parser(), "quadsmc"))
    missing = [
        f"{prog}: {'/'.join(action.option_strings) or action.dest}"
        for prog, action in seen
        if not isinstance(action, argparse._HelpAction)
        and not (action.help and action.help.strip() and action.help != argparse.SUPPRESS)
    ]
    assert not missing, f"arguments without help: {missing}"
    progs = {prog for prog, _ in seen}
    for command in ("run", "compare", "montecarlo", "show", "tune", "animate", "errata"):
        assert f"quadsmc {command}" in progs
    assert len(seen) > 60  # the walk reached the subcommands' options


def test_montecarlo_help_names_its_arguments(capsys):
    """``quadsmc montecarlo --help`` describes SCENARIO, --runs and --out."""
    from quadsmc.cli import main

    with pytest.raises(SystemExit):
        main(["montecarlo", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "runs per controller" in out
    assert "study folder" in out
    assert "the nominal scenario" in out
