"""The lane kernel (`quadsmc.sim.lanes`) against the scalar kernel, and how the engine picks it.

The lane kernel evaluates the same closed loop with arithmetic-only sin/cos and |s|^gamma
(`quadsmc.core.vmath`, a few ulp from libm), so the two agree to rounding, not bit for bit.
Measured over the paper's 40 s: 1e-15 to 2e-11 of each state's range, and 5.8e-9 for the
altitude rate of the shipped run, which starts in exact hover balance; the tolerance
asserted is 1e-9, or ten times the scalar kernel's own one-ulp sensitivity where that is
larger (`test_single_paper_run_on_lanes_matches`).

One option set (the paper's) is compiled here (about 15 s on a cold numba cache). The
other sources and ``held`` signs compile one kernel each: they run with
``QUADSMC_TEST_ALL_LANES=1``.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import quadsmc
from conftest import paper
from quadsmc import ConfigError
from quadsmc.sim import engine, lanes
from quadsmc.vehicle.paper_model import STATE_NAMES

RTOL = 1e-9
STATES = STATE_NAMES  # the paper plant's 12 states, in the kernels' order
#: A start off the altitude's exact balance, where the comparison of whole runs is well
#: posed (see `test_other_option_sets_match_scalar`).
OFF_BALANCE_START = "initial.altitude=0.001"


def _batch(n, *overrides, seed=3):
    """n randomised paper runs: mass +-20 %, d_z amplitude in [10, 30] m/s^2."""
    rng = np.random.default_rng(seed)
    base = paper(*overrides)
    return [
        base.with_overrides(
            [
                f"plant.mass={0.65 * (1 + 0.2 * (2 * rng.random() - 1))!r}",
                f"disturbance.3.amplitude={10 + 20 * rng.random()!r}",
            ]
        )
        for _ in range(n)
    ]


def _with_kernel(scens, kernel):
    return [s.with_overrides([f"solver.kernel={kernel}"]) for s in scens]


def _run(scens, kernel, save_every=None):
    """(saved, info) of engine.run_kernel with the given kernel."""
    scens = _with_kernel(scens, kernel)
    packs = [engine.pack(s) for s in scens]
    assert engine.choose_kernel(packs, scens[0].solver)[0] == kernel
    saved, info, _ = engine.run_kernel(packs, scens[0].solver, save_every)
    return saved, info


def _assert_close(a, b, rtol=RTOL):
    """Saved states agree to rtol of each state's largest magnitude over the batch (at
    least 1e-3: over a short horizon some states stay near 1e-12, e.g. the altitude's
    integral error at hover, and their differences of 1e-18 are rounding, not drift)."""
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b))
    scale = np.maximum(np.nanmax(np.abs(b), axis=(0, 1)), 1e-3)
    err = np.nanmax(np.abs(a - b), axis=(0, 1)) / scale
    assert np.all(err <= rtol), f"worst relative difference {err.max():.3g} (state {err.argmax()})"


def _derivatives(scens, t, states):
    """dy/dt of each run at (t, states[r]) from one stage of the lane kernel and from the
    scalar kernel's right-hand side."""
    from quadsmc.sim import scalar as kernel

    packs = [engine.pack(s) for s in scens]
    key = lanes.batch_key(packs, scens[0].solver.sign_evaluation == "held")
    shared = key[8]  # the reference table shared by every run
    fn = lanes.kernel_for(key)
    W = lanes.pack_blocks(packs)
    rtab = np.stack([p.rtab for p in packs])
    dtab = np.stack([p.dtab for p in packs])
    n = len(packs)
    lane = np.empty((n, lanes.NY))
    for blk in range(W.shape[0]):
        w = W[blk].reshape(lanes.N_ROWS, lanes.L)
        for b in range(lanes.L):
            w[lanes.R_Y : lanes.R_Y + lanes.NY, b] = states[min(blk * lanes.L + b, n - 1)]
        w[lanes.R_K : lanes.R_K + lanes.NY] = 0.0
        tmp = np.zeros(24)
        lanes._time_inputs(W[blk], t, rtab, dtab, blk * lanes.L, n, shared, False, tmp)
        fn.stage(W[blk], 1e-3, 0.0, 0, 1 if key[5] else 0, tuple(tmp[:16]))
        for b in range(lanes.L):
            if blk * lanes.L + b < n:
                lane[blk * lanes.L + b] = w[lanes.R_K : lanes.R_K + lanes.NY, b]
    scalar = np.array(
        [
            kernel.rhs_single(t, states[r], p.cid, p.pp, p.cp, p.rtab, p.dtab)
            for r, p in enumerate(packs)
        ]
    )
    return lane, scalar


def _assert_same_derivatives(scens, seed=0):
    """At random states (around the paper's trajectory) and at times inside every
    reference and disturbance window, the two kernels' derivatives agree to 1e-12 of each
    entry's magnitude (sgn() arguments are far from zero there, so no sign can differ)."""
    rng = np.random.default_rng(seed)
    y0 = engine.pack(scens[0]).y0
    ny = y0.size
    for t in (0.5, 8.0, 25.0, 31.0):
        states = y0 + rng.normal(0.0, 0.3, (len(scens), ny)) * np.maximum(np.abs(y0), 1.0)
        lane, scalar = _derivatives(scens, t, states)
        active = (
            lanes.NY if lanes.batch_key([engine.pack(scens[0])], False)[0] == 2 else lanes.LS_RED0
        )
        err = np.abs(lane[:, :active] - scalar[:, :active])
        assert np.all(err <= 1e-12 * np.maximum(np.abs(scalar[:, :active]), 1.0)), (
            t,
            err.max(),
            np.unravel_index(err.argmax(), err.shape),
        )


def test_lane_derivative_matches_scalar():
    _assert_same_derivatives(_batch(11, "solver.t_final=1"))


@pytest.fixture(scope="module")
def paper_batch():
    """13 randomised runs (not a multiple of LANES = 8) over the paper's 40 s, both kernels,
    every 2nd step saved."""
    scens = _batch(13)
    return scens, _run(scens, "lanes"), _run(scens, "scalar")


def test_lanes_match_scalar_on_randomised_paper_batch(paper_batch):
    scens, (a, ia), (b, ib) = paper_batch
    assert np.all(ia[:, 0] == 0) and np.array_equal(ia, ib, equal_nan=True)
    _assert_close(a, b)
    # the end state alone, relative to each entry
    end_a, end_b = a[:, -1], b[:, -1]
    big = np.abs(end_b) > 1e-6
    assert np.max(np.abs(end_a - end_b)[big] / np.abs(end_b)[big]) < RTOL


def test_lanes_results_and_metrics_agree(paper_batch):
    """Through simulate_batch: the kernel is recorded in the provenance and the signals
    the metrics are computed from agree."""
    scens = paper_batch[0][:9]
    ra = quadsmc.simulate_batch(_with_kernel(scens, "lanes"))
    rb = quadsmc.simulate_batch(_with_kernel(scens, "scalar"))
    assert ra[0].provenance["kernel"] == "lanes" and rb[0].provenance["kernel"] == "scalar"
    for x, y in zip(ra, rb):
        assert x.status == y.status == "ok"
        for name in STATES + ("u_thrust", "sigma_roll", "sigma_altitude", "k_hat_altitude"):
            if name in y.signals:
                scale = max(np.max(np.abs(y[name])), 1e-12)
                assert np.max(np.abs(x[name] - y[name])) <= RTOL * scale, name


def test_single_run_keeps_scalar_kernel():
    s = paper("solver.t_final=0.01")
    r = quadsmc.simulate(s)
    assert r.provenance["kernel"] == "scalar"


def test_single_paper_run_on_lanes_matches(paper_result):
    """The shipped paper run, asked for on the lane kernel (one block, 15 padding lanes):
    each state within RTOL of its range, or within ten times what the scalar kernel itself
    moves by when the mass moves by one ulp (the smaller of the two directions), where
    that is larger. Measured: the lanes differ by 5.8e-9 of the altitude rate's range and
    by at most 2e-11 elsewhere; one ulp of mass moves the scalar kernel's own altitude rate
    by 1.3e-9 (up) and 3.9e-8 (down) of its range: the run starts in exact hover balance
    (sigma_z = 0), where sgn() is decided by the last bit, so no kernel reproduces that
    state below that level."""
    r = quadsmc.simulate(paper("solver.kernel=lanes"))
    assert r.provenance["kernel"] == "lanes" and r.status == "ok"
    mass = paper().plant.mass
    moved = [
        quadsmc.simulate(paper(f"plant.mass={float(np.nextafter(mass, to))!r}"))
        for to in (np.inf, 0.0)
    ]
    for name in STATES:
        scale = max(np.max(np.abs(paper_result[name])), 1e-3)
        ulp = min(np.max(np.abs(m[name] - paper_result[name])) for m in moved)
        bound = max(RTOL * scale, 10.0 * ulp)
        assert np.max(np.abs(r[name] - paper_result[name])) <= bound, (name, ulp / scale)


def test_divergence_reported_identically():
    """One run of a block made to diverge (a huge roll uncertainty): the same status, state,
    time and step count, NaN rows after it; its block neighbours are unaffected."""
    scens = _batch(10, "solver.t_final=3")
    scens[2] = scens[2].with_overrides(["disturbance.0.amplitude=3000"])
    scens[9] = scens[9].with_overrides(
        ["solver.divergence_limit=1e6", "disturbance.3.amplitude=1e7", "disturbance.3.t_start=1"]
    )
    a, ia = _run(scens, "lanes")
    b, ib = _run(scens, "scalar")
    assert ib[2, 0] != 0 and ib[9, 0] != 0, ib
    assert np.array_equal(ia, ib, equal_nan=True)
    _assert_close(a, b)
    ra = quadsmc.simulate_batch(_with_kernel(scens, "lanes"))
    rb = quadsmc.simulate_batch(_with_kernel(scens, "scalar"))
    assert [r.status for r in ra] == [r.status for r in rb]
    assert ra[2].message == rb[2].message and ra[9].message == rb[9].message


def test_recorded_inputs_agree_with_partial_and_failed_intervals():
    """Both kernels record the input averaged over each saved interval alike: where t_final
    cuts the last interval short (3.0075 s, saved every 8 steps of 0.25 ms: 30 steps over)
    and in the interval in which a run fails (averaged over the steps before it), to the
    kernels' agreement; every recorded input is finite."""
    scens = _batch(10, "solver.t_final=3.0075")
    scens[2] = scens[2].with_overrides(["disturbance.0.amplitude=3000"])
    assert scens[0].solver.n_steps % scens[0].solver.save_every != 0
    ra = quadsmc.simulate_batch(_with_kernel(scens, "lanes"))
    rb = quadsmc.simulate_batch(_with_kernel(scens, "scalar"))
    assert rb[2].status == "diverged" and rb[2].t.size < rb[0].t.size
    for x, y in zip(ra, rb):
        assert x.t.size == y.t.size
        for name in ("roll_torque", "pitch_torque", "yaw_torque", "thrust"):
            assert np.all(np.isfinite(y[name])), name
            scale = max(np.max(np.abs(y[name])), 1e-6)
            assert np.max(np.abs(x[name] - y[name])) <= RTOL * scale, name


@pytest.mark.parametrize(
    "overrides",
    [
        ("controller.rotor_rate_model=exact",),
        ("controller.second_layer=false",),
        ("dynamics.model=rigid_body",),
    ],
)
def test_ineligible_option_sets_fall_back_to_scalar(overrides):
    scens = _with_kernel(_batch(9, "solver.t_final=0.05", *overrides), "lanes")
    packs = [engine.pack(s) for s in scens]
    assert lanes.batch_key(packs, False) is None
    assert engine.choose_kernel(packs, scens[0].solver) == ("scalar", None)
    r = quadsmc.simulate_batch(scens)
    assert r[0].provenance["kernel"] == "scalar" and r[0].status == "ok"


def test_mixed_option_sets_fall_back_to_scalar():
    scens = _batch(8, "solver.t_final=0.05")
    scens[3] = scens[3].with_overrides(["controller.adaptation_law=leakage"])
    packs = [engine.pack(s) for s in _with_kernel(scens, "lanes")]
    assert lanes.batch_key(packs, False) is None


def test_auto_needs_enough_runs():
    scens = _batch(engine.AUTO_LANES_MIN_RUNS - 1, "solver.t_final=0.05")
    packs = [engine.pack(s) for s in scens]
    assert engine.choose_kernel(packs, scens[0].solver)[0] == "scalar"
    packs = [engine.pack(s) for s in _batch(engine.AUTO_LANES_MIN_RUNS, "solver.t_final=0.05")]
    assert engine.choose_kernel(packs, scens[0].solver)[0] == "lanes"


def test_kernel_option_validated():
    with pytest.raises(ConfigError) as exc:
        paper("solver.kernel=simd")
    msg = str(exc.value)
    assert "solver.kernel" in msg and all(k in msg for k in ("'auto'", "'scalar'", "'lanes'"))
    assert paper().solver.kernel == "auto"
    with pytest.raises(ValueError, match="solver.kernel"):
        quadsmc.simulate_batch(
            [paper("solver.t_final=0.01"), paper("solver.t_final=0.01", "solver.kernel=scalar")]
        )


def test_terminal_exponent_in_fifths_is_a_compile_time_option():
    """gamma = 0.6 on every channel of every run (the paper's) compiles the fifth-root
    power (key entry 3), 0.8 the other fifth (4); any other gamma, on one channel or one
    run of the batch, the log/exp power (0)."""
    packs = [engine.pack(s) for s in _batch(3, "solver.t_final=0.05")]
    assert lanes.batch_key(packs, False)[9] == 3
    other = [
        engine.pack(s)
        for s in _batch(2, "solver.t_final=0.05", "controller.gamma=[0.6,0.6,0.7,0.6]")
    ]
    assert lanes.batch_key(other, False)[9] == 0
    assert lanes.batch_key(packs + other[:1], False)[9] == 0
    assert lanes.batch_key([engine.pack(paper("controller.gamma=0.8"))], False)[9] == 4


@pytest.mark.slow  # a lane specialisation (log and exp) compiled for it alone
def test_log_exp_terminal_power_matches_scalar():
    """Exponents that are not fifths (the stage's log/exp power): derivatives at random
    states and 3 s trajectories against the scalar kernel (libm's pow)."""
    scens = _batch(11, "solver.t_final=3", "controller.gamma=[0.7,0.6,0.65,0.55]")
    assert lanes.batch_key([engine.pack(s) for s in scens], False)[9] == 0
    _assert_same_derivatives(scens)
    a, ia = _run(scens, "lanes")
    b, ib = _run(scens, "scalar")
    assert np.array_equal(ia, ib, equal_nan=True)
    _assert_close(a, b)


@pytest.mark.skipif(
    os.environ.get("QUADSMC_TEST_ALL_LANES") != "1",
    reason="compiles one lane kernel per option set (~15-30 s each); "
    "QUADSMC_TEST_ALL_LANES=1 runs it",
)
@pytest.mark.parametrize(
    "overrides",
    [
        ("controller.acceleration_source=nominal",),
        ("controller.acceleration_source=estimated",),
        ("solver.sign_evaluation=held",),
        (
            "controller.singularity_remedy=threshold",
            "controller.norm_regularisation=floor",
            "controller.adaptation_law=plestan",
        ),
        ("controller.gamma=0.8",),
    ],
)
def test_other_option_sets_match_scalar(overrides):
    """The derivatives agree at random states; trajectories over 1 s only: with the
    differentiator's sgn() (estimated) or the plestan law, a sign taken on the other side
    of zero by one rounding grows into differences of 1e-9 within seconds (and of the
    chattering's own size after 5 s with the differentiator), in either kernel. The runs
    start 1 mm off the altitude reference (`OFF_BALANCE_START`): from the paper's start, the
    nominal source's model sees its altitude exactly balanced (sigma_z = 0 and its rate 0),
    so sgn() is decided by the last bit, which the two kernels round differently (2.8e-6
    of the altitude rate's range after 1 s, measured with strict IEEE kernels)."""
    scens = _batch(11, "solver.t_final=1", OFF_BALANCE_START, *overrides)
    _assert_same_derivatives(scens)
    a, ia = _run(scens, "lanes")
    b, ib = _run(scens, "scalar")
    assert np.array_equal(ia, ib, equal_nan=True)
    _assert_close(a, b)


def test_function_attributes_reach_llvm():
    """The stage's two LLVM function attributes (`lanes._function_attribute`) are set: a
    later llvmlite that refused them would silently cost the 512-bit vectors and the
    inlined stage (docs/performance.md)."""
    import numba

    @numba.njit(cache=False)
    def probe(x):
        lanes._wide_vectors()
        lanes._inline_into_callers()
        return x + 1.0

    assert probe(1.0) == 2.0
    ir = next(iter(probe.inspect_llvm().values()))
    attrs = " ".join(line for line in ir.splitlines() if line.startswith("attributes #"))
    assert '"prefer-vector-width"="512"' in attrs and "alwaysinline" in attrs
