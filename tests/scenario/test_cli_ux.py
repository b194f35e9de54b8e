"""What a user of the command line sees: ``show`` keeps the scenario file's comments and
prints short lists on one line, ``scenarios`` and ``controllers`` align their columns, and
every argument of every subcommand has a help text."""

from __future__ import annotations

import argparse
import re
from importlib import resources

import pytest

import quadsmc
from conftest import run_cli
from quadsmc.cli.parser import _parser


# ----------------------------------------------------------------------------- show
def _show(tmp_path, *argv):
    """``quadsmc show ARGV``'s text, and the scenario it loads back to."""
    rc, stdout, err = run_cli(["show", *argv])
    assert rc == 0, err
    path = tmp_path / "shown.toml"
    path.write_text(stdout)
    return stdout, quadsmc.load_scenario(str(path))


def test_show_keeps_the_files_comments_and_short_lists_on_one_line(tmp_path):
    """``quadsmc show paper`` prints every comment line of paper.toml (its ASSUMPTIONs, as
    the tutorial says) with the fields they are about, a four-element list on one line, and
    loads back to the paper scenario."""
    text, back = _show(tmp_path, "paper")
    assert back == quadsmc.load_scenario("paper")
    source = (resources.files("quadsmc.scenario.builtin") / "paper.toml").read_text()
    comments = [line.strip() for line in source.splitlines() if line.strip().startswith("#")]
    lines = text.splitlines()
    assert sum("ASSUMPTION" in c for c in comments) >= 10
    for c in comments:
        assert c in lines, c
    # a comment stays above its field, a trailing one on its field's line
    i = lines.index("# ASSUMPTION: u(0) = hover thrust at the initial attitude, zero torques.")
    assert lines[i + 1] == 'initial_control = "hover"'
    assert "t_final = 40.0      # ASSUMPTION: 10 s after the return begins" in lines
    assert "gamma = [0.6, 0.6, 0.6, 0.6]" in lines
    assert not [line for line in lines if re.fullmatch(r"\s+-?[0-9.e+-]+,", line)]
    assert len(lines) < 270  # 328 with a line per list element
    assert "adaptation_threshold = 0.05" in lines  # the defaults are written out too
    assert "# not in the scenario file (the defaults):" in lines


def test_show_marks_overrides_with_the_files_value(tmp_path):
    """``--set`` fields appear with their new values, marked, the file's value named."""
    text, back = _show(
        tmp_path,
        "paper",
        "--set",
        "solver.dt=5e-4",
        "--set",
        "disturbance.3.amplitude=10",
        "--set",
        "plant.mass=0.8",
    )
    assert back == quadsmc.load_scenario(
        "paper", ["solver.dt=5e-4", "disturbance.3.amplitude=10", "plant.mass=0.8"]
    )
    lines = text.splitlines()
    assert "dt = 0.0005  # --set (the scenario file: 2.5e-4)" in lines
    assert "amplitude = 10.0  # --set (the scenario file: 20.0)" in lines
    assert "mass = 0.8  # --set" in lines
    assert lines[0].startswith("# the vehicle differs from the controller's design model")
    # the file's comment on the step stays above it
    assert lines.index("dt = 0.0005  # --set (the scenario file: 2.5e-4)") - 1 == next(
        i for i, line in enumerate(lines) if line.startswith("# dt -> 0 (the step-size")
    )


@pytest.mark.parametrize("name", sorted(quadsmc.builtin_scenarios()))
def test_show_round_trips_every_builtin(name, tmp_path):
    """Every built-in scenario (most ``extends`` another) shows as one whole text, with its
    own file's comments and its bases', that loads back to the same scenario."""
    text, back = _show(tmp_path, name)
    assert back == quadsmc.load_scenario(name)
    assert "could not be kept" not in text
    assert "extends" not in [line.split(" ")[0] for line in text.splitlines()]
    source = (resources.files("quadsmc.scenario.builtin") / f"{name}.toml").read_text()
    own = [line.strip() for line in source.splitlines() if line.strip().startswith("#")]
    for c in own:
        assert c in text.splitlines(), c


def test_show_of_a_file_with_an_odd_layout(tmp_path):
    """A user's file with ``extends``, dotted keys, an inline table, a multi-line array
    with comments inside, a scalar for a per-channel field and a comment at its end: the
    text loads back equal, its comments kept."""
    path = tmp_path / "odd.toml"
    path.write_text(
        "# my file: a short paper run\n"
        'extends = "paper"  # the base\n'
        'name = "odd"\n'
        "solver.t_final = 2.0  # short\n"
        "report.metrics_window = [0.0, 2.0]\n"
        "initial = {roll = 0.2}\n"
        "disturbance = []   # none at all\n"
        "\n"
        "[controller]\n"
        "gamma = 0.7   # one number: every channel\n"
        "alpha = [\n    10.0,  # roll\n    2.0,\n    2.0,\n    3.0,\n]\n"
        "# a comment at the end\n"
    )
    text, back = _show(tmp_path, str(path), "--set", "controller.beta=[1,2,3,4]")
    assert back == quadsmc.load_scenario(str(path), ["controller.beta=[1,2,3,4]"])
    lines = text.splitlines()
    assert lines[1] == "# my file: a short paper run"
    assert '# extends = "paper" (merged in: this text is the whole scenario; the base), ' in (
        lines[3] + " "
    )
    assert "t_final = 2.0  # short" in lines
    assert "disturbance = []   # none at all" in lines
    assert "gamma = [0.7, 0.7, 0.7, 0.7]   # one number: every channel" in lines
    assert "    10.0,  # roll" in lines  # an array as written, when its value is unchanged
    assert "beta = [1.0, 2.0, 3.0, 4.0]  # --set (the scenario file: [2.0, 2.0, 2.0, 20.0])" in (
        lines
    )
    assert lines[-1] == "# a comment at the end"
    assert "[[disturbance]]" not in lines


def test_show_writes_long_arrays_one_element_a_line():
    """An array longer than a line gets a line per element, short ones stay inline."""
    from quadsmc.scenario.commented import _render

    assert _render([1.0, 2.0]) == "[1.0, 2.0]"
    long = _render([0.123456789] * 12, indent=10)
    assert long.splitlines()[0] == "[" and long.splitlines()[1] == "    0.123456789,"
    assert _render([[1, 2], [3, 4]]) == "[[1, 2], [3, 4]]"
    assert _render({"a": 1, "b c": "x"}) == '{a = 1, "b c" = "x"}'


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


# ------------------------------------------------------------------- shell completion
def test_argcomplete_marker_and_scenario_completer(tmp_path, monkeypatch):
    """The console script's module carries argcomplete's marker in its first 1024 bytes
    (global completion looks for it there); scenario arguments complete to built-in names
    and .toml files."""
    import quadsmc.cli
    from quadsmc.cli.parser import complete_scenario

    with open(quadsmc.cli.__file__, "rb") as fh:
        assert b"PYTHON_ARGCOMPLETE_OK" in fh.read(1024)
    (tmp_path / "pap_mine.toml").write_text('extends = "paper"\n')
    (tmp_path / "pap_notes.txt").write_text("")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "s.toml").write_text("")
    monkeypatch.chdir(tmp_path)
    assert complete_scenario("pap") == ["paper", "paper-realistic", "pap_mine.toml"]
    assert complete_scenario("su") == ["sub/"]
    assert complete_scenario("sub/") == ["sub/s.toml"]
    scenario_actions = [
        a for _, a in _actions(_parser(), "quadsmc") if getattr(a, "dest", "") == "scenario"
    ]
    assert len(scenario_actions) >= 6  # run, compare, montecarlo, errata, show, tune
    assert all(getattr(a, "completer", None) is complete_scenario for a in scenario_actions)


def test_shell_completion_answers_through_argcomplete(tmp_path):
    """With argcomplete installed, the completion protocol (what ``register-python-
    argcomplete quadsmc`` sets up) completes commands, options and scenario names."""
    pytest.importorskip("argcomplete")
    import os
    import subprocess
    import sys

    def complete(line: str) -> list:
        out = tmp_path / "completions"
        env = os.environ | {
            "_ARGCOMPLETE": "1",
            "_ARGCOMPLETE_STDOUT_FILENAME": str(out),
            "COMP_LINE": line,
            "COMP_POINT": str(len(line)),
        }
        p = subprocess.run(
            [sys.executable, "-m", "quadsmc.cli"],
            env=env,
            cwd=tmp_path,
            capture_output=True,
            timeout=120,
        )
        assert p.returncode == 0, p.stderr
        return sorted(w.strip() for w in out.read_text().split("\v"))

    assert complete("quadsmc mo") == ["montecarlo"]
    assert complete("quadsmc show pap") == ["paper", "paper-realistic"]
    assert "--runs" in complete("quadsmc montecarlo paper --r")
