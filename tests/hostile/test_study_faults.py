"""Faults during a Monte Carlo study: a chunk file truncated or altered after it was written
is found by its recorded checksum (named on reading, run again on resuming), and a full
disk mid-study is one line that leaves the finished chunks whole for the rerun."""

from __future__ import annotations

import errno

import pytest

import quadsmc
from conftest import run_cli
from quadsmc.studies import montecarlo
from quadsmc.studies.montecarlo import Study, load_study, parse_vary, run_study
from quadsmc.studies.montecarlo.store import chunk_fault

SHORT = ["solver.t_final=0.5", "report.metrics_window=[0.0, 0.5]"]


def _study():
    s = quadsmc.load_scenario("paper", SHORT)
    return Study(s, (parse_vary("plant.mass=±10%"),), 6, ("pid",), seed=3, chunk=2)


@pytest.mark.parametrize("damage", ["truncate", "flip", "checksum lost"])
def test_a_damaged_chunk_is_named_then_run_again(tmp_path, damage):
    out = tmp_path / "s"
    run_study(_study(), out, progress=False)
    reference = load_study(out).sort_values("run").reset_index(drop=True)
    chunk = out / "runs" / "pid" / "chunk-00001.parquet"
    data = chunk.read_bytes()
    if damage == "truncate":
        chunk.write_bytes(data[: len(data) // 2])
    elif damage == "flip":
        i = len(data) // 3
        chunk.write_bytes(data[:i] + bytes([data[i] ^ 0x40]) + data[i + 1 :])
    else:  # a store from before checksums: the footer must still read
        chunk.with_name(chunk.name + ".sha256").unlink()
        chunk.write_bytes(data[:-20])
    assert chunk_fault(chunk)
    with pytest.raises(quadsmc.ConfigError, match=r"chunk-00001\.parquet is corrupt"):
        load_study(out)
    notes = []
    assert run_study(_study(), out, progress=False, log=notes.append)["chunks_run"] == 1
    assert any("chunk-00001.parquet is corrupt" in n for n in notes), notes
    again = load_study(out).sort_values("run").reset_index(drop=True)
    assert again.equals(reference)
    assert chunk_fault(chunk) is None


def test_a_whole_chunk_has_no_fault(tmp_path):
    run_study(_study(), tmp_path, progress=False)
    chunks = sorted((tmp_path / "runs" / "pid").glob("chunk-*.parquet"))
    assert len(chunks) == 3 and all(chunk_fault(c) is None for c in chunks)


def test_a_full_disk_mid_study_is_one_line_and_the_rerun_finishes(tmp_path, monkeypatch):
    real = montecarlo._write_parquet
    writes = []

    def full_disk(path, rows):
        writes.append(path.name)
        if len(writes) == 2:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, rows)

    monkeypatch.setattr(montecarlo, "_write_parquet", full_disk)
    argv = ["montecarlo", "paper", "--runs", "6", "--chunk", "2", "--controllers", "pid"]
    argv += ["--vary", "plant.mass=±10%", "--seed", "3", "--out", str(tmp_path / "s")]
    for item in SHORT:
        argv += ["--set", item]
    rc, _, err = run_cli(argv)
    errors = [line for line in err.splitlines() if line.startswith("quadsmc: error")]
    assert rc == 1 and len(errors) == 1 and "No space left on device" in errors[0], err
    assert "Traceback" not in err
    stored = sorted((tmp_path / "s" / "runs" / "pid").glob("chunk-*.parquet"))
    assert [p.name for p in stored] == ["chunk-00000.parquet"]
    assert chunk_fault(stored[0]) is None  # what was finished is whole
    monkeypatch.setattr(montecarlo, "_write_parquet", real)
    rc, _, err = run_cli(argv)
    assert rc == 0, err
    assert sorted(load_study(tmp_path / "s")["run"]) == list(range(6))


def _tune_argv(tmp_path, budget, *extra):
    argv = ["tune", "pid", "--budget", str(budget), "--batch", "2", "--no-progress"]
    argv += ["--set", "solver.t_final=0.5", "--fields", "proportional", "--out"]
    return argv + [str(tmp_path / "g.toml"), *extra]


def test_a_read_only_tuning_storage_is_one_line(tmp_path):
    assert run_cli(_tune_argv(tmp_path, 2))[0] == 0
    url = f"sqlite:///file:{tmp_path / 'g.db'}?mode=ro&uri=true"
    rc, _, err = run_cli(_tune_argv(tmp_path, 4, "--storage", url, "--force"))
    assert rc == 2 and "attempt to write a readonly database" in err and "Traceback" not in err


def test_a_storage_that_fails_mid_study_keeps_its_trials(tmp_path, monkeypatch):
    """The database fills up at the second batch's first tell: one line (exit 1), the
    first batch's trials kept, the rerun finishes the budget."""
    import sqlite3

    import optuna

    real = optuna.study.Study.tell
    told = []

    def tell(self, *args, **kwargs):
        told.append(1)
        if len(told) == 3:
            try:
                raise sqlite3.OperationalError("database or disk is full")
            except sqlite3.OperationalError as exc:
                raise optuna.exceptions.StorageInternalError("commit failed") from exc
        return real(self, *args, **kwargs)

    monkeypatch.setattr(optuna.study.Study, "tell", tell)
    rc, _, err = run_cli(_tune_argv(tmp_path, 4))
    errors = [line for line in err.splitlines() if line.startswith("quadsmc: error")]
    assert rc == 1 and len(errors) == 1 and "database or disk is full" in errors[0], err
    monkeypatch.setattr(optuna.study.Study, "tell", real)
    url = f"sqlite:///{tmp_path / 'g.db'}"
    names = optuna.get_all_study_names(url)
    kept = optuna.load_study(study_name=names[0], storage=url).get_trials(
        states=(optuna.trial.TrialState.COMPLETE,)
    )
    assert len(kept) == 2
    rc, out, err = run_cli(_tune_argv(tmp_path, 4))
    assert rc == 0 and "4 complete trials (2 new" in out, err
