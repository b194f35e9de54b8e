"""Several ``quadsmc tune`` processes on one storage share the study: a live worker's
running trials are left alone, a dead one's are failed and enqueued again, and a gains file
is overwritten only by the study that wrote it."""

from __future__ import annotations

import datetime as dt
import os
import socket
import subprocess
import sys
from types import SimpleNamespace

import pytest

from quadsmc.core.schema import ConfigError
from quadsmc.studies.tuning import storage
from quadsmc.studies.tuning.cli import _check_own_gains


def _trial(worker, age_s=0.0):
    start = dt.datetime.now() - dt.timedelta(seconds=age_s)
    return SimpleNamespace(user_attrs={storage.WORKER: worker}, datetime_start=start)


def test_only_a_gone_workers_trials_are_abandoned():
    host = socket.gethostname()
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    ).stdout.strip()
    assert storage._abandoned(_trial(f"{host}:{dead}"))  # its process has ended
    assert not storage._abandoned(_trial(f"{host}:{os.getpid()}"))  # alive: left alone
    assert not storage._abandoned(_trial("elsewhere:1"))  # another host's, recent
    assert storage._abandoned(_trial("elsewhere:1", storage.STALE_AFTER_S + 60))
    assert storage._abandoned(SimpleNamespace(user_attrs={}, datetime_start=None))
    unnamed = SimpleNamespace(user_attrs={}, datetime_start=dt.datetime.now())
    assert not storage._abandoned(unnamed)  # a live worker may not have named it yet
    unnamed.datetime_start -= dt.timedelta(seconds=storage.UNNAMED_AFTER_S + 1)
    assert storage._abandoned(unnamed)


def test_another_hosts_trial_is_abandoned_when_its_heartbeat_stops():
    import time

    fresh = _trial("elsewhere:1", storage.STALE_AFTER_S + 60)
    fresh.user_attrs[storage.HEARTBEAT] = time.time() - 5
    assert not storage._abandoned(fresh)  # old, but it still beats: alive
    fresh.user_attrs[storage.HEARTBEAT] = time.time() - storage.GRACE_S - 1
    assert storage._abandoned(fresh)  # its beats stopped: gone


def test_a_batch_beats_on_its_trials():
    import threading

    beats = []
    seen = threading.Event()

    class Trial:
        def set_user_attr(self, key, value):
            beats.append((key, value))
            if len(beats) >= 3:
                seen.set()

    with storage.heartbeat([Trial()], every=0.01):
        assert seen.wait(10)  # the first beat at once, then one per period
    n = len(beats)
    assert all(k == storage.HEARTBEAT for k, _ in beats)
    assert [v for _, v in beats] == sorted(v for _, v in beats)
    threading.Event().wait(0.05)
    assert len(beats) == n  # stopped with the batch


def test_a_gains_file_is_overwritten_only_by_its_study(tmp_path):
    own = tmp_path / "g.toml"
    own.write_text('[controller]\nkind = "pid"\n[tuning]\nstudy_name = "s1"\nstorage = "u"\n')
    _check_own_gains(own, "s1", "u")  # its own study: a rerun rewrites it
    with pytest.raises(ConfigError, match="holds gains of another study .'s1'."):
        _check_own_gains(own, "s2", "u")
    mine = tmp_path / "notes.toml"
    mine.write_text("my = 1\n")
    with pytest.raises(ConfigError, match="not a quadsmc gains file"):
        _check_own_gains(mine, "s1", "u")


@pytest.mark.slow
def test_two_workers_share_one_study(tmp_path):
    """Two processes on one SQLite storage: both finish, the study holds at least the
    budget of complete trials and no trial is left running."""
    optuna = pytest.importorskip("optuna")
    db = "sqlite:///" + str(tmp_path / "s.db")
    argv = [
        sys.executable,
        "-m",
        "quadsmc.cli",
        "tune",
        "pid",
        "--budget",
        "8",
        "--batch",
        "2",
        "--storage",
        db,
        "--set",
        "solver.t_final=2",
        "--no-progress",
        "--fields",
        "proportional",
    ]
    procs = [
        subprocess.Popen(
            [*argv, "--out", str(tmp_path / f"g{i}.toml")],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    outs = [p.communicate(timeout=900) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    study = optuna.load_study(study_name="pid-tuning-seed0", storage=db)
    states = [t.state.name for t in study.trials]
    assert states.count("COMPLETE") >= 8 and "RUNNING" not in states, states
