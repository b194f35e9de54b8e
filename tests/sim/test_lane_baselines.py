"""The baselines' lane kernel (`quadsmc.sim.lanes.baselines`) against the scalar kernel, law
by law, and how the engine picks it.

The lane stage writes each law's commanded acceleration once more (a twin of the law
module's ``_command``); these tests hold the twins equal, at one stage (every law: the
derivative at random states to 1e-12) and over whole runs. The two kernels differ by the
rounding of the lane kernel's sin/cos (`quadsmc.core.vmath`, a few ulp) and of
floating-point contraction: measured over 40 s, at most 3.4e-16 of each state's largest
magnitude over the batch for PID, backstepping, integral backstepping, SMC (sgn() fresh
or held), its boundary layer and super-twisting with held sgn()
(`python tests/sim/test_lane_baselines.py` prints each law's); the tolerance asserted is
`RTOL`, with the statuses, failing states and times equal. Two laws move by more than
rounding when one ulp changes, the scalar kernel included (`SENSITIVE`).

The stage of every law and PID's whole kernel compile in `make test`; the other laws'
kernels and the held-sgn() variants (about 15-30 s apiece) run with
``QUADSMC_TEST_ALL_LANES=1`` (CI sets it).
"""

from __future__ import annotations

import os

import numpy as np
import pytest

import quadsmc
from conftest import paper
from quadsmc.inputs.references import N_REF, reference
from quadsmc.sim import engine, lanes

RTOL = 1e-11
KINDS = (
    "pid", "backstepping", "integral_backstepping", "smc", "smc_boundary_layer",
    "super_twisting", "adaptive_smc",
)  # fmt: skip
ALL = os.environ.get("QUADSMC_TEST_ALL_LANES") == "1"
_all_only = pytest.mark.skipif(not ALL, reason="QUADSMC_TEST_ALL_LANES=1 runs it")


def _gains(kind):
    """The shipped gains of ``kind`` (as `quadsmc compare` flies it), else its defaults."""
    from quadsmc.studies.comparison import shipped_gains
    from quadsmc.studies.tuning import load_gains

    try:
        return load_gains(shipped_gains(kind))
    except (FileNotFoundError, KeyError, ValueError):
        return {"kind": kind}


def _batch(kind, n, *overrides, seed=5):
    """n randomised paper runs of baseline ``kind``: mass +-20 %, d_z amplitude 10..30."""
    rng = np.random.default_rng(seed)
    base = paper(*overrides).with_controller(_gains(kind))
    return [
        base.with_overrides(
            [
                f"plant.mass={0.65 * (1 + 0.2 * (2 * rng.random() - 1))!r}",
                f"disturbance.3.amplitude={10 + 20 * rng.random()!r}",
            ]
        )
        for _ in range(n)
    ]


def _run(scens, kernel):
    scens = [s.with_overrides([f"solver.kernel={kernel}"]) for s in scens]
    packs = [engine.pack(s) for s in scens]
    which = engine.choose_kernel(packs, scens[0].solver)
    assert which[0] == kernel, which
    means = np.full(
        (len(packs), scens[0].solver.n_steps // scens[0].solver.save_every + 1, 4), np.nan
    )
    saved, info, _ = engine.run_kernel(packs, scens[0].solver, means=means)
    return saved, means, info


def _worst(a, b):
    """Each state's largest difference over the batch against its largest magnitude."""
    assert a.shape == b.shape and np.array_equal(np.isnan(a), np.isnan(b))
    scale = np.maximum(np.nanmax(np.abs(b), axis=(0, 1)), 1e-300)
    return np.nanmax(np.abs(a - b), axis=(0, 1)) / scale


#: The laws whose trajectories move by more than rounding when one ulp changes: measured
#: over 40 s, the scalar kernel against itself with the mass one ulp larger, each state's
#: largest difference against its largest magnitude: super-twisting (sgn() fresh) 2e-4
#: in its integral state, adaptive SMC 0.1 (fresh) and 0.18 (held) in its gains, and 0.05
#: to 0.11 in the plant's states (the gain adaptation switches on sgn(|s| - eps) while |s|
#: stays near eps, and each switch moves the gain); super-twisting with held sgn() keeps
#: its states within RTOL but its input, k1 sqrt|s| sgn(s), moves by 1.7e-10 of its
#: range (the square root's slope near s = 0). For these the lane kernel is held to the
#: scalar kernel's own sensitivity (`ULP_FACTOR` times it, at least `SENSITIVE_FLOOR`);
#: every other law to RTOL.
SENSITIVE = {
    ("super_twisting", False),
    ("super_twisting", True),
    ("adaptive_smc", False),
    ("adaptive_smc", True),
}
ULP_FACTOR = 10.0
#: The least bound for a `SENSITIVE` law (relative): super-twisting's input moves by
#: 1.7e-10 where the scalar kernel's own one-ulp difference stays below 1e-11.
SENSITIVE_FLOOR = 1e-9


def _assert_agree(kind, *overrides, n=13):
    """The lane and scalar kernels on n randomised runs: equal statuses, failing states,
    times and steps; saved states and the inputs the plant integrated within RTOL (or,
    for a `SENSITIVE` law, within ULP_FACTOR times the scalar kernel's difference from
    itself when the mass moves by one ulp). Returns the largest relative difference."""
    scens = _batch(kind, n, *overrides)
    a, ma, ia = _run(scens, "lanes")
    b, mb, ib = _run(scens, "scalar")
    assert np.array_equal(ia, ib, equal_nan=True), (ia, ib)
    err = _worst(a, b)
    merr = _worst(ma[:, :-1], mb[:, :-1])  # the inputs the plant integrated
    held = "solver.sign_evaluation=held" in overrides
    if (kind, held) in SENSITIVE:
        ulp = [
            s.with_overrides([f"plant.mass={float(np.nextafter(s.plant.mass, 1.0))!r}"])
            for s in scens
        ]
        c, mc, _ = _run(ulp, "scalar")
        bound = np.maximum(ULP_FACTOR * _worst(c, b), SENSITIVE_FLOOR)
        assert np.all(err <= bound), f"{kind}: {err.max():.3g} against {bound[err.argmax()]:.3g}"
        mbound = np.maximum(ULP_FACTOR * _worst(mc[:, :-1], mb[:, :-1]), SENSITIVE_FLOOR)
        assert np.all(merr <= mbound), f"{kind} inputs: {merr.max():.3g}"
        return err.max()
    assert np.all(err <= RTOL), f"{kind}: worst {err.max():.3g} (state {err.argmax()})"
    assert np.all(merr <= RTOL), f"{kind} inputs: worst {merr.max():.3g}"
    return err.max()


def _stage_derivatives(scens, t, states):
    """dy/dt of each run at (t, states[r]) from one stage of the lane kernel and from the
    scalar kernel's right-hand side (`quadsmc.sim.scalar.rhs_single`)."""
    from quadsmc.sim import scalar as kernel

    packs = [engine.pack(s) for s in scens]
    key = lanes.baseline_key(packs, scens[0].solver.sign_evaluation == "held")
    fn = lanes.baseline_kernel_for(key)
    W = lanes.baseline_blocks(packs)
    rtab = np.stack([p.rtab for p in packs])
    dtab = np.stack([p.dtab for p in packs])
    n, ny = len(packs), packs[0].y0.size
    lane = np.empty((n, ny))
    for blk in range(W.shape[0]):
        w = W[blk].reshape(lanes.N_ROWS, lanes.L)
        for b in range(lanes.L):
            w[lanes.R_Y : lanes.R_Y + ny, b] = states[min(blk * lanes.L + b, n - 1)]
        w[lanes.R_K : lanes.R_K + lanes.NY] = 0.0
        tmp = np.zeros(24)
        lanes._time_inputs(
            W[blk], t, rtab, dtab, blk * lanes.L, n, key.shared_reference, False, tmp
        )
        fn.stage(W[blk], 1e-3, 0.0, 0, 1 if key.held else 0, tuple(tmp[:16]))
        for b in range(lanes.L):
            if blk * lanes.L + b < n:
                lane[blk * lanes.L + b] = w[lanes.R_K : lanes.R_K + ny, b]
    scalar = np.array(
        [
            kernel.rhs_single(t, states[r], p.cid, p.pp, p.cp, p.rtab, p.dtab)
            for r, p in enumerate(packs)
        ]
    )
    return lane, scalar


def _assert_same_law(kind, *overrides, seed=0):
    """The law twin itself: at random states around the start and at times inside the
    reference's and the disturbances' windows, one lane stage's derivative equals the
    scalar right-hand side's to 1e-12 of each entry's magnitude (the sgn() arguments are
    far from zero there, so no sign can differ)."""
    rng = np.random.default_rng(seed)
    scens = _batch(kind, 11, "solver.t_final=1", *overrides)
    y0 = engine.pack(scens[0]).y0
    for t in (0.5, 8.0, 25.0, 31.0):
        noise = rng.normal(0.0, 0.3, (len(scens), y0.size)) * np.maximum(np.abs(y0), 1.0)
        lane, scalar = _stage_derivatives(scens, t, y0 + noise)
        err = np.abs(lane - scalar)
        assert np.all(err <= 1e-12 * np.maximum(np.abs(scalar), 1.0)), (kind, t, err.max())
    # and near the reference, where s is small: inside a boundary layer (|s| < phi) the
    # law is linear in s, and sgn() and sat() differ there
    ref = np.zeros(N_REF)
    for t in (0.5, 3.0, 12.0):
        reference(t, engine.pack(scens[0]).rtab, ref)
        near = np.tile(y0, (len(scens), 1)) * 0.0
        for i in range(4):
            near[:, i] = ref[4 * i] + rng.normal(0.0, 1e-4, len(scens))
            near[:, 6 + i] = ref[4 * i + 1] + rng.normal(0.0, 1e-4, len(scens))
        near[:, 12:] = y0[12:] + rng.normal(0.0, 1e-4, (len(scens), y0.size - 12))
        lane, scalar = _stage_derivatives(scens, t, near)
        err = np.abs(lane - scalar)
        assert np.all(err <= 1e-12 * np.maximum(np.abs(scalar), 1.0)), (kind, t, err.max())


@pytest.mark.parametrize("kind", KINDS)
def test_each_law_twin_gives_the_scalar_derivative(kind):
    """Every law: one lane stage against the scalar right-hand side (`_assert_same_law`).
    Compiles each law's stage alone (not its block loop: a few seconds each)."""
    _assert_same_law(kind)


@_all_only
@pytest.mark.parametrize("kind", ["smc", "super_twisting", "adaptive_smc"])
def test_each_law_twin_with_held_signs(kind):
    _assert_same_law(kind, "solver.sign_evaluation=held")


def test_pid_lanes_match_scalar():
    """PID over 8 s (the altitude step, the d_z window opening at 5 s)."""
    _assert_agree("pid", "solver.t_final=8")


@_all_only
@pytest.mark.parametrize(
    "kind", ["backstepping", "integral_backstepping", "smc", "smc_boundary_layer",
             "super_twisting", "adaptive_smc"],
)  # fmt: skip
def test_every_baseline_lanes_match_scalar(kind):
    _assert_agree(kind, "solver.t_final=8")


@_all_only
@pytest.mark.parametrize("kind", ["smc", "super_twisting", "adaptive_smc"])
def test_held_sign_lanes_match_scalar(kind):
    """sgn() held over each RK4 step (``solver.sign_evaluation = "held"``): its own kernel."""
    _assert_agree(kind, "solver.t_final=8", "solver.sign_evaluation=held")


def test_auto_picks_the_baseline_lane_kernel_and_saves_what_scalar_saves():
    """``solver.kernel = "auto"`` gives a batch of 16 PID runs to the lane kernel;
    `quadsmc.simulate_batch` then returns results (signals re-evaluated from the saved
    states) equal to the scalar kernel's to RTOL, and says which kernel ran."""
    scens = _batch("pid", engine.AUTO_LANES_MIN_RUNS, "solver.t_final=2")
    packs = [engine.pack(s) for s in scens]
    key = engine.choose_kernel(packs, scens[0].solver)
    assert key[0] == "lanes" and isinstance(key[1], lanes.BaselineLaneOptions), key
    ra = quadsmc.simulate_batch(scens)
    rb = quadsmc.simulate_batch([s.with_overrides(["solver.kernel=scalar"]) for s in scens])
    assert ra[0].provenance["kernel"] == "lanes" and rb[0].provenance["kernel"] == "scalar"
    for x, y in zip(ra, rb):
        assert x.status == y.status
        for name in ("roll", "altitude", "thrust", "roll_torque"):
            scale = max(np.max(np.abs(y[name])), 1e-12)
            assert np.max(np.abs(x[name] - y[name])) <= RTOL * scale, name


def test_divergence_reported_identically():
    """A PID run made to diverge (a huge roll disturbance) in a block of ten: the same
    status, failing state, time and step count as the scalar kernel; its neighbours run on."""
    scens = _batch("pid", 10, "solver.t_final=3")
    scens[2] = scens[2].with_overrides(["disturbance.0.amplitude=3000"])
    a, _, ia = _run(scens, "lanes")
    b, _, ib = _run(scens, "scalar")
    assert ib[2, 0] != 0 and np.all(ib[[0, 1, 3], 0] == 0), ib
    assert np.array_equal(ia, ib, equal_nan=True)
    assert np.all(_worst(a, b) <= RTOL)


@pytest.mark.parametrize(
    "overrides",
    [
        ("dynamics.model=rigid_body",),
        ("actuators.motor_time_constant=0.02",),
        ("control.rate=500",),
        ("sensors.rate_noise=[5e-3, 5e-3, 5e-3, 0.05]",),
    ],
)
def test_ineligible_baseline_runs_fall_back_to_scalar(overrides):
    """The realistic plant's options have no baseline lane kernel: the scalar kernel runs."""
    scens = _batch("pid", 16, "solver.t_final=0.05", *overrides)
    packs = [engine.pack(s) for s in scens]
    assert lanes.baseline_key(packs, False) is None
    assert engine.choose_kernel(packs, scens[0].solver) == ("scalar", None)


def test_mixed_laws_fall_back_to_scalar():
    scens = _batch("pid", 8, "solver.t_final=0.05") + _batch("smc", 8, "solver.t_final=0.05")
    packs = [engine.pack(s) for s in scens]
    assert lanes.baseline_key(packs, False) is None


def test_held_signs_key_only_the_laws_that_switch():
    """sgn() held or not is a compile-time option of the laws that have sgn() only: PID and
    backstepping share one kernel either way."""
    pid = [engine.pack(s) for s in _batch("pid", 2, "solver.t_final=0.05")]
    smc = [engine.pack(s) for s in _batch("smc", 2, "solver.t_final=0.05")]
    assert lanes.baseline_key(pid, True) == lanes.baseline_key(pid, False)
    assert lanes.baseline_key(smc, True) != lanes.baseline_key(smc, False)


if __name__ == "__main__":  # each law's measured agreement over 40 s
    for kind in ("pid", "backstepping", "integral_backstepping", "smc", "smc_boundary_layer",
                 "super_twisting", "adaptive_smc"):  # fmt: skip
        print(kind, f"{_assert_agree(kind, 'solver.t_final=40'):.2e}")
