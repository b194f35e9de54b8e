"""``quadsmc compare`` cut short while it writes its folder (SIGINT: exit 130 in one line;
SIGKILL): what is there is whole, the folder never looks finished (its ``report.md`` comes
last, an earlier report is removed first), and the same command again completes it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from conftest import run_cli

ARGS = ["compare", "paper", "--controllers", "pid,asotbsmc", "--set", "solver.t_final=0.5"]


#: The comparison in a process whose second figure waits (a slow disk, say) until the signal
#: comes: on a loaded machine the process could otherwise finish before the signal is sent.
CHILD = """
import signal, sys, time
# as from a shell: Ctrl-C raises KeyboardInterrupt (a test runner may pass SIGINT ignored)
signal.signal(signal.SIGINT, signal.default_int_handler)
import quadsmc.reports.compare_report as report
from quadsmc.cli import main
save, calls = report.save_figure, []
def slow_save(*args, **kwargs):
    calls.append(1)
    if len(calls) == 2:
        time.sleep(120)
    return save(*args, **kwargs)
report.save_figure = slow_save
sys.exit(main(sys.argv[1:]))
"""


def _cut(out, sig):
    """Start the comparison into ``out`` and send ``sig`` while it writes its figures."""
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, *ARGS, "--out", str(out)],
        stderr=subprocess.PIPE,
        text=True,
        env=os.environ | {"PYTHONUNBUFFERED": "1"},
    )
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if line.startswith("figure: overlay pitch"):
            proc.send_signal(sig)
            break
    rest = proc.stderr.read()
    return proc.wait(timeout=300), "".join(lines) + rest


@pytest.mark.parametrize(
    "sig",
    [signal.SIGINT, pytest.param(signal.SIGKILL, marks=pytest.mark.slow)],  # CI runs both
    ids=["SIGINT", "SIGKILL"],
)
def test_a_comparison_cut_short_never_looks_finished(tmp_path, sig):
    out = tmp_path / "cmp"
    assert run_cli([*ARGS, "--out", str(out)])[0] == 0  # an earlier, finished comparison
    assert (out / "report.md").is_file()
    rc, err = _cut(out, sig)
    if sig == signal.SIGINT:
        errors = [line for line in err.splitlines() if line.startswith("quadsmc: error")]
        assert rc == 130 and len(errors) == 1 and "interrupted" in errors[0], err
        assert "Traceback" not in err
    else:
        assert rc == -signal.SIGKILL
    names = {p.name for p in out.iterdir()}
    assert "report.md" not in names and "report.html" not in names, names
    assert not [n for n in names if n.endswith(".part")], names  # no half-written file
    rc, _, err = run_cli([*ARGS, "--out", str(out)])
    assert rc == 0 and (out / "report.md").is_file(), err
