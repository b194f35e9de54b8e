"""Monte Carlo studies: seeded samples, resumable Parquet store, report."""

from __future__ import annotations

import numpy as np
import pytest

import quadsmc
from conftest import run_cli
from quadsmc.studies.montecarlo import Study, load_study, parse_vary, regenerate, run_study, samples

SHORT = ["solver.t_final=6", "report.metrics_window=[0.0, 6.0]"]


def _study(runs=10, chunk=4, controllers=("asotbsmc",)):
    s = quadsmc.load_scenario("paper", SHORT)
    return Study(
        s,
        (parse_vary("plant.mass=±20%"), parse_vary("initial.roll=-0.1..0.1")),
        runs,
        controllers,
        seed=7,
        chunk=chunk,
    )


def _assert_same_store(a, b):
    """Two `load_study` frames sorted by run: the same columns, and every value the same,
    floats bit for bit (NaN in the same places)."""
    assert list(a.columns) == list(b.columns)
    for c in a.columns:
        if a[c].dtype.kind == "f":
            assert b[c].dtype.kind == "f", c
            x, y = a[c].to_numpy(), b[c].to_numpy()
            assert np.array_equal(np.isnan(x), np.isnan(y)), c
            same = x.view(np.uint64) == y.view(np.uint64)
            assert same.all(), (c, int((~same).sum()), float(np.nanmax(np.abs(x - y) / np.abs(x))))
        else:
            assert list(a[c]) == list(b[c]), c


def _sorted_store(out):
    return load_study(out).sort_values("run", kind="stable").reset_index(drop=True)


def test_samples_are_a_pure_function_of_seed_and_index():
    st = _study()
    a = samples(7, 3, st.varies, st.nominals)
    assert a == samples(7, 3, st.varies, st.nominals)
    assert a != samples(7, 4, st.varies, st.nominals) != samples(8, 3, st.varies, st.nominals)
    masses = [samples(7, i, st.varies, st.nominals)["plant.mass"] for i in range(2000)]
    assert 0.52 <= min(masses) and max(masses) <= 0.78  # within 20 % of 0.65
    assert np.mean(masses) == pytest.approx(0.65, rel=0.02)
    normal = parse_vary("plant.mass=N(0.65,0.01)")
    draws = [normal.draw(np.random.default_rng(i), 0.65) for i in range(2000)]
    assert np.std(draws) == pytest.approx(0.01, rel=0.1)


def test_plant_samples_keep_the_nominal_design_model():
    st = _study()
    s, vals = st.run_scenario("asotbsmc", 0)
    assert s.plant.mass == pytest.approx(vals["plant.mass"])
    assert s.model.mass == 0.65


def test_a_killed_study_resumes_without_losing_or_duplicating_runs(tmp_path):
    """Run a study, delete one chunk (as if the process died before writing it) and leave a
    stray temporary file: the rerun recomputes only that chunk, and the result equals an
    uninterrupted study's, with exactly N unique runs."""
    full = tmp_path / "full"
    run_study(_study(), full, progress=False)
    cut = tmp_path / "cut"
    run_study(_study(), cut, progress=False)
    (cut / "runs" / "asotbsmc" / "chunk-00001.parquet").unlink()
    (cut / "runs" / "asotbsmc" / ".chunk-00002.parquet.x.part").write_text("half")
    done = run_study(_study(), cut, progress=False)
    assert done["chunks_run"] == 1
    a, b = _sorted_store(full), _sorted_store(cut)
    assert list(b["run"]) == list(range(10))
    _assert_same_store(a, b)
    with pytest.raises(quadsmc.ConfigError, match="another configuration"):
        run_study(_study(runs=12), cut, progress=False)


def test_a_stored_run_is_regenerated_from_the_seed(tmp_path):
    run_study(_study(runs=4, chunk=4), tmp_path, progress=False)
    row = load_study(tmp_path).set_index("run").loc[2]
    s = regenerate(tmp_path, "asotbsmc", 2)
    r = quadsmc.simulate(s)
    assert s.plant.mass == pytest.approx(row["vary.plant.mass"])
    m = quadsmc.channel_metrics(r, (0.0, 6.0))
    assert m["altitude"]["rmse"] == pytest.approx(row["altitude.rmse"], rel=1e-12)


def test_cli_study_with_two_controllers_and_report(tmp_path):
    rc, _, err = run_cli(
        [
            "montecarlo",
            "paper",
            "--runs",
            "6",
            "--chunk",
            "3",
            "--vary",
            "disturbance.3.amplitude=10..30",
            "--controllers",
            "asotbsmc,pid",
            "--out",
            str(tmp_path),
            "--set",
            "solver.t_final=25",
            "--window",
            "20:25",
        ]
    )
    assert rc == 0, err
    df = load_study(tmp_path)
    assert len(df) == 12 and set(df["controller"]) == {"asotbsmc", "pid"}
    # identical samples for both controllers
    a = df[df.controller == "asotbsmc"].sort_values("run")["vary.disturbance.3.amplitude"]
    p = df[df.controller == "pid"].sort_values("run")["vary.disturbance.3.amplitude"]
    np.testing.assert_array_equal(a.values, p.values)
    text = (tmp_path / "report.md").read_text()
    assert "success rate" in text and "Spearman" in text and "100.0 %" in text
    assert (tmp_path / "figures" / "histograms.png").is_file()
    assert (tmp_path / "figures" / "worst_runs.png").is_file()
    assert "re-simulated from the study seed" in text


@pytest.mark.parametrize(
    "vary, expected",
    [
        ("plant.mass", "FIELD=SPEC"),
        ("plant.mass=abc", "none of A..B"),
        ("plant.mass=3..1", "A < B"),
        ("plant.mas=±10%", "unknown field"),
        ("plant.mass=N(0.6,0)", "SIGMA must be > 0"),
    ],
)
def test_bad_vary_specs_are_rejected_before_any_run(tmp_path, vary, expected):
    rc, _, err = run_cli(
        ["montecarlo", "paper", "--runs", "4", "--vary", vary, "--out", str(tmp_path / "x")]
    )
    assert rc == 2 and expected in err
    assert not (tmp_path / "x").exists()


def test_negative_run_count_is_rejected(tmp_path):
    rc, _, err = run_cli(["montecarlo", "paper", "--runs", "-3", "--out", str(tmp_path)])
    assert rc == 2 and "--runs: '-3' must be at least 1" in err


@pytest.mark.slow
def test_sigkill_then_rerun_gives_exactly_the_uninterrupted_study(tmp_path):
    """Kill a running `quadsmc montecarlo` with SIGKILL once its first chunk is on disk, rerun
    the same command: exactly N unique runs, the store equal to an uninterrupted study's
    bit for bit, every column (the killed process, the rerun and the uninterrupted study
    each load or compile the kernel and the metrics in their own way)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    args = [
        "montecarlo",
        "paper",
        "--runs",
        "24",
        "--chunk",
        "2",
        "--vary",
        "plant.mass=±10%",
        "--set",
        "solver.t_final=8",
    ]
    code = "import sys; from quadsmc.cli import main; sys.exit(main(sys.argv[1:]))"
    out = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args, "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    chunks = out / "runs" / "asotbsmc"
    deadline = time.time() + 120
    while time.time() < deadline and not (chunks.is_dir() and any(chunks.glob("*.parquet"))):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(list(chunks.glob("chunk-*.parquet"))) < 12  # it really was cut short
    rc, _, err = run_cli([*args, "--out", str(out)])
    assert rc == 0, err
    rc, _, err = run_cli([*args, "--out", str(tmp_path / "whole")])
    assert rc == 0, err
    a, b = _sorted_store(out), _sorted_store(tmp_path / "whole")
    assert list(a["run"]) == list(range(24))
    assert a["altitude.hf_power"].notna().all()
    _assert_same_store(a, b)


def _single_and_dask(tmp_path, n_workers, threads_per_worker):
    """The stores of one study run in this process and on a Dask LocalCluster."""
    distributed = pytest.importorskip("distributed")
    single = tmp_path / "single"
    run_study(_study(runs=8, chunk=2), single, progress=False)
    with (
        distributed.LocalCluster(
            n_workers=n_workers,
            threads_per_worker=threads_per_worker,
            processes=True,
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        run_study(_study(runs=8, chunk=2), tmp_path / "dask", progress=False, client=client)
    return _sorted_store(single), _sorted_store(tmp_path / "dask")


@pytest.mark.slow
def test_dask_local_cluster_gives_the_single_process_results(tmp_path):
    """The same study on a Dask LocalCluster with two worker processes and in this process:
    identical stores."""
    a, b = _single_and_dask(tmp_path, 2, 1)
    assert list(b["run"]) == list(range(8))
    _assert_same_store(a, b)


@pytest.mark.slow
def test_dask_worker_with_two_threads_runs_chunks_side_by_side(tmp_path):
    """One worker with two threads runs two chunks at once, each on its thread alone
    (`quadsmc.studies.montecarlo.dask_workers.dask_chunk`): the single-process store."""
    _assert_same_store(*_single_and_dask(tmp_path, 1, 2))


@pytest.mark.slow
def test_unreachable_scheduler_is_a_clear_error(tmp_path):
    pytest.importorskip("distributed")
    rc, _, err = run_cli(
        [
            "montecarlo",
            "paper",
            "--runs",
            "2",
            "--out",
            str(tmp_path / "x"),
            "--scheduler",
            "tcp://127.0.0.1:9",
        ]
    )
    assert rc == 2 and "unreachable" in err


def test_chunks_run_in_threads_store_what_one_thread_stores(tmp_path, monkeypatch):
    """With every controller on the fast path, `run_study` runs chunks in threads (one
    core each: the serial, GIL-free twins of the kernel and the metrics): the store equals
    the one of the same chunks run one after the other on all cores, column for column,
    bit for bit. A study with a controller on the general path (PID) keeps one thread."""
    import numba

    from quadsmc.studies import mc_fast as mcfast
    from quadsmc.studies import montecarlo

    def fast(controllers=("asotbsmc",)):
        s = quadsmc.load_scenario("paper", SHORT)
        return Study(
            s,
            (parse_vary("plant.mass=±20%"), parse_vary("disturbance.3.amplitude=10..30")),
            14,
            controllers,
            seed=7,
            chunk=4,
        )

    assert mcfast.plan_for(fast(), "asotbsmc") is not None
    assert montecarlo._chunk_threads(fast()) == numba.get_num_threads()
    assert montecarlo._chunk_threads(fast(("asotbsmc", "pid"))) == 1
    calls = []
    real = mcfast.chunk_columns
    monkeypatch.setattr(
        mcfast,
        "chunk_columns",
        lambda *a, **kw: (
            calls.append((a[2][0], a[4] if len(a) > 4 else kw.get("serial"))) or real(*a, **kw)
        ),
    )
    monkeypatch.setattr(montecarlo, "_chunk_threads", lambda study: 2)
    run_study(fast(), tmp_path / "threads", progress=False)
    assert sorted(calls) == [(0, True), (4, True), (8, True), (12, True)]  # serial twins
    monkeypatch.setattr(montecarlo, "_chunk_threads", lambda study: 1)
    run_study(fast(), tmp_path / "one", progress=False)
    assert sorted(calls[4:]) == [(0, False), (4, False), (8, False), (12, False)]
    a, b = _sorted_store(tmp_path / "threads"), _sorted_store(tmp_path / "one")
    assert list(a["run"]) == list(range(14))
    assert set(a["status"]) == {"ok"}
    _assert_same_store(a, b)


def test_an_interrupted_threaded_study_writes_its_running_chunks(tmp_path, monkeypatch):
    """An error while chunks run in threads (here: writing the first finished chunk fails,
    as a full disk would) cancels the chunks not started, writes the ones running, and is
    raised; the rerun completes the study with every run once."""
    from quadsmc.studies import montecarlo

    s = quadsmc.load_scenario("paper", SHORT)
    study = Study(s, (parse_vary("plant.mass=±20%"),), 40, ("asotbsmc",), seed=7, chunk=4)
    monkeypatch.setattr(montecarlo, "_chunk_threads", lambda st: 2)
    real = montecarlo._write_parquet
    writes = []

    def flaky(path, rows):
        writes.append(path.name)
        if len(writes) == 1:
            raise OSError("no space left on device")
        real(path, rows)

    monkeypatch.setattr(montecarlo, "_write_parquet", flaky)
    with pytest.raises(OSError, match="no space"):
        run_study(study, tmp_path / "s", progress=False)
    stored = sorted((tmp_path / "s" / "runs" / "asotbsmc").glob("chunk-*.parquet"))
    assert 1 <= len(stored) < 10  # the running chunk was written, the rest cancelled
    monkeypatch.setattr(montecarlo, "_write_parquet", real)
    done = run_study(study, tmp_path / "s", progress=False)
    assert done["chunks_run"] == 10 - len(stored)
    assert sorted(load_study(tmp_path / "s")["run"]) == list(range(40))


def test_stores_are_bit_identical_across_chunk_sizes_threads_and_resumes(tmp_path, monkeypatch):
    """One fast-path study (150 runs, a roll disturbance that makes some of them diverge)
    stored with chunks of 128 on all cores, of 32 in threads, of 37 (runs in other lanes
    and blocks, partial blocks) on all cores and in threads, and resumed after losing
    three of its five chunks of 32 (the rest then run one at a time, on all cores): every
    store equals the first bit for bit, NaN and failed runs in the same places."""
    from quadsmc.studies import mc_fast as mcfast
    from quadsmc.studies import montecarlo

    s = quadsmc.load_scenario("paper", ["solver.t_final=3", "report.metrics_window=[0.0, 3.0]"])

    def study(chunk):
        return Study(
            s,
            (parse_vary("plant.mass=±20%"), parse_vary("disturbance.0.amplitude=100..600")),
            150,
            ("asotbsmc",),
            seed=11,
            chunk=chunk,
        )

    assert mcfast.plan_for(study(32), "asotbsmc") is not None

    def store(name, chunk, threads):
        monkeypatch.setattr(montecarlo, "_chunk_threads", lambda st: threads)
        run_study(study(chunk), tmp_path / name, progress=False)
        return _sorted_store(tmp_path / name)

    ref = store("128", 128, 1)
    assert list(ref["run"]) == list(range(150))
    n_bad = int((ref["status"] != "ok").sum())
    assert 10 <= n_bad <= 140, n_bad  # finished and diverged runs side by side
    ok = ref["status"] == "ok"
    assert ref.loc[ok, "altitude.hf_power"].notna().all()
    assert ref.loc[~ok, "altitude.hf_power"].isna().all()
    for name, chunk, threads in (("32-threads", 32, 2), ("37", 37, 1), ("37-threads", 37, 2)):
        _assert_same_store(ref, store(name, chunk, threads))
    # killed between chunks: three chunk files lost, a temporary file left
    cut = tmp_path / "32-threads" / "runs" / "asotbsmc"
    for k in (0, 2, 4):
        (cut / f"chunk-{k:05d}.parquet").unlink()
    (cut / ".chunk-00002.parquet.x.part").write_text("half")
    monkeypatch.setattr(montecarlo, "_chunk_threads", lambda st: 2)
    assert run_study(study(32), tmp_path / "32-threads", progress=False)["chunks_run"] == 3
    _assert_same_store(ref, _sorted_store(tmp_path / "32-threads"))


def test_general_path_stores_are_bit_identical_across_chunk_sizes(tmp_path):
    """A PID study (general path: scalar kernel, numpy metrics) with chunks of 3 and of 10
    stores the same bits."""
    from quadsmc.studies import mc_fast as mcfast

    s = quadsmc.load_scenario("paper", ["solver.t_final=2", "report.metrics_window=[0.0, 2.0]"])

    def study(chunk):
        return Study(s, (parse_vary("plant.mass=±20%"),), 10, ("pid",), seed=5, chunk=chunk)

    assert mcfast.plan_for(study(3), "pid") is None
    run_study(study(3), tmp_path / "3", progress=False)
    run_study(study(10), tmp_path / "10", progress=False)
    a, b = _sorted_store(tmp_path / "3"), _sorted_store(tmp_path / "10")
    assert list(a["run"]) == list(range(10)) and a["altitude.rmse"].notna().all()
    _assert_same_store(a, b)


def test_general_path_lane_runs_agree_across_chunk_sizes_to_rounding(tmp_path):
    """The documented exception (`quadsmc.studies.montecarlo`): the proposed controller on the
    general path (d_z's start varied, which the fast path cannot set) in chunks of 4
    (scalar kernel) and of 16 (lane kernel, ``solver.kernel = "auto"``): the same
    statuses, messages and samples, every metric to 1e-9 relative, NaN in the same places."""
    from quadsmc.metrics import compiled as fastmetrics
    from quadsmc.studies import mc_fast as mcfast

    s = quadsmc.load_scenario(
        "paper", ["solver.t_final=2", "report.metrics_window=[0.0, 2.0]", "disturbance.3.t_end=1.8"]
    )

    def study(chunk):
        return Study(
            s,
            (parse_vary("plant.mass=±20%"), parse_vary("disturbance.3.t_start=0.5..1.5")),
            16,
            ("asotbsmc",),
            seed=3,
            chunk=chunk,
        )

    assert mcfast.plan_for(study(4), "asotbsmc") is None
    run_study(study(4), tmp_path / "4", progress=False)
    run_study(study(16), tmp_path / "16", progress=False)
    a, b = _sorted_store(tmp_path / "4"), _sorted_store(tmp_path / "16")
    assert list(a.columns) == list(b.columns) and set(a["status"]) == {"ok"}
    for c in a.columns:
        if c not in fastmetrics.NAMES:
            assert list(a[c]) == list(b[c]), c
            continue
        x, y = a[c].to_numpy(), b[c].to_numpy()
        assert np.array_equal(np.isnan(x), np.isnan(y)), c
        f = np.isfinite(x)
        if f.any():
            np.testing.assert_allclose(
                y[f], x[f], rtol=1e-9, atol=1e-12 * np.abs(x[f]).max(), err_msg=c
            )


def test_the_report_says_what_was_varied_and_over_which_window():
    from quadsmc.reports.montecarlo import _described, _window_text

    assert _described({"field": "plant.mass", "kind": "relative", "a": 0.2, "b": 0.0}) == (
        "`plant.mass` uniform within ±20 % of its scenario value"
    )
    assert _described({"field": "initial.roll", "kind": "normal", "a": 0, "b": 0.1}) == (
        "`initial.roll` normal (mean 0, standard deviation 0.1)"
    )
    assert "uniform on [10, 30]" in _described(
        {"field": "disturbance.3.amplitude", "kind": "uniform", "a": 10, "b": 30}
    )
    scenario = {"report": {"metrics_window": [0.0, 6.0]}, "solver": {"t_final": 6.0}}
    assert _window_text({"window": None, "scenario": scenario}) == "[0, 6] s"
    assert _window_text({"window": [1.0, 2.0], "scenario": scenario}) == "[1, 2] s"
    assert _window_text({"window": None, "scenario": {"solver": {"t_final": 3.0}}}) == (
        "the whole run (to 3 s)"
    )
