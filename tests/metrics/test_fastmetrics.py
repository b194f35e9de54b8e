"""The Monte Carlo fast path: the lane kernel's record mode, `quadsmc.metrics.compiled` and
`quadsmc.studies.mc_fast`, against the general path they replace.

* the record (outputs, applied inputs, their rates, sigma per saved sample) holds exactly
  what the state-saving run of the same batch saves;
* `fastmetrics.batch_metrics` of the record equals `quadsmc.metrics.flat_metrics` of the
  Results of the same runs to 1e-9 relative (measured: about 2e-14), NaN where it is NaN,
  and a whole NaN row for a run that diverged;
* a Monte Carlo study run through `quadsmc.studies.mc_fast` stores what the general path stores;
* `mcfast` takes the fast path only for the fields and set-ups it can rebuild exactly;
* a run's row depends on the run alone, bit for bit: not on which compiled copy of the
  metrics a process runs, nor on the option sets of its chunk-mates.

Every test but one reuses the paper option set's lane kernel (compiled once, cached on
disk by numba); `test_a_runs_kernel_option_set_is_its_own` also compiles the one with log
and exp for |s|^gamma.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

import quadsmc
from quadsmc.controllers import asotbsmc as A
from quadsmc.inputs.disturbances import DIST_AMPLITUDE
from quadsmc.metrics import compiled as fastmetrics
from quadsmc.metrics.formulas import flat_metrics
from quadsmc.sim import engine, lanes
from quadsmc.studies import mc_fast as mcfast
from quadsmc.studies import montecarlo
from quadsmc.studies.montecarlo import Study, load_study, parse_vary, run_study

RTOL = 1e-9
#: Absolute tolerance, relative to the largest |value| of the metric over the batch: a
#: metric that is near zero in one run (an ISE of 1e-17 at hover) is compared at the
#: scale the other runs give it, not to 1e-9 of its own rounding noise.
ATOL_OF_SCALE = 1e-12
#: The roll rate_sine amplitude that makes a paper run leave |roll| <= 1.5 rad (at
#: 0.6 s; 400 at 1.6 s, see `DIVERGE_LATE`), while 300 still flies.
DIVERGE_EARLY = 600.0
DIVERGE_LATE = 400.0


def _overrides(n, seed):
    """n randomised runs: mass +-20 % of 0.65 kg, d_z amplitude in [10, 30] m/s^2 (as
    benchmarks/bench_engine.py's batch_overrides)."""
    rng = np.random.default_rng(seed)
    masses = 0.65 * (1.0 + 0.2 * (2.0 * rng.random(n) - 1.0))
    amps = 10.0 + 20.0 * rng.random(n)
    return [
        [f"plant.mass={m!r}", f"disturbance.3.amplitude={a!r}"]
        for m, a in zip(masses.tolist(), amps.tolist())
    ]


def _lane_call(scens, record):
    """One call of the lane kernel on the scenarios as `engine.run_kernel` builds it;
    returns (W after the run, saved, info, rec or None, sample times); in save mode the
    interval averages of the inputs as ``_lane_call.means``."""
    packs = [engine.pack(s) for s in scens]
    sv = scens[0].solver
    which, key = engine.choose_kernel(packs, sv)
    assert which == "lanes"
    n = len(packs)
    rtab = np.stack([p.rtab for p in packs])
    dtab = np.stack([p.dtab for p in packs])
    dshared = engine._shared_tables(dtab, free_cols=(4,))
    n_save = sv.n_steps // sv.save_every + 1
    W = lanes.pack_blocks(packs)
    info = np.zeros((n, 4))
    if record:
        saved = np.full((n, 1, lanes.NY), np.nan)
        rec = np.full((W.shape[0], lanes.N_REC * lanes.L, n_save), np.nan)
    else:
        saved = np.full((n, n_save, lanes.NY), np.nan)
        rec = None
    # the time inputs from a table of the whole horizon when recording (as the Monte Carlo
    # fast path passes it), evaluated by the kernel itself otherwise
    ttab = (
        lanes.time_table(rtab[0], dtab[0], float(sv.t_start), float(sv.dt), sv.n_steps)
        if record and dshared
        else lanes.no_table()
    )
    means = lanes.no_means() if record else np.full((n, n_save, 16), np.nan)
    if not record:
        _lane_call.means = means
    lanes.kernel_for(key)(
        W,
        rtab,
        dtab,
        dshared,
        n,
        float(sv.t_start),
        float(sv.dt),
        sv.n_steps,
        sv.save_every,
        saved,
        means,
        info,
        lanes.no_record() if rec is None else rec,
        ttab,
    )
    t = engine.sample_times(sv, sv.save_every, n_save)
    return W, saved, info, rec, t


def _rec_row(rec, run, signal, channel):
    """The record's time series of ``signal`` (lanes.REC_*) of ``channel`` for ``run``."""
    blk, b = divmod(run, lanes.L)
    return rec[blk, (signal + channel) * lanes.L + b]


# ---- 1. record mode against save mode ------------------------------------------------
#: Run of the record batch that diverges (in the first block, beside live lanes).
REC_DIVERGED = 5


@pytest.fixture(scope="module", params=["shared", "per_run"])
def record_batch(request):
    """20 randomised paper runs over 3 s at dt = 1 ms (two blocks, the second partly
    padding; 3000 steps: two of the kernel's chunks of `lanes.CHUNK` steps), every 10th step; run
    `REC_DIVERGED` diverges at about 0.6 s. ``per_run``: each run's d_z also starts at its
    own time in the horizon, so the tables differ in more than amplitudes and every block
    evaluates its own time inputs (``dshared`` False)."""
    base = quadsmc.load_scenario(
        "paper",
        ["solver.dt=1e-3", "solver.t_final=3", "solver.save_every=10", "disturbance.3.t_end=2.5"],
    )
    ovs = _overrides(20, seed=5)
    ovs[REC_DIVERGED].append(f"disturbance.0.amplitude={DIVERGE_EARLY!r}")
    if request.param == "per_run":
        for i, o in enumerate(ovs):  # off the 10 ms sample grid (a switch on it: the test below)
            o.append(f"disturbance.3.t_start={0.5033 + 0.05 * i!r}")
    scens = [base.with_overrides(o) for o in ovs]
    dtab = np.stack([engine.pack(s).dtab for s in scens])
    assert engine._shared_tables(dtab, free_cols=(4,)) is (request.param == "shared")
    saving = _lane_call(scens, record=False)
    means = _lane_call.means
    return scens, saving, _lane_call(scens, record=True), means


def test_record_mode_reports_the_same_runs_as_save_mode(record_batch):
    """Record and save mode give the same info rows (status, failing state, time, steps),
    and record mode's ``saved`` holds exactly the initial states of save mode."""
    scens, (_, saved, info, _, _), (_, saved_r, info_r, _, _), _ = record_batch
    assert np.array_equal(info, info_r, equal_nan=True)
    status = info[:, 0]
    assert status[REC_DIVERGED] == lanes.STATUS_LIMIT
    assert np.all(np.delete(status, REC_DIVERGED) == lanes.STATUS_OK)
    assert np.array_equal(saved_r[:, 0], saved[:, 0])
    assert np.array_equal(saved[:, 0], np.stack([engine.pack(s).y0 for s in scens]))


def test_recorded_outputs_and_inputs_equal_saved_states_bit_for_bit(record_batch):
    """At every sample the recorded roll, pitch, yaw and altitude equal the saved states 0..3
    of the no-record run, and the recorded applied inputs equal the save mode's averages of
    the input over each saved interval (`lanes._record_input`), bit for bit; at the last
    sample, which has no interval, the saved control state (the thrust held within its
    bounds, infinite here); for the diverged run, at every sample saved before it failed
    (the last of which gets the average of its interval's steps before the failure)."""
    scens, (_, saved, info, _, _), (_, _, _, rec, _), means = record_batch
    n_save = saved.shape[1]
    assert rec.shape == (2, lanes.N_REC * lanes.L, n_save) and n_save == 301
    for r, s in enumerate(scens):
        cp = engine.pack(s).cp
        tmin, tmax = cp[A.C_TMIN], cp[A.C_TMAX]
        assert tmin == -math.inf and tmax == math.inf
        if r == REC_DIVERGED:
            k = np.flatnonzero(np.all(np.isfinite(saved[r]), axis=1))
            assert 10 < k.size < n_save and np.array_equal(k, np.arange(k.size))
        else:
            k = np.arange(n_save)
        for ch in range(4):
            assert np.array_equal(_rec_row(rec, r, lanes.REC_Y, ch)[k], saved[r, k, ch]), (r, ch)
            got = _rec_row(rec, r, lanes.REC_U, ch)
            assert np.array_equal(got[k[:-1]], means[r, k[:-1], ch]), (r, ch)
            if r != REC_DIVERGED:
                assert got[-1] == saved[r, -1, lanes.LS_U + ch], (r, ch)
            else:
                assert np.all(np.isnan(means[r, k.size :, ch]))
            # an average over the interval, not the state at its start
            assert not np.array_equal(got[k[:-1]], saved[r, k[:-1], lanes.LS_U + ch])
    # the outputs move (the comparison is not of constants)
    assert np.ptp(_rec_row(rec, 0, lanes.REC_Y, 0)) > 0.05


def test_recorded_inputs_and_sigma_match_the_results_signals(record_batch):
    """The recorded inputs and sigma equal the input and ``sigma_*`` signals of the
    `Result` of the same run (its inputs averaged by the lane kernel, sigma re-evaluated
    from the saved states by the scalar kernel's right-hand side) to 1e-9 of each signal's
    range (they differ by the lane kernel's sin/cos/pow rounding)."""
    scens, _, (_, _, _, rec, t), _ = record_batch
    ok = [r for r in range(len(scens)) if r != REC_DIVERGED]
    results = quadsmc.simulate_batch([scens[r].with_overrides(["solver.kernel=lanes"]) for r in ok])
    for r, res in zip(ok, results):
        assert res.status == "ok" and np.array_equal(res.t, t)
        for ch, c in enumerate(quadsmc.metrics.CHANNELS):
            for sig, name in (
                (lanes.REC_U, quadsmc.vehicle.paper_model.INPUT_NAMES[ch]),
                (lanes.REC_SIGMA, f"sigma_{c}"),
            ):
                want = res[name]
                got = _rec_row(rec, r, sig, ch)
                scale = max(np.max(np.abs(want)), 1e-6)
                assert np.max(np.abs(got - want)) <= RTOL * scale, (r, name)


# ---- 2. batch_metrics against flat_metrics --------------------------------------------
#: Run of the metrics batch that diverges (at about 1.6 s of 12).
MET_DIVERGED = 7
T_FINAL = 12.0


@pytest.fixture(scope="module")
def metric_batch():
    """20 randomised paper runs over 12 s (the climb and the roll sinusoid start at 7 s),
    saved at 500 Hz, simulated by `quadsmc.simulate_batch` on the lane kernel and recorded
    by the same kernel; run `MET_DIVERGED` diverges."""
    base = quadsmc.load_scenario("paper", [f"solver.t_final={T_FINAL}", "solver.kernel=lanes"])
    ovs = _overrides(20, seed=11)
    ovs[MET_DIVERGED].append(f"disturbance.0.amplitude={DIVERGE_LATE!r}")
    scens = [base.with_overrides(o) for o in ovs]
    results = quadsmc.simulate_batch(scens)
    W, _, info, rec, t = _lane_call(scens, record=True)
    return base, results, W, info, rec, t


@pytest.mark.parametrize("window", [(0.0, T_FINAL), (3.0, 11.0), (0.0, 7.0), None])
def test_batch_metrics_equal_flat_metrics(metric_batch, window):
    """Every one of the 58 metrics of `batch_metrics` equals `flat_metrics` of the Result
    of the same run to 1e-9 relative, NaN exactly where flat_metrics is NaN; the diverged
    run's row is all NaN. Windows: the whole run, one starting after the initial transient,
    and one ending at a transient instant (7 s, the sample dropped from the reaching
    segment)."""
    base, results, W, info, rec, t = metric_batch
    assert all(r.provenance["kernel"] == "lanes" for r in results)
    assert [r.status for r in results] == [
        "diverged" if i == MET_DIVERGED else "ok" for i in range(len(results))
    ]
    assert results[MET_DIVERGED].t[-1] < 2.0  # it left its limits early in the horizon
    assert info[MET_DIVERGED, 0] == lanes.STATUS_LIMIT
    assert np.all(np.delete(info[:, 0], MET_DIVERGED) == lanes.STATUS_OK)

    got = fastmetrics.batch_metrics(
        W, rec, info, len(results), t, fastmetrics.plan(base, t, window)
    )
    assert got.shape == (len(results), len(fastmetrics.NAMES)) == (20, 58)
    assert np.all(np.isnan(got[MET_DIVERGED]))
    ok = [i for i, r in enumerate(results) if r.ok]
    rows = [flat_metrics(results[i], window) for i in ok]
    assert tuple(rows[0]) == fastmetrics.NAMES
    want = np.array([[row[k] for k in fastmetrics.NAMES] for row in rows], dtype=float)
    got = got[ok]
    assert np.array_equal(np.isnan(got), np.isnan(want)), [
        (fastmetrics.NAMES[j], np.isnan(got[:, j]).sum(), np.isnan(want[:, j]).sum())
        for j in np.flatnonzero(np.any(np.isnan(got) != np.isnan(want), axis=0))
    ]
    finite = np.isfinite(want)
    assert np.all(np.isfinite(got) == finite)  # no infinities either side
    assert finite.all(axis=0).sum() >= 50  # the comparison is not vacuous
    scale = np.max(np.where(finite, np.abs(want), 0.0), axis=0)
    err = np.where(finite, np.abs(got - want), 0.0)
    tol = RTOL * np.abs(np.where(finite, want, 0.0)) + ATOL_OF_SCALE * scale
    bad = err > tol
    assert not bad.any(), [
        (fastmetrics.NAMES[j], float(np.max(err[:, j] / scale[j])))
        for j in np.flatnonzero(bad.any(axis=0))
    ]


def test_batch_metrics_see_the_transients(metric_batch):
    """Over 0..12 s the compared metrics carry the transients: a positive, finite reaching
    time and settling time of roll (from its initial 0.1 rad, then the sinusoid from 7 s)
    and a non-zero high-frequency power of every input, so agreement is not of trivial
    values."""
    base, results, W, info, rec, t = metric_batch
    got = fastmetrics.batch_metrics(
        W, rec, info, len(results), t, fastmetrics.plan(base, t, (0.0, T_FINAL))
    )
    col = {k: j for j, k in enumerate(fastmetrics.NAMES)}
    ok = np.delete(np.arange(len(results)), MET_DIVERGED)
    for name in ("roll.reaching_time", "roll.settling_time"):
        assert np.all(got[ok, col[name]] > 0.5), name  # and not NaN
    assert np.all(got[ok, col["altitude.max_abs_error"]] > 0)
    for c in quadsmc.metrics.CHANNELS:
        assert np.all(got[ok, col[f"{c}.hf_power"]] > 0)
    # the runs differ (mass, d_z amplitude): so do their metrics
    assert np.unique(got[ok, col["altitude.control_energy"]]).size == ok.size


def test_batch_metrics_equal_flat_metrics_when_a_disturbance_starts_on_a_sample():
    """d_z switching on exactly at a saved sample time (about 0.95 s, as the kernel computes
    the time of that step): the recorded input rate at that sample is the one `Result`
    gives (its samples are at the kernel's step times), so ``control_rate_tv`` agrees."""
    base = quadsmc.load_scenario(
        "paper",
        [
            "solver.t_final=2",
            "solver.save_every=10",
            "solver.kernel=lanes",
            "disturbance.3.t_end=1.5",
        ],
    )
    t_on = float(engine.sample_times(base.solver, 10, 96)[95])
    base = base.with_overrides([f"disturbance.3.t_start={t_on!r}"])
    scens = [base.with_overrides(o) for o in _overrides(16, seed=1)]
    W, _, info, rec, t = _lane_call(scens, record=True)
    results = quadsmc.simulate_batch(scens)
    if not (all(r.ok for r in results) and t_on in t):  # not the case in question
        raise RuntimeError("precondition")
    got = fastmetrics.batch_metrics(W, rec, info, 16, t, fastmetrics.plan(base, t, None))
    j = fastmetrics.NAMES.index("altitude.control_rate_tv")
    want = np.array([flat_metrics(r)["altitude.control_rate_tv"] for r in results])
    assert np.allclose(got[:, j], want, rtol=RTOL, atol=0.0)


# ---- 3. the Monte Carlo fast path against the general path ---------------------------
#: A short paper run with d_z moved into the horizon (1..2.5 s), so its sampled amplitude
#: matters and its start and end are transients of the metrics.
MC_SET = ["solver.t_final=3", "disturbance.3.t_start=1.0", "disturbance.3.t_end=2.5"]
MC_VARY = ("plant.mass=±20%", "disturbance.3.amplitude=10..30")


def _study(varies, runs=40, chunk=16, controller="asotbsmc", seed=3, overrides=MC_SET):
    s = quadsmc.load_scenario("paper", list(overrides))
    return Study(
        s, tuple(parse_vary(v) for v in varies), runs, (controller,), seed=seed, chunk=chunk
    )


def _run_both(tmp_path, monkeypatch, varies, **kw):
    """The study run normally (fast path) and with `mcfast._make_plan` forced to None
    (general path), each into its own folder; returns the two `load_study` frames."""
    calls = []
    real_columns = mcfast.chunk_columns

    def spy(*args, **kwargs):
        calls.append(args[2])
        return real_columns(*args, **kwargs)

    monkeypatch.setattr(mcfast, "chunk_columns", spy)
    fast = _study(varies, **kw)
    assert mcfast.plan_for(fast, fast.controllers[0]) is not None
    run_study(fast, tmp_path / "fast", progress=False)
    n_fast = len(calls)
    assert sum(len(i) for i in calls) == fast.runs  # every chunk took the fast path
    with monkeypatch.context() as m:
        m.setattr(mcfast, "_make_plan", lambda study, controller: None)
        general = _study(varies, **kw)
        assert mcfast.plan_for(general, general.controllers[0]) is None
        run_study(general, tmp_path / "general", progress=False)
    assert len(calls) == n_fast  # no chunk of the second study took it
    a = load_study(tmp_path / "fast").sort_values("run", kind="stable")
    b = load_study(tmp_path / "general").sort_values("run", kind="stable")
    return a.reset_index(drop=True), b.reset_index(drop=True)


def _assert_same_metrics(a, b, names):
    for name in names:
        x = a[name].to_numpy(dtype=float)
        y = b[name].to_numpy(dtype=float)
        assert np.array_equal(np.isnan(x), np.isnan(y)), name
        f = np.isfinite(y)
        scale = np.max(np.abs(y[f])) if f.any() else 0.0
        assert np.all(np.abs(x[f] - y[f]) <= RTOL * np.abs(y[f]) + ATOL_OF_SCALE * scale), (
            name,
            np.max(np.abs(x[f] - y[f])),
            scale,
        )


@pytest.mark.parametrize(
    "varies", [MC_VARY, MC_VARY + ("initial.yaw=-0.1..0.1", "disturbance.0.amplitude=0.5..1.5")]
)
def test_monte_carlo_fast_path_stores_what_the_general_path_stores(tmp_path, monkeypatch, varies):
    """40 runs in chunks of 16 (the last one partial): the fast path's store has the
    general path's columns in the same order and dtypes, statuses, messages and drawn
    values exactly, and every metric to 1e-9 relative with the same NaN pattern."""
    a, b = _run_both(tmp_path, monkeypatch, varies)
    assert list(a.columns) == list(b.columns)
    assert list(a.columns[:4]) == ["controller", "run", "status", "message"]
    assert list(a.columns[4 : 4 + len(varies)]) == [f"vary.{v.split('=')[0]}" for v in varies]
    assert list(a.columns[4 + len(varies) :]) == list(fastmetrics.NAMES)
    assert (a.dtypes == b.dtypes).all(), a.dtypes[a.dtypes != b.dtypes]
    assert a["run"].tolist() == list(range(40))
    for col in ("controller", "run", "status", "message"):
        assert a[col].tolist() == b[col].tolist(), col
    assert set(a["status"]) == {"ok"}
    for v in varies:
        col = f"vary.{v.split('=')[0]}"
        assert np.array_equal(a[col].to_numpy(), b[col].to_numpy()), col
        assert a[col].nunique() == 40
    _assert_same_metrics(a, b, fastmetrics.NAMES)
    # the comparison is of values that vary: d_z acts inside the horizon
    assert a[list(fastmetrics.NAMES)].notna().all().sum() >= 50
    assert a["altitude.max_abs_error"].nunique() == 40


def test_monte_carlo_fast_path_rows_with_diverged_runs(monkeypatch):
    """With a roll disturbance that makes some runs diverge (at different times), the fast
    path's chunk rows equal the general path's: same statuses and messages, no metric for a
    diverged run, every metric of a finished run to 1e-9 relative. Compared as the chunk
    rows `montecarlo.chunk_rows` returns (before the Parquet store)."""
    varies = MC_VARY + (f"disturbance.0.amplitude=100..{DIVERGE_EARLY}",)
    fast = _study(varies, runs=24, chunk=24)
    assert mcfast.plan_for(fast, "asotbsmc") is not None
    cols = montecarlo.chunk_rows(fast, "asotbsmc", 0)
    assert isinstance(cols, dict)  # the fast path's columns (lists, metric pyarrow arrays)
    cols = {k: (v.to_pylist() if hasattr(v, "to_pylist") else v) for k, v in cols.items()}
    monkeypatch.setattr(mcfast, "_make_plan", lambda study, controller: None)
    general = _study(varies, runs=24, chunk=24)
    gen = montecarlo.chunk_rows(general, "asotbsmc", 0)
    assert isinstance(gen, dict) and len(gen["run"]) == 24  # the same shape: columns
    assert cols["status"] == gen["status"]
    assert cols["message"] == gen["message"]
    n_bad = cols["status"].count("diverged")
    assert 3 <= n_bad <= 21, n_bad  # both kinds of row are compared
    for i, status in enumerate(gen["status"]):
        if status != "ok":
            assert all(cols[k][i] is None for k in fastmetrics.NAMES)
            assert all(gen[k][i] is None for k in fastmetrics.NAMES)
            continue
        for k in fastmetrics.NAMES:
            x, y = cols[k][i], gen[k][i]
            assert (math.isnan(x) and math.isnan(y)) or math.isclose(
                x, y, rel_tol=RTOL, abs_tol=1e-12
            ), (i, k, x, y)


def test_general_path_keeps_metrics_when_a_chunk_starts_with_a_diverged_run(tmp_path):
    """A PID study (general path) whose first run diverges still stores the metrics of its
    finished runs."""
    s = quadsmc.load_scenario("paper", ["solver.t_final=1"])
    varies = (parse_vary("disturbance.0.amplitude=0..3000"),)
    study = Study(s, varies, 8, ("pid",), seed=3, chunk=8)
    status = montecarlo.chunk_rows(study, "pid", 0)["status"]
    if (
        mcfast.plan_for(study, "pid") is not None or status[0] != "diverged" or ("ok" not in status)
    ):  # not the case in question
        raise RuntimeError(f"precondition: {status}")
    run_study(study, tmp_path, progress=False)
    df = load_study(tmp_path)
    assert "roll.rmse" in df.columns
    assert df.loc[df["status"] == "ok", "roll.rmse"].notna().all()


# ---- 4. which studies take the fast path ----------------------------------------------
@pytest.mark.parametrize(
    "vary, setter",
    [
        ("plant.mass=±20%", ("plant", "mass")),
        ("plant.inertia_x=±10%", ("plant", "inertia_x")),
        ("initial.yaw=-0.1..0.1", ("entry", "y0", 2)),
    ],
)
def test_setters_of_fields_the_fast_path_rebuilds(vary, setter):
    """A plant field is set through the plant's pack; an initial yaw (on which the
    controller's initial state does not depend) is one entry of y0."""
    study = _study([vary], runs=4, chunk=4)
    plan = mcfast._make_plan(study, "asotbsmc")
    assert plan is not None and plan.setters == (setter,)


@pytest.mark.parametrize("index", [0, 3])
def test_disturbance_amplitude_setter_is_its_dtab_entry(index):
    """``disturbance.<i>.amplitude`` is the entry (row i, amplitude column) of the flat
    disturbance table: the value written there by the setter is the sampled amplitude."""
    study = _study([f"disturbance.{index}.amplitude=0.5..30"], runs=4, chunk=4)
    plan = mcfast._make_plan(study, "asotbsmc")
    assert plan is not None
    (setter,) = plan.setters
    ncol = plan.base.dtab.shape[1]
    assert setter == ("entry", "dtab", index * ncol + DIST_AMPLITUDE)
    vals = mcfast._values(study, [0, 1])
    arr = mcfast._arrays(study, plan, vals)
    assert arr["dtab"][:, index, DIST_AMPLITUDE].tolist() == [
        v[f"disturbance.{index}.amplitude"] for v in vals
    ]


@pytest.mark.parametrize(
    "vary",
    [
        "initial.roll=-0.1..0.1",  # the initial hover thrust depends on it (two entries)
        "initial.pitch=-0.1..0.1",
        "reference.0.amplitude=5..15",  # the reference table is shared by the metrics plan
        "reference.2.amplitude=0.1..0.3",
        "disturbance.3.t_start=1.0..2.0",  # a disturbance time: the transients would move
        "disturbance.3.angular_frequency=0.5..1.5",
        "model.mass=±10%",  # moves the design model (1/m and its products)
    ],
)
def test_fields_the_fast_path_cannot_rebuild_give_no_plan(vary):
    """A varied field that moves more than one packed number, the reference, or a
    disturbance's timing sends the study to the general path."""
    study = _study([vary], runs=4, chunk=4)
    assert mcfast._make_plan(study, "asotbsmc") is None


def test_no_plan_with_the_scalar_kernel_or_another_controller():
    """``solver.kernel = scalar`` and a controller the lane kernel has not (PID) give no
    plan; ``lanes`` and ``auto`` with the same study give one."""
    for kernel, expected in (("scalar", False), ("lanes", True), ("auto", True)):
        study = _study(MC_VARY, runs=4, chunk=4, overrides=MC_SET + [f"solver.kernel={kernel}"])
        assert (mcfast._make_plan(study, "asotbsmc") is not None) is expected, kernel
    for controller in ("pid", "smc"):
        study = _study(MC_VARY, runs=4, chunk=4, controller=controller)
        assert mcfast._make_plan(study, controller) is None, controller


def test_no_plan_when_the_last_sample_is_not_a_step_of_the_record():
    """A horizon that is not a whole number of saved samples (n_steps % save_every != 0)
    gives no plan (the record's last sample would not be the run's end)."""
    study = _study(MC_VARY, runs=4, chunk=4, overrides=["solver.dt=1e-3", "solver.t_final=1.005"])
    assert study.base.solver.n_steps % study.save_every != 0
    assert mcfast._make_plan(study, "asotbsmc") is None
    ok = _study(MC_VARY, runs=4, chunk=4, overrides=["solver.dt=1e-3", "solver.t_final=1.01"])
    assert mcfast._make_plan(ok, "asotbsmc") is not None


def test_a_sampled_controller_gain_reaches_the_runs(tmp_path):
    """``--vary controller.beta.3=...`` changes the gain each run uses (the controller's
    table is applied before the sampled controller fields), on the fast path, and the
    regenerated run has the drawn gain."""
    from quadsmc.studies.montecarlo import regenerate

    s = quadsmc.load_scenario("paper", ["solver.t_final=1"])
    study = Study(
        s,
        (parse_vary("controller.beta.3=15..25"),),
        runs=16,
        controllers=("asotbsmc",),
        seed=2,
        chunk=16,
    )
    plan = mcfast._make_plan(study, "asotbsmc")
    assert plan is not None and plan.setters[0][:2] == ("entry", "cp")
    run_study(study, tmp_path, progress=False)
    df = load_study(tmp_path)
    drawn = df["vary.controller.beta.3"].to_numpy()
    assert drawn.min() >= 15 and drawn.max() <= 25 and np.unique(drawn).size == 16
    again = regenerate(tmp_path, "asotbsmc", 5)
    assert again.controller.beta[3] == df.loc[df["run"] == 5, "vary.controller.beta.3"].item()
    # the gain acts: the altitude error differs between the runs
    assert np.unique(df["altitude.rmse"].round(12)).size > 8


def test_fields_the_fast_path_must_not_serve(tmp_path):
    """A solver field moves one packed number by its value too (``solver.t_start``) but
    changes what is integrated: no plan. Draws outside a field's range make the chunk take
    the general path, which raises the scenario's error, as it did before the fast path."""
    from quadsmc.core.schema import ConfigError

    s = quadsmc.load_scenario("paper", ["solver.t_final=1"])
    study = Study(
        s,
        (parse_vary("solver.t_start=0.0..0.5"),),
        runs=16,
        controllers=("asotbsmc",),
        seed=0,
        chunk=16,
    )
    assert mcfast._make_plan(study, "asotbsmc") is None
    wide = Study(
        s,
        (parse_vary("controller.beta.3=N(20,30)"),),
        runs=32,
        controllers=("asotbsmc",),
        seed=0,
        chunk=32,
    )
    assert mcfast.plan_for(wide, "asotbsmc") is not None
    with pytest.raises(ConfigError, match="beta"):
        run_study(wide, tmp_path / "wide", progress=False)


def test_a_chunk_whose_runs_all_failed_keeps_float_metric_columns(tmp_path):
    """Fast-path chunks store the metrics of failed runs as float64 nulls, so a study
    whose first chunks all diverge still loads with float metric columns."""
    s = quadsmc.load_scenario("paper", ["solver.t_final=1"])
    study = Study(
        s,
        (parse_vary("disturbance.0.amplitude=3000..5000"),),
        runs=32,
        controllers=("asotbsmc",),
        seed=0,
        chunk=16,
    )
    assert mcfast.plan_for(study, "asotbsmc") is not None
    run_study(study, tmp_path, progress=False)
    df = load_study(tmp_path)
    assert (df["status"] != "ok").all()
    assert df["roll.rmse"].dtype == np.float64 and df["roll.rmse"].isna().all()


def test_a_chunk_does_not_see_the_record_of_the_chunk_before_it():
    """The record array is reused by the chunks a thread runs (`FastPlan.record`): a chunk
    run after others (one with runs that diverge, whose record stops early) gives exactly
    the rows it gives with a fresh plan, and another thread gets its own array."""
    varies = MC_VARY + (f"disturbance.0.amplitude=0..{DIVERGE_EARLY}",)
    first = _study(varies, runs=48, chunk=16)
    fp = mcfast.plan_for(first, "asotbsmc")
    dirty = [montecarlo.chunk_rows(first, "asotbsmc", k) for k in (0, 2)]
    assert any(s != "ok" for d in dirty for s in d["status"])  # a record that stopped early
    assert any(s == "ok" for d in dirty for s in d["status"])
    buf = fp.scratch.rec
    served = []
    real = fp.record
    fp.record = lambda n: served.append(real(n)) or served[-1]
    after = montecarlo.chunk_rows(first, "asotbsmc", 1)
    del fp.record
    assert len(served) == 1 and np.shares_memory(served[0], buf)  # the dirty array
    fresh = montecarlo.chunk_rows(_study(varies, runs=48, chunk=16), "asotbsmc", 1)
    assert after.keys() == fresh.keys()
    for k in after:
        x = after[k].to_pylist() if hasattr(after[k], "to_pylist") else after[k]
        y = fresh[k].to_pylist() if hasattr(fresh[k], "to_pylist") else fresh[k]
        assert x == y or np.array_equal(
            np.array(x, dtype=float), np.array(y, dtype=float), equal_nan=True
        ), k
    other = []
    t = threading.Thread(target=lambda: other.append(fp.record(1)))
    t.start()
    t.join()
    assert not np.shares_memory(other[0], buf)


# ---- 5. a run's row depends on the run alone -----------------------------------------
_COPIES = """
import sys
import numpy as np
import quadsmc
from quadsmc.sim import engine
from quadsmc.metrics import compiled as fastmetrics
from quadsmc.sim import lanes

s = quadsmc.load_scenario("paper", ["solver.t_final=4"])
t = engine.sample_times(s.solver, 10, s.solver.n_steps // 10 + 1)
p = fastmetrics.plan(s, t, None)
rng = np.random.default_rng(0)
rec = rng.standard_normal((2, lanes.N_REC * lanes.L, t.size)) + np.sin(0.3 * np.arange(t.size))
if sys.argv[2] == "standalone first":
    fastmetrics._hf_power(rec[0, lanes.REC_U * lanes.L], p.i0, p.i1, p.nper, p.hop, p.cos_t,
                          p.sin_t, p.weight, p.win, np.empty((5, p.nper)))
info = np.zeros((32, 4))
info[[3, 20], 0] = 1.0  # two runs did not finish
W = np.ones((2, lanes.N_W))
np.save(sys.argv[1], np.stack([fastmetrics.batch_metrics(W, rec, info, 30, t, p, serial)
                               for serial in (True, False)]))
"""


def test_metrics_are_the_same_bits_whichever_compiled_copy_runs(tmp_path):
    """numba keeps a compiled function twice: on its own and linked into each caller,
    where it is optimised again; which copy a call runs depends on the process (compiled
    there, or loaded from the cache with or without the callee before it). The metrics are
    the same bits in this process and in two fresh ones, one that loads `batch_metrics`
    alone, one that calls `fastmetrics._hf_power` on its own first, serial and parallel
    alike (with reassociation allowed, as the Welch sums once were, the copies differed
    by up to 7e-15 relative in hf_power)."""
    import subprocess
    import sys

    here = tmp_path / "here.npy"
    script = tmp_path / "copies.py"
    script.write_text(_COPIES)
    sys.argv, argv = ["copies.py", str(here), "batch alone"], sys.argv
    try:
        exec(compile(_COPIES, str(script), "exec"), {})  # compiles or loads, fills the cache
    finally:
        sys.argv = argv
    ref = np.load(here)
    assert ref.shape == (2, 30, len(fastmetrics.NAMES)) and np.isnan(ref[:, [3, 20]]).all()
    hf = [j for j, name in enumerate(fastmetrics.NAMES) if name.endswith(".hf_power")]
    done = [r for r in range(30) if r not in (3, 20)]
    assert (ref[:, done][:, :, hf] > 0).all()
    assert np.array_equal(ref[0].view(np.uint64), ref[1].view(np.uint64))  # serial, parallel
    for mode in ("batch alone", "standalone first"):
        out = tmp_path / f"{mode}.npy"
        subprocess.run([sys.executable, str(script), str(out), mode], check=True)
        assert np.array_equal(np.load(out).view(np.uint64), ref.view(np.uint64)), mode


@pytest.mark.slow
def test_a_runs_kernel_option_set_is_its_own(tmp_path, monkeypatch):
    """The lane kernel's option set is compiled in (`lanes.chunk_key`): gamma = 3/5 on every
    channel takes the fifth root, any other gamma log and exp. A run with gamma = 0.6
    beside one with another gamma is still run with the fifth root (the chunk's runs are
    run in groups of one option set), so its row is the one it gets alone: chunks of 1
    and of 8 store the same bits."""

    def draw(seed, index, varies, nominals):  # gamma 0.6 exactly in every other run
        return {"controller.gamma.0": 0.6 if index % 2 == 0 else 0.6 + 0.01 * index}

    monkeypatch.setattr(montecarlo, "samples", draw)
    s = quadsmc.load_scenario("paper", ["solver.t_final=1"])

    def study(chunk):
        return Study(
            s, (parse_vary("controller.gamma.0=0.55..0.7"),), 8, ("asotbsmc",), seed=0, chunk=chunk
        )

    fp = mcfast.plan_for(study(8), "asotbsmc")
    assert fp is not None and fp.setters == (("entry", "cp", A.C_GAMMA),)
    cp = mcfast._arrays(study(8), fp, [draw(0, i, (), {}) for i in range(8)])["cp"]
    pp = np.repeat(fp.base.pp[None], 8, axis=0)
    assert lanes.chunk_key(fp.option_key, pp[:1], cp[:1])[-1] == 3  # alone: fifth root
    assert lanes.chunk_key(fp.option_key, pp, cp)[-1] == 0  # the chunk's: log and exp
    run_study(study(1), tmp_path / "1", progress=False)
    run_study(study(8), tmp_path / "8", progress=False)
    a = load_study(tmp_path / "1").sort_values("run").reset_index(drop=True)
    b = load_study(tmp_path / "8").sort_values("run").reset_index(drop=True)
    assert list(a.columns) == list(b.columns) and set(a["status"]) == {"ok"}
    assert a["vary.controller.gamma.0"].tolist()[:2] == [0.6, 0.61]
    for c in fastmetrics.NAMES:
        x, y = a[c].to_numpy(), b[c].to_numpy()
        assert np.array_equal(x.view(np.uint64), y.view(np.uint64)), c
