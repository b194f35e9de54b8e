"""Faults of the machine, not of the input: an unwritable or full output path, a truncated
result, a derived signal that overflows. Each ends in one line (exit 1 for the machine's
faults, 2 for a bad input file) and leaves nothing half-written that looks whole."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import quadsmc
from quadsmc.cli import main
from quadsmc.sim.result import _finite_only

SHORT = ["--quick", "--set", "solver.t_final=0.3"]


def _one_line(err: str) -> str:
    """The one error line of stderr (progress lines aside), and no traceback."""
    lines = [line for line in err.strip().splitlines() if line.startswith("quadsmc: error")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_out_under_a_file_is_one_line(tmp_path, capsys):
    (tmp_path / "file").write_text("mine\n")
    code = main(["run", "paper", *SHORT, "--out", str(tmp_path / "file" / "sub")])
    line = _one_line(capsys.readouterr().err)
    assert code == 1 and "Not a directory" in line and "file" in line
    assert (tmp_path / "file").read_text() == "mine\n"  # the user's file untouched


def test_out_on_a_read_only_filesystem_is_one_line(capsys):
    if os.access("/proc", os.W_OK) and os.path.exists("/proc/self"):
        target = "/proc/quadsmc-cannot-write-here/out"
    else:
        pytest.skip("no read-only filesystem to write into")
    code = main(["run", "paper", *SHORT, "--out", target])
    _one_line(capsys.readouterr().err)
    assert code in (1, 2)  # 2: the path cannot be made (a bad --out); 1: it cannot be written


@pytest.mark.slow  # a process of its own: it compiles the kernel before its first write
def test_a_full_disk_is_one_line(tmp_path):
    """ENOSPC from a 64 KiB tmpfs (where this machine lets the test mount one)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)], capture_output=True
    )
    if mounted.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "quadsmc.cli", "run", "paper", *SHORT, "--out", str(disk / "r")],
            capture_output=True,
            text=True,
            timeout=600,
        )
        line = _one_line(proc.stderr)
        assert proc.returncode == 1 and "No space left on device" in line, proc.stderr
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)


def test_truncated_result_is_named_in_one_line(tmp_path, capsys):
    r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.2"]))
    r.save(tmp_path, formats=("npz",))
    npz = tmp_path / "result.npz"
    npz.write_bytes(npz.read_bytes()[:2000])
    assert main(["metrics", str(tmp_path)]) == 2
    assert "result.npz is truncated or corrupt" in _one_line(capsys.readouterr().err)


def test_a_signal_that_overflows_ends_the_result_before_it():
    """A derived signal that is not finite (the states within their limits): the result
    stops at the sample before it and says which signal and when."""
    t = np.linspace(0.0, 1.0, 11)
    signals = {"roll": np.zeros(11), "V2": np.where(t < 0.55, 1.0, np.inf)}
    t2, s2, status, message = _finite_only(t, signals, "ok", "")
    assert t2.size == 6 and all(v.size == 6 for v in s2.values())
    assert status == "diverged" and "V2 is not finite at t = 0.6000 s" in message
    assert all(np.isfinite(v).all() for v in s2.values())
    same = _finite_only(t, {"roll": np.zeros(11)}, "ok", "")
    assert same[0].size == 11 and same[2] == "ok"


def test_a_finished_variant_with_a_truncated_result_is_run_again(tmp_path, monkeypatch):
    """A variant folder whose ``complete.json`` is intact but whose ``result.npz`` was cut
    short is not reused: the rerun simulates it again."""
    import json

    from quadsmc.reports import run as run_module

    s = quadsmc.load_scenario("paper", ["solver.t_final=0.2"])
    run_module._write_run(quadsmc.simulate(s), tmp_path, {"whole run": (0.0, 0.2)}, False)
    marker = tmp_path / "complete.json"
    done = json.loads(marker.read_text()) | {"git_commit": "0123abc"}
    marker.write_text(json.dumps(done))
    monkeypatch.setattr(run_module, "git_commit", lambda: "0123abc")  # a clean checkout
    assert run_module._finished(tmp_path, s) is not None  # whole: reused
    npz = tmp_path / "result.npz"
    npz.write_bytes(npz.read_bytes()[:1000])
    assert run_module._finished(tmp_path, s) is None  # truncated: run again
