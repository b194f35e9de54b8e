"""Output folders (`quadsmc.core.outdir`): one writer at a time, a folder quadsmc owns, and
a run's figures are its own."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest

from quadsmc.cli import main
from quadsmc.core.outdir import LOCK, OWNER, claim
from quadsmc.core.schema import ConfigError


def test_a_second_writer_is_refused_and_a_killed_one_leaves_no_lock(tmp_path):
    out = tmp_path / "out"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            textwrap.dedent(
                f"""
                import sys, time
                from quadsmc.core.outdir import claim
                with claim({str(out)!r}, "run"):
                    print("held", flush=True)
                    time.sleep(60)
                """
            ),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(ConfigError, match="being written by another quadsmc process"):
            with claim(out, "run"):
                pass
    finally:
        holder.kill()  # SIGKILL: the system drops its lock
        holder.wait()
    with claim(out, "run") as held:  # not stuck
        assert (held / LOCK).exists()


def test_a_folder_of_the_users_is_refused_unless_forced(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine\n")
    code = main(["run", "paper", "--quick", "--set", "solver.t_final=0.2", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "holds files quadsmc did not write (notes.txt)" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]  # nothing written
    with claim(tmp_path, "run", force=True):
        pass
    assert (tmp_path / "notes.txt").read_text() == "mine\n"


def test_another_commands_folder_is_refused(tmp_path):
    with claim(tmp_path, "compare"):
        pass
    assert json.loads((tmp_path / OWNER).read_text()) == {"command": "compare"}
    with pytest.raises(ConfigError, match="written by 'quadsmc compare', not 'quadsmc run'"):
        with claim(tmp_path, "run"):
            pass
    with claim(tmp_path, "compare"):  # the same command writes it again
        pass


def test_a_folder_from_an_earlier_quadsmc_is_its_own(tmp_path):
    (tmp_path / "complete.json").write_text("{}")
    (tmp_path / "result.npz").write_bytes(b"")
    with claim(tmp_path, "run"):
        pass


@pytest.mark.slow
def test_a_runs_figures_are_its_own(tmp_path):
    """A PID run written where the proposed controller's run was keeps none of the
    latter's figures (sliding surfaces, k_hat)."""
    import quadsmc
    from quadsmc.reports.run import _write_run

    s = quadsmc.load_scenario("paper", ["solver.t_final=0.3"])
    _write_run(quadsmc.simulate(s), tmp_path, {"whole run": (0.0, 0.3)})
    before = {p.name for p in (tmp_path / "figures").iterdir()}
    pid = s.with_controller({"kind": "pid"})
    _write_run(quadsmc.simulate(pid), tmp_path, {"whole run": (0.0, 0.3)})
    after = {p.name for p in (tmp_path / "figures").iterdir()}
    assert after < before and after, (before, after)


def test_a_quick_rerun_leaves_no_variant_of_the_full_run(tmp_path):
    """The variant folders of an earlier full run (``acceleration-*``, ``realistic``) do not
    stay beside a ``--quick`` rerun's results; a folder that is not a finished quadsmc run
    is left alone."""
    for name in ("acceleration-estimated", "realistic"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "complete.json").write_text("{}")
    (tmp_path / "acceleration-mine").mkdir()  # no complete.json: not a finished run
    (tmp_path / "complete.json").write_text("{}")  # an earlier run's folder
    code = main(["run", "paper", "--quick", "--set", "solver.t_final=0.2", "--out", str(tmp_path)])
    assert code == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert "acceleration-estimated" not in names and "realistic" not in names, names
    assert "acceleration-mine" in names and "report.md" in names
