"""The multi-machine recipe of docs/cluster.md, run on this machine: a ``dask scheduler`` and
a ``dask worker`` started by their own commands (TCP between separate processes, as between
machines), then ``quadsmc montecarlo --scheduler-file``; and the refusal of a worker that
runs other software than the client."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import run_cli

distributed = pytest.importorskip("distributed")

BIN = Path(sys.executable).parent
ARGS = ["paper", "--runs", "6", "--chunk", "3", "--set", "solver.t_final=0.5", "-q"]


def _dask(*argv, log, env=None):
    """A ``dask`` command of the recipe, in its own process group."""
    return subprocess.Popen(
        [str(BIN / "dask"), *argv],
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
        env=None if env is None else {**os.environ, **env},
    )


@pytest.mark.slow
def test_scheduler_and_worker_commands_run_a_study_as_this_process_does(tmp_path):
    """The recipe's three commands (two single-thread workers under one ``dask worker``, as
    docs/cluster.md starts one per core): the store written through the cluster holds the
    runs, statuses and metrics that the same study stores in this process, value for
    value."""
    if shutil.which("dask", path=str(BIN)) is None:
        pytest.skip("the dask command is not installed beside this interpreter")
    from test_montecarlo import _assert_same_store, _sorted_store

    sched = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.log", "w")  # noqa: SIM115 - closed below
    procs = [
        _dask("scheduler", "--scheduler-file", str(sched), "--port", "0", "--no-dashboard", log=log)
    ]
    try:
        deadline = time.time() + 60
        while not sched.exists() and time.time() < deadline:
            time.sleep(0.1)
        assert sched.exists(), (tmp_path / "dask.log").read_text()
        procs.append(
            _dask(
                "worker",
                "--scheduler-file",
                str(sched),
                "--nworkers",
                "2",
                "--nthreads",
                "1",
                "--no-dashboard",
                log=log,
                env={"NUMBA_NUM_THREADS": "1"},  # docs/cluster.md: one core per worker
            )
        )
        with distributed.Client(scheduler_file=str(sched), timeout=30) as client:
            client.wait_for_workers(2, timeout=120)
        rc, _, err = run_cli(
            ["montecarlo", *ARGS, "--scheduler-file", str(sched), "--out", str(tmp_path / "c")]
        )
        assert rc == 0, err + (tmp_path / "dask.log").read_text()
    finally:
        for p in procs[::-1]:
            os.killpg(p.pid, 15)
            p.wait(timeout=30)
        log.close()
    rc, _, err = run_cli(["montecarlo", *ARGS, "--out", str(tmp_path / "here")])
    assert rc == 0, err
    a, b = _sorted_store(tmp_path / "here"), _sorted_store(tmp_path / "c")
    assert list(b["run"]) == list(range(6))
    _assert_same_store(a, b)


def test_a_missing_scheduler_file_is_one_line_and_nothing_is_written(tmp_path):
    out = tmp_path / "x"
    rc, _, err = run_cli(["montecarlo", *ARGS, "--scheduler-file", "nope.json", "--out", str(out)])
    assert rc == 2 and "--scheduler-file 'nope.json' does not exist" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()
    rc, _, err = run_cli(
        ["montecarlo", *ARGS, "--scheduler-file", "a", "--local-cluster", "2", "--out", str(out)]
    )
    assert rc == 2 and "--scheduler-file and --local-cluster" in err and not out.exists()


def _workers_report(monkeypatch, **other):
    """Make the workers of a cluster of threads in this process report ``other`` software
    entries (the client, on the main thread, its own); returns the real `worker_software`."""
    from quadsmc.studies.montecarlo import dask_workers

    real = dask_workers.worker_software

    def reported():
        got = real()
        return got if threading.current_thread() is threading.main_thread() else {**got, **other}

    monkeypatch.setattr(dask_workers, "worker_software", reported)
    return real


def _thread_cluster():
    return distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    )


def test_a_worker_with_other_software_is_refused_before_anything_is_written(tmp_path, monkeypatch):
    """A worker whose numba differs from the client's: ``quadsmc montecarlo`` exits 2 with
    one line naming the worker and both versions, and writes nothing; through the Python
    API `run_study` raises ConfigError before the store is opened. (A cluster of threads
    in this process, whose workers report another numba.)"""
    from test_montecarlo import _study

    from quadsmc.core.schema import ConfigError
    from quadsmc.studies.montecarlo import run_study

    _workers_report(monkeypatch, numba="0.1.0")
    with _thread_cluster() as cluster, distributed.Client(cluster) as client:
        out = tmp_path / "cli"
        rc, _, err = run_cli(
            ["montecarlo", *ARGS, "--scheduler", cluster.scheduler_address, "--out", str(out)]
        )
        assert rc == 2, err
        assert "quadsmc: error: Dask worker " in err and "numba 0.1.0 (this process: " in err
        assert len(err.strip().splitlines()) == 1 and not out.exists()
        with pytest.raises(ConfigError, match="runs other software"):
            run_study(_study(runs=4, chunk=2), tmp_path / "api", progress=False, client=client)
        assert not (tmp_path / "api").exists()


def test_a_worker_joining_with_other_software_has_no_chunk_stored(tmp_path, monkeypatch):
    """The check of each chunk as it comes back (a worker that joined after the start):
    the first chunk from a worker with other software raises before it is stored, and the
    chunks not stored are cancelled."""
    from test_montecarlo import _study

    from quadsmc.core.schema import ConfigError
    from quadsmc.studies.montecarlo import dask_workers, run_study

    real = _workers_report(monkeypatch, numpy="0.0.1")
    monkeypatch.setattr(dask_workers, "check_workers", lambda client: real())
    with _thread_cluster() as cluster, distributed.Client(cluster) as client:
        out = tmp_path / "s"
        with pytest.raises(ConfigError, match="numpy 0.0.1"):
            run_study(_study(runs=4, chunk=2), out, progress=False, client=client)
    assert not list((out / "runs").rglob("*.parquet"))
