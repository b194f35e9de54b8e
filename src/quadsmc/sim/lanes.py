"""A lane-vectorised RK4 integrator for batches of the ideal paper plant under ASOTBSMC.

The scalar kernel (`quadsmc.sim.scalar`) evaluates one run at a time and decides every
option of the controller at run time. This one advances ``LANES`` (16) runs at once: one
loop ``for b in range(LANES)`` per RK4 stage whose body is the whole closed loop of lane b,
straight-line code that LLVM vectorises (several runs per instruction). What makes that
possible (see docs/performance.md for the two attempts before it):

* the kernel is **specialised per option set**: the controller's switches (acceleration
  source, singularity remedy, regularisation, adaptation law, sgn() held or per stage),
  the channels that carry a ``rate_sine`` disturbance and whether the terminal exponent
  is 3/5 or 4/5 everywhere (`terminal_fifths`) are compile-time constants of a closure
  (`kernel_for`), so the body evaluates only what the runs use; numeric options (gains,
  use_norm_term's 0/1 weight, thrust bounds, ...) stay per-lane data;
* every per-lane quantity lives in one flat block array ``W`` indexed ``row * LANES + b``
  with ``LANES`` a compile-time constant: LLVM then proves the rows disjoint without a
  run-time check, and per-run scratch stays in local scalars;
* no diagnostics are computed (`quadsmc.sim.scalar.observe` re-evaluates them from the saved
  states), no inner loop and no libm call remain in the body: sin/cos and ``|s|^gamma``
  come from `quadsmc.core.vmath` (``|s|^gamma`` for gamma = 3/5 or 4/5 from a division-free
  fifth root, `_fifths`), square roots from ``sqrt(abs(.))``; the stage is inlined into
  the block's step loop (`_inline_into_callers`).

What depends on time only is evaluated by scalar code before each stage, so it is exactly
the scalar kernel's: the reference (`quadsmc.inputs.references.reference`, once per block and
passed to the lane loop as values when every run has the same table) and the time-only
disturbance terms. Runs differ
from the scalar kernel's only by the rounding of `quadsmc.core.vmath` (a few ulp) and of
floating-point contraction; see tests/sim/test_lanes.py for the agreement measured.

Eligible (`option_key`, `batch_key`): the ideal plant (``dynamics.model = "paper"``,
ideal actuators and sensors, continuous control, no wind, no position loop), controller
``asotbsmc`` with the second layer, ``rotor_rate_model = "neglect"`` and an acceleration
source ``measured``, ``nominal`` or ``estimated``; disturbances of the four built-in
kinds. Everything else runs the scalar kernel.
"""

from __future__ import annotations

import math
import threading
from typing import NamedTuple

import numba
import numpy as np
from numba.extending import intrinsic

from quadsmc.controllers import asotbsmc as A
from quadsmc.controllers.base import sgn
from quadsmc.core.jit import FASTMATH, function_copy, jit
from quadsmc.core.layout import Layout
from quadsmc.core.vmath import _exp_reduced, vlog, vpow, vrfifth, vsin, vsincos
from quadsmc.inputs.disturbances import DIST_PULSE, DIST_RATE_SINE, DIST_SINUSOID, DR
from quadsmc.inputs.references import N_REF, reference
from quadsmc.sim.status import STATUS_LIMIT, STATUS_NONFINITE, STATUS_OK
from quadsmc.vehicle.assembly import E
from quadsmc.vehicle.paper_model import (
    P_G,
    P_GYRO_X,
    P_GYRO_Y,
    P_INV_ARM,
    P_INV_C,
    P_INV_IX,
    P_INV_IY,
    P_INV_IZ,
    P_INV_K,
    P_INV_MASS,
    P_RATIO_X,
    P_RATIO_Y,
    P_RATIO_Z,
)

#: numba-level inlining for log and the fifth root, which LLVM leaves calls in the lane
#: loop (a call stops its vectorisation); everything else is small enough for LLVM's own
#: inliner.
_inline = numba.njit(
    cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False, inline="always"
)
_ilog = _inline(vlog.py_func)
_irfifth = _inline(vrfifth.py_func)


@_inline
def _pows(x, g):
    """(x^g, x^(g - 1)) for x >= 0, by log and exp: the second replaces the division
    x^g / x of dphi (eq. 40)."""
    q = _exp_mid((g - 1.0) * _ilog(x))
    return (0.0 if x == 0.0 else q * x), q


@_inline
def _fifths(x, p):
    """`_pows` for g = p / 5 (p = 3 or 4: the terminal exponents 0.6 and 0.8 in fifths),
    from z = x^(-1/5) (`quadsmc.core.vmath.vrfifth`): x^(g - 1) = z^(5 - p), no logarithm,
    exponential or division; about half the time of `_pows`, within 4 ulp. At x = 0:
    (0, inf)."""
    z = _irfifth(x)
    q = z * z if p == 3 else z
    return (0.0 if x == 0.0 else q * x), q


@_inline
def _exp_mid(y):
    """`quadsmc.core.vmath.vexp` for |y| <= 708, where 2^k is one normal number (y is
    clamped there): the same values without the two-step scaling that denormal results
    need. (g - 1) log|s| stays within +-372 for g in [0.5, 1.5] and every finite s."""
    p, k = _exp_reduced(min(max(y, -708.0), 708.0))
    return p * np.int64((k + 1023) << 52).view(np.float64)


def _function_attribute(attr, doc):
    """An intrinsic that adds the LLVM function attribute ``attr`` to the function that
    calls it (numba offers no per-function switch for either use below)."""

    def add(typingctx):
        def codegen(context, builder, sig, args):
            try:  # llvmlite checks names against a list without string attributes
                set.add(builder.function.attributes, attr)
            except Exception:  # noqa: BLE001 (a later llvmlite: slower, still correct)
                pass
            return context.get_dummy_value()

        return numba.types.none(), codegen

    add.__name__ = add.__qualname__ = "_" + "".join(c if c.isalnum() else "_" for c in attr)
    add.__doc__ = doc
    return intrinsic(add)


_wide_vectors = _function_attribute(
    '"prefer-vector-width"="512"',
    """Ask LLVM for 512-bit vectors in the function that calls this (where the CPU has
    them). LLVM's x86 default is 256 bits even on AVX-512 CPUs, and numba's process-wide
    switch (``NUMBA_CPU_FEATURES``) would change every compiled function and the cache key.
    Without AVX-512 the attribute changes nothing.""",
)
_inline_into_callers = _function_attribute(
    "alwaysinline",
    """Have LLVM inline the function that calls this into its callers (the stage into the
    block's step loop). Too large for LLVM's own threshold, a stage stayed a call, whose
    prologue re-broadcast some 60 polynomial and layout constants to the stack at every
    call (four per step and block); inlined, they are set once per block. Measured 12-15 %
    off a step (docs/performance.md, fifth round).""",
)


#: Runs per block: the lane loop's trip count, a compile-time constant (four 4-wide AVX2
#: vectors; 16 rather than 8 halves the per-block scalar work per run, measured 5 % faster).
LANES = 16
L = LANES

# ---- the block array W, declared once -------------------------------------------------
NY = 12 + A.N_CSTATE  # closed-loop state
#: The plant parameters a lane reads (13), in this order, for the plant and for the
#: controller's design model; ``Q_*`` index them.
_PLANT = (
    P_INV_C,
    P_INV_ARM,
    P_INV_K,
    P_RATIO_X,
    P_RATIO_Y,
    P_RATIO_Z,
    P_GYRO_X,
    P_GYRO_Y,
    P_G,
    P_INV_IX,
    P_INV_IY,
    P_INV_IZ,
    P_INV_MASS,
)
(Q_INV_C, Q_INV_ARM, Q_INV_K, Q_RX, Q_RY, Q_RZ, Q_GX, Q_GY, Q_G, Q_IIX, Q_IIY, Q_IIZ, Q_IM) = range(
    len(_PLANT)
)
#: The controller's parameters in a lane (rows of `ROWS`'s ``controller``): the
#: proposed controller's per-channel parameters (`quadsmc.controllers.asotbsmc.PARAMS`:
#: v is adaptation_rate, lip the differentiator's Lipschitz constants), the singularity
#: band's coefficients r1c, r2c and threshold thr (precomputed per run, `block_arrays`),
#: then its scalars and the design model's inertias (not their inverses).
LANE_CONTROLLER = Layout(
    "LaneController",
    (
        *(
            (f, 4)
            for f in ("alpha", "eta", "beta", "gamma", "b1", "b2", "v", "lip", "r1c", "r2c", "thr")
        ),
        *(
            (f, 1)
            for f in (
                "norm_epsilon",
                "singularity_epsilon",
                "adaptation_threshold",
                "adaptation_floor",
                "adaptation_leakage",
                "lambda0",
                "lambda1",
                "use_norm_term",
                "thrust_min",
                "thrust_max",
                "ix",
                "iy",
                "iz",
            )
        ),
    ),
    module=__name__,
)
C4 = tuple(f for f, w in LANE_CONTROLLER.fields if w == 4)
(
    LP_ALPHA, LP_ETA, LP_BETA, LP_GAMMA, LP_B1, LP_B2, LP_V, LP_LIP, LP_R1C, LP_R2C, LP_THR,
    LP_NEPS, LP_SEPS, LP_ATHR, LP_AFLOOR, LP_ALEAK, LP_LAM0, LP_LAM1, LP_USE_UN, LP_TMIN,
    LP_TMAX, LP_IX, LP_IY, LP_IZ,
) = LANE_CONTROLLER.offsets  # fmt: skip
N_C = LANE_CONTROLLER.size
#: Rows of the block array W (each row holds LANES values, one per run of the block): the
#: state, the previous stage's derivative, k1 + 2 k2 + 2 k3 (+ k4), the held signs (sigma
#: 0..3, differentiator 4..7), the reference (roll, pitch, yaw, altitude, 4 orders each),
#: the time-only disturbance and the summed rate_sine amplitude per channel (6 each), the
#: plant's and the design model's parameters (`_PLANT`), the controller's
#: (`LANE_CONTROLLER`), each state's divergence limit, 1 while the lane's run is alive and
#: reported (else 0), the stage's sigma per channel (for the record), the step's
#: RK4-weighted sum of the stage inputs and the saved interval's sum of those.
ROWS = Layout(
    "LaneRows",
    (
        ("state", NY),
        ("stage_derivative", NY),
        ("rk4_sum", NY),
        ("held_signs", 8),
        ("reference", 16),
        ("time_disturbance", 6),
        ("rate_sine_amplitude", 6),
        ("plant", len(_PLANT)),
        ("design_model", len(_PLANT)),
        ("controller", N_C),
        ("limits", NY),
        ("live", 1),
        ("stage_sigma", 4),
        ("step_input_sum", 4),
        ("interval_input_sum", 4),
    ),
    module=__name__,
)
(
    R_Y, R_K, R_A, R_SB, R_REF, R_DT, R_RS, R_P, R_M, R_C, R_LIM, R_LIVE, R_SIG, R_UB, R_UM,
) = ROWS.offsets  # fmt: skip
N_ROWS = ROWS.size
N_W = N_ROWS * L

ZO = 12
LS_ZETA, LS_INT, LS_U, LS_K = ZO + A.Z_ZETA, ZO + A.Z_INT, ZO + A.Z_U, ZO + A.Z_K
LS_RED0, LS_RED1 = ZO + A.Z_RED0, ZO + A.Z_RED1

#: Acceleration sources this kernel has (the accelerometer's needs the general path).
LANE_SOURCES = (0, 1, 2)


# ---- eligibility and option set -------------------------------------------------------
class RunOptions(NamedTuple):
    """The compile-time options of one packed run (`option_key`)."""

    source: int  #: acceleration source (`quadsmc.controllers.asotbsmc.ACC_SOURCES`)
    remedy: int  #: singularity remedy (``SINGULARITY_REMEDIES``)
    regularisation: int  #: norm regularisation (``NORM_REGULARISATIONS``)
    law: int  #: adaptation law (``ADAPTATION_LAWS``)
    adapt: int  #: 1 when the gain adapts
    held: bool  #: sgn() held over each RK4 step
    rate_sine_mask: int  #: bit per disturbance channel with a rate_sine term
    same_residual: bool  #: the design model's residual rotor speed is the plant's
    terminal_fifths: int  #: gamma = p/5 on every channel (p = 3 or 4), else 0


class LaneOptions(NamedTuple):
    """The compile-time options of a batch (`batch_key`, `chunk_key`): one lane kernel is
    compiled per value (`kernel_for`; `_build` takes them in this order)."""

    source: int
    remedy: int
    regularisation: int
    law: int
    adapt: int
    held: bool
    rate_sine_mask: int  #: the runs' masks merged
    same_residual: bool  #: every run's
    shared_reference: bool  #: every run has the same reference table (once per block)
    terminal_fifths: int  #: every run's, else 0


#: The options every run of a batch must share (the others are merged).
_SHARED = RunOptions._fields[:6]


def option_key(pack, held):
    """The compile-time option set of one packed run (`RunOptions`), or None when the lane
    kernel cannot run it."""
    pp, cp = pack.pp, pack.cp
    if pack.cid != A.ASOTBSMC.kernel_id or pp[E.ideal] != 1.0 or pack.y0.size != NY:
        return None
    if cp.size != A.N_CPARAM or cp[A.C_SECOND_LAYER] != 1.0 or cp[A.C_ORATE] != 0.0:
        return None
    if np.any(cp[A.C_PR_ZETA : A.C_PR_OUTSIDE + 1] != 0.0):
        return None  # the printed forms of the law (docs/errata.md) run on the scalar kernel
    src = int(cp[A.C_ACC])
    if src not in LANE_SOURCES:
        return None
    kinds = pack.dtab[:, DR.kind].astype(int)
    if np.any((kinds < 0) | (kinds > DIST_PULSE)):
        return None
    chans = pack.dtab[:, DR.channel].astype(int)
    mask = 0
    for ch, kind in zip(chans, kinds):
        if kind == DIST_RATE_SINE:
            mask |= 1 << ch
    # The design model's residual rotor speed equals the plant's when both have the same
    # mixer and rotors and the thrust is unbounded (then the plant gets u itself).
    same = same_residual(pp[None], cp[None])
    return RunOptions(
        source=src,
        remedy=int(cp[A.C_SING]),
        regularisation=int(cp[A.C_NREG]),
        law=int(cp[A.C_ALAW]),
        adapt=int(cp[A.C_USE_ADAPT] != 0.0),
        held=bool(held),
        rate_sine_mask=int(mask),
        same_residual=bool(same),
        terminal_fifths=terminal_fifths(cp[None]),
    )


def terminal_fifths(cp):
    """p when every run of stacked controller parameters (runs, N_CPARAM) has the terminal
    exponent gamma = p / 5 on all four channels with p = 3 or 4 (the paper's 0.6, or 0.8),
    else 0: the stage then takes |s|^gamma from a fifth root (`_fifths`) rather than from
    log and exp."""
    g = cp[:, A.C_GAMMA : A.C_GAMMA + 4]
    for p in (3, 4):
        if np.all(g == p / 5.0):
            return p
    return 0


def same_residual(pp, cp):
    """Whether the design model's residual rotor speed equals the plant's for every run of
    stacked plant (runs, ...) and controller (runs, N_CPARAM) parameters: the same mixer
    and rotors, and an unbounded thrust (then the plant gets u itself)."""
    return bool(
        all(np.all(cp[:, A.C_MODEL + k] == pp[:, k]) for k in (P_INV_C, P_INV_ARM, P_INV_K))
        and np.all(cp[:, A.C_TMIN] == -math.inf)
        and np.all(cp[:, A.C_TMAX] == math.inf)
    )


def batch_key(packs, held):
    """The option set shared by every run (`LaneOptions`), or None: `option_key` with the
    rate_sine masks merged, the residual rotor speed and the terminal exponent in fifths
    kept only where every run has them, and whether every run has the same reference
    table. `kernel_for` takes it."""
    keys = [option_key(p, held) for p in packs]
    if any(k is None for k in keys):
        return None
    first = keys[0]
    if any(k[: len(_SHARED)] != first[: len(_SHARED)] for k in keys):
        return None
    mask = 0
    for k in keys:
        mask |= k.rate_sine_mask
    rshared = all(
        p.rtab.shape == packs[0].rtab.shape and np.array_equal(p.rtab, packs[0].rtab) for p in packs
    )
    fifths = first.terminal_fifths
    return LaneOptions(
        *first[: len(_SHARED)],
        rate_sine_mask=mask,
        same_residual=all(k.same_residual for k in keys),
        shared_reference=rshared,
        terminal_fifths=fifths if all(k.terminal_fifths == fifths for k in keys) else 0,
    )


def chunk_key(key, pp, cp):
    """The option set (`LaneOptions`) of a batch whose runs share the reference table and
    the option set ``key`` (`option_key`) but for the values in their stacked plant
    (runs, ...) and controller (runs, N_CPARAM) parameters: what `batch_key` gives them,
    from the arrays."""
    key = RunOptions(*key)
    return LaneOptions(
        *key[: len(_SHARED)],
        rate_sine_mask=key.rate_sine_mask,
        same_residual=same_residual(pp, cp),
        shared_reference=True,
        terminal_fifths=terminal_fifths(cp),
    )


def pack_blocks(packs):
    """Block arrays W (blocks, N_W) for packed runs; the last block is padded with copies
    of the last run (never reported)."""
    return block_arrays(
        np.stack([p.y0 for p in packs]),
        np.stack([p.pp for p in packs]),
        np.stack([p.cp for p in packs]),
        packs[0].limits,
    )


def n_blocks(n_runs: int) -> int:
    """Blocks of `LANES` runs that ``n_runs`` runs take (the last one padded)."""
    return -(-n_runs // L)


def block_arrays(y0, pp, cp, limits):
    """`pack_blocks` from the runs' stacked initial states (runs, NY), plant (runs, ...)
    and controller (runs, N_CPARAM) parameters and the batch's divergence limits (NY,)."""
    n = y0.shape[0]
    nblk = n_blocks(n)
    pad = np.minimum(np.arange(nblk * L), n - 1)
    y0, pp, cp = y0[pad], pp[pad], cp[pad]
    W = np.zeros((nblk * L, N_ROWS))  # (run, row), transposed to (block, row, lane) below
    W[:, R_Y : R_Y + NY] = y0
    W[:, R_P : R_P + 13] = pp[:, list(_PLANT)]
    W[:, R_M : R_M + 13] = cp[:, [A.C_MODEL + k for k in _PLANT]]
    c = W[:, R_C : R_C + N_C]
    for g, off in (
        (LP_ALPHA, A.C_ALPHA),
        (LP_ETA, A.C_ETA),
        (LP_BETA, A.C_BETA),
        (LP_GAMMA, A.C_GAMMA),
        (LP_B1, A.C_B1),
        (LP_B2, A.C_B2),
        (LP_V, A.C_V),
        (LP_LIP, A.C_LIP),
    ):
        c[:, g : g + 4] = cp[:, off : off + 4]
    eps = cp[:, A.C_SEPS]
    for i in range(4):
        gam = cp[:, A.C_GAMMA + i]
        # the scalar kernel's own expressions (libm pow), evaluated once per run
        c[:, LP_R1C + i] = (2.0 - gam) * eps ** (gam - 1.0)
        c[:, LP_R2C + i] = (gam - 1.0) * eps ** (gam - 2.0)
        c[:, LP_THR + i] = gam * eps ** (gam - 1.0)
    for g, off in (
        (LP_NEPS, A.C_NEPS),
        (LP_SEPS, A.C_SEPS),
        (LP_ATHR, A.C_ATHR),
        (LP_AFLOOR, A.C_AFLOOR),
        (LP_ALEAK, A.C_ALEAK),
        (LP_LAM0, A.C_RED0),
        (LP_LAM1, A.C_RED1),
        (LP_USE_UN, A.C_USE_UN),
        (LP_TMIN, A.C_TMIN),
        (LP_TMAX, A.C_TMAX),
    ):
        c[:, g] = cp[:, off]
    c[:, LP_IX] = 1.0 / cp[:, A.C_MODEL + P_INV_IX]
    c[:, LP_IY] = 1.0 / cp[:, A.C_MODEL + P_INV_IY]
    c[:, LP_IZ] = 1.0 / cp[:, A.C_MODEL + P_INV_IZ]
    W[:, R_LIM : R_LIM + NY] = limits  # the scalar kernel's limits of the batch
    W[:n, R_LIVE] = 1.0
    return np.ascontiguousarray(W.reshape(nblk, L, N_ROWS).transpose(0, 2, 1)).reshape(nblk, N_W)


# ---- scalar per-lane pieces (time only) -----------------------------------------------
@jit
def _time_inputs(W, t, rtab, dtab, r0, n_runs, rshared, dshared, tmp):
    """Reference and time-only disturbance rows of every lane at time t: exactly the
    scalar kernel's values (the same functions, the same order of summation).

    ``rshared``: every run has the same reference table (evaluated once per block);
    ``dshared``: the disturbance tables differ only in their amplitudes (each term's time
    factor is evaluated once per block)."""
    last = n_runs - 1
    if rshared:
        reference(t, rtab[r0], tmp)  # read from tmp by the caller
    else:
        for b in range(L):
            reference(t, rtab[min(r0 + b, last)], tmp)
            for k in range(16):
                W[(R_REF + k) * L + b] = tmp[k]
    for k in range(12 * L):
        W[R_DT * L + k] = 0.0  # R_DT and R_RS
    if dshared:
        tab = dtab[r0]
        for row in range(tab.shape[0]):
            f = _time_factor(tab[row], t)
            if f != 0.0:  # (x 1.0 is exact: the scalar kernel's sums, term by term)
                ch = int(tab[row, DR.channel])
                o = ((R_RS if int(tab[row, DR.kind]) == DIST_RATE_SINE else R_DT) + ch) * L
                for b in range(L):
                    W[o + b] += dtab[min(r0 + b, last), row, DR.amplitude] * f
        return
    for b in range(L):
        tab = dtab[min(r0 + b, last)]
        for row in range(tab.shape[0]):
            f = _time_factor(tab[row], t)
            if f != 0.0:
                ch = int(tab[row, DR.channel])
                o = ((R_RS if int(tab[row, DR.kind]) == DIST_RATE_SINE else R_DT) + ch) * L
                W[o + b] += tab[row, DR.amplitude] * f


@jit
def _time_factor(term, t):
    """What multiplies a disturbance term's amplitude at time t (one row of the table,
    `quadsmc.inputs.disturbances.disturbance`): its sine for a sinusoid, 1 while a step, rate_sine
    (whose sin(rate) the lane loop applies) or pulse is on, 0 outside its window."""
    t0 = term[DR.t_start]
    if t < t0 or t >= term[DR.t_end]:
        return 0.0
    kind = int(term[DR.kind])
    if kind == DIST_SINUSOID:
        return math.sin(term[DR.angular_frequency] * t + term[DR.phase])
    if kind == DIST_PULSE and not (t - t0) % term[DR.period] < term[DR.width]:
        return 0.0
    return 1.0


# ---- the vector body's pieces (inlined by LLVM) -----------------------------------------
@jit
def _signed_speed(f, inv_k):
    w = math.sqrt(abs(f) * inv_k)
    return w if f >= 0.0 else -w


@jit
def _residual(u0, u1, u2, u3, inv_c, inv_arm, inv_k):
    """Omega of eq. (18) from the generalised input (plant.residual_rotor_speed)."""
    a = 0.5 * (u3 + u2 * inv_c)
    bb = 0.5 * (u3 - u2 * inv_c)
    f1 = 0.5 * (a - u0 * inv_arm)
    f2 = 0.5 * (bb + u1 * inv_arm)
    f3 = 0.5 * (a + u0 * inv_arm)
    f4 = 0.5 * (bb - u1 * inv_arm)
    return (
        _signed_speed(f2, inv_k)
        + _signed_speed(f4, inv_k)
        - _signed_speed(f1, inv_k)
        - _signed_speed(f3, inv_k)
    )


@jit
def _surface(W, b, i, y_i, dy_i, zeta, integ, acc, rshared, ref):
    """Channel i's backstepping errors and first sliding layer (asotbsmc.derivative):
    (e, z1, z2, mu'', s, s'). With ``rshared`` (a compile-time constant) the reference is
    the block's, passed as values ``ref`` (a load from a fixed place of W in the lane loop
    stops its vectorisation), else each lane's rows."""
    c = R_C * L + b
    if rshared:
        r0, r1, r2, r3 = ref
    else:
        rr = (R_REF + 4 * i) * L + b
        r0, r1, r2, r3 = W[rr], W[rr + L], W[rr + 2 * L], W[rr + 3 * L]
    alpha = W[c + (LP_ALPHA + i) * L]
    eta = W[c + (LP_ETA + i) * L]
    e = y_i - r0
    edot = dy_i - r1
    eddot = acc - r2
    mu = -zeta + r1 - alpha * e
    mudot = -e + r2 - alpha * edot
    muddot = -edot + r3 - alpha * eddot
    z1 = dy_i - mu
    z2 = acc - mudot
    return e, z1, z2, muddot, z1 + eta * integ, z2 + eta * z1


@jit
def _second(W, b, i, s, sdot, z2, muddot, pw, pm1, sing):
    """Channel i's second layer sigma and the bracket of eq. (40) without -f' - g'u and
    the switching terms, given pw = |s|^gamma and pm1 = |s|^(gamma - 1)."""
    c = R_C * L + b
    eta = W[c + (LP_ETA + i) * L]
    beta = W[c + (LP_BETA + i) * L]
    gam = W[c + (LP_GAMMA + i) * L]
    eps_s = W[c + LP_SEPS * L]
    abs_s = abs(s)
    if sing == 0 and abs_s < eps_s:
        r1c = W[c + (LP_R1C + i) * L]
        r2c = W[c + (LP_R2C + i) * L]
        phi = r1c * s + r2c * s * abs_s
        dphi = r1c + 2.0 * r2c * abs_s
    elif abs_s > 0.0:
        phi = math.copysign(pw, s)
        if sing == 1 and abs_s < eps_s:
            dphi = W[c + (LP_THR + i) * L]
        else:
            dphi = gam * pm1
    else:
        phi = 0.0
        dphi = W[c + (LP_THR + i) * L] if sing == 1 else 0.0
    sigma = sdot + beta * phi
    if sing == 2 and abs_s == 0.0 and sdot != 0.0 and sigma != 0.0:
        dphi = gam * vpow(abs(sigma), gam - 1.0)
    return sigma, muddot - eta * z2 - beta * dphi * sdot


@jit
def _adapt(W, b, i, khat, asig, law, adapt):
    """k_hat' (asotbsmc._adaptation)."""
    c = R_C * L + b
    v = W[c + (LP_V + i) * L]
    if adapt == 0:
        return 0.0
    if law == 0:
        return v * asig
    if law == 1:
        dk = v * asig * sgn(asig - W[c + LP_ATHR * L])
        return 0.0 if khat <= W[c + LP_AFLOOR * L] and dk < 0.0 else dk
    if law == 2:
        return v * asig if asig > W[c + LP_ATHR * L] else 0.0
    return v * asig - W[c + LP_ALEAK * L] * (khat - W[c + LP_AFLOOR * L])


@jit
def _sign(W, b, k, v, held, h):
    """sgn(v), or the sign held over the RK4 step (h = 1 stores it, h = 2 reads it)."""
    if not held:
        return sgn(v)
    o = (R_SB + k) * L + b
    s = W[o] if h == 2 else sgn(v)
    W[o] = s
    return s


def kernel_for(key):
    """The compiled block integrator for one option set (`LaneOptions`); compiled once
    per process and option set (cached on disk by numba). Its ``serial`` attribute is the
    same integrator on the calling thread only, the GIL released."""
    fn = _KERNELS.get(key)
    if fn is None:
        with _KERNELS_LOCK:  # Monte Carlo chunks in threads ask for it at once
            fn = _KERNELS.get(key)
            if fn is None:
                fn = _KERNELS[key] = _build(*key)
    return fn


_KERNELS: dict = {}
_KERNELS_LOCK = threading.Lock()


def _build(SRC, SING, NREG, LAW, ADAPT, HELD, MASK, SAME_OMEGA, RSHARED, FIFTHS):
    NA = NY if SRC == 2 else LS_RED0  # states that move (the differentiator's only if used)
    RS0 = (MASK & 1) != 0
    RS1 = (MASK & 2) != 0
    RS2 = (MASK & 4) != 0
    RS3 = (MASK & 8) != 0
    RS4 = (MASK & 16) != 0
    RS5 = (MASK & 32) != 0

    @numba.njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)
    def stage(W, dt, c_in, st, h, q):
        """One RK4 stage of every lane: the closed loop at Y + c_in K, then the stage's
        share of the update (st 0..3: A = k1, A += 2 k, A += 2 k, Y += dt/6 (A + k4)).
        ``h``: how sgn() is held (see `_sign`); ``q``: the block's reference (16 values,
        with RSHARED)."""
        _wide_vectors()
        _inline_into_callers()
        dt6 = dt / 6.0
        (q0, q1, q2, q3, q4, q5, q6, q7, q8, q9, q10, q11, q12, q13, q14, q15) = q
        for b in range(L):
            y0 = W[(R_Y + 0) * L + b] + c_in * W[(R_K + 0) * L + b]
            y1 = W[(R_Y + 1) * L + b] + c_in * W[(R_K + 1) * L + b]
            y2 = W[(R_Y + 2) * L + b] + c_in * W[(R_K + 2) * L + b]
            y3 = W[(R_Y + 3) * L + b] + c_in * W[(R_K + 3) * L + b]
            y6 = W[(R_Y + 6) * L + b] + c_in * W[(R_K + 6) * L + b]
            y7 = W[(R_Y + 7) * L + b] + c_in * W[(R_K + 7) * L + b]
            y8 = W[(R_Y + 8) * L + b] + c_in * W[(R_K + 8) * L + b]
            y9 = W[(R_Y + 9) * L + b] + c_in * W[(R_K + 9) * L + b]
            y10 = W[(R_Y + 10) * L + b] + c_in * W[(R_K + 10) * L + b]
            y11 = W[(R_Y + 11) * L + b] + c_in * W[(R_K + 11) * L + b]
            zt0 = W[(R_Y + LS_ZETA) * L + b] + c_in * W[(R_K + LS_ZETA) * L + b]
            zt1 = W[(R_Y + LS_ZETA + 1) * L + b] + c_in * W[(R_K + LS_ZETA + 1) * L + b]
            zt2 = W[(R_Y + LS_ZETA + 2) * L + b] + c_in * W[(R_K + LS_ZETA + 2) * L + b]
            zt3 = W[(R_Y + LS_ZETA + 3) * L + b] + c_in * W[(R_K + LS_ZETA + 3) * L + b]
            in0 = W[(R_Y + LS_INT) * L + b] + c_in * W[(R_K + LS_INT) * L + b]
            in1 = W[(R_Y + LS_INT + 1) * L + b] + c_in * W[(R_K + LS_INT + 1) * L + b]
            in2 = W[(R_Y + LS_INT + 2) * L + b] + c_in * W[(R_K + LS_INT + 2) * L + b]
            in3 = W[(R_Y + LS_INT + 3) * L + b] + c_in * W[(R_K + LS_INT + 3) * L + b]
            u0 = W[(R_Y + LS_U) * L + b] + c_in * W[(R_K + LS_U) * L + b]
            u1 = W[(R_Y + LS_U + 1) * L + b] + c_in * W[(R_K + LS_U + 1) * L + b]
            u2 = W[(R_Y + LS_U + 2) * L + b] + c_in * W[(R_K + LS_U + 2) * L + b]
            u3 = W[(R_Y + LS_U + 3) * L + b] + c_in * W[(R_K + LS_U + 3) * L + b]
            kh0 = W[(R_Y + LS_K) * L + b] + c_in * W[(R_K + LS_K) * L + b]
            kh1 = W[(R_Y + LS_K + 1) * L + b] + c_in * W[(R_K + LS_K + 1) * L + b]
            kh2 = W[(R_Y + LS_K + 2) * L + b] + c_in * W[(R_K + LS_K + 2) * L + b]
            kh3 = W[(R_Y + LS_K + 3) * L + b] + c_in * W[(R_K + LS_K + 3) * L + b]
            p = R_P * L + b
            m = R_M * L + b
            c = R_C * L + b
            sphi, cphi = vsincos(y0)
            stheta, ctheta = vsincos(y1)

            # controller output: the integrated control, thrust held within its bounds
            uo3 = min(max(u3, W[c + LP_TMIN * L]), W[c + LP_TMAX * L])

            # disturbances: the time-only part plus the rate_sine terms (eq. 62)
            d0 = W[(R_DT + 0) * L + b]
            d1 = W[(R_DT + 1) * L + b]
            d2 = W[(R_DT + 2) * L + b]
            d3 = W[(R_DT + 3) * L + b]
            d4 = W[(R_DT + 4) * L + b]
            d5 = W[(R_DT + 5) * L + b]
            if RS0:
                d0 = d0 + W[(R_RS + 0) * L + b] * vsin(y6)
            if RS1:
                d1 = d1 + W[(R_RS + 1) * L + b] * vsin(y7)
            if RS2:
                d2 = d2 + W[(R_RS + 2) * L + b] * vsin(y8)
            if RS3:
                d3 = d3 + W[(R_RS + 3) * L + b] * vsin(y9)
            if RS4:
                d4 = d4 + W[(R_RS + 4) * L + b] * vsin(y10)
            if RS5:
                d5 = d5 + W[(R_RS + 5) * L + b] * vsin(y11)

            # the plant, eqs. (16)-(20)
            om = _residual(
                u0, u1, u2, uo3, W[p + Q_INV_C * L], W[p + Q_INV_ARM * L], W[p + Q_INV_K * L]
            )
            f0 = y7 * y8 * W[p + Q_RX * L] - W[p + Q_GX * L] * y7 * om
            f1 = y6 * y8 * W[p + Q_RY * L] + W[p + Q_GY * L] * y6 * om
            f2 = y6 * y7 * W[p + Q_RZ * L]
            f3 = -W[p + Q_G * L]
            g3 = ctheta * cphi * W[p + Q_IM * L]
            a0 = f0 + W[p + Q_IIX * L] * u0 + d0
            a1 = f1 + W[p + Q_IIY * L] * u1 + d1
            a2 = f2 + W[p + Q_IIZ * L] * u2 + d2
            a3 = f3 + g3 * uo3 + d3
            thrust_acc = uo3 * W[p + Q_IM * L]
            a4 = -stheta * thrust_acc + d4
            a5 = ctheta * sphi * thrust_acc + d5

            # the controller (asotbsmc.derivative, second layer, Omega' neglected)
            if SAME_OMEGA:
                omm = om  # the same mixer and rotors, the same (unbounded) thrust
            else:
                omm = _residual(
                    u0, u1, u2, u3, W[m + Q_INV_C * L], W[m + Q_INV_ARM * L], W[m + Q_INV_K * L]
                )
            gn0 = W[m + Q_IIX * L]
            gn1 = W[m + Q_IIY * L]
            gn2 = W[m + Q_IIZ * L]
            gn3 = ctheta * cphi * W[m + Q_IM * L]
            if SRC == 0:
                c0 = a0
                c1 = a1
                c2 = a2
                c3 = a3
            elif SRC == 1:
                c0 = y7 * y8 * W[m + Q_RX * L] - W[m + Q_GX * L] * y7 * omm + gn0 * u0
                c1 = y6 * y8 * W[m + Q_RY * L] + W[m + Q_GY * L] * y6 * omm + gn1 * u1
                c2 = y6 * y7 * W[m + Q_RZ * L] + gn2 * u2
                c3 = -W[m + Q_G * L] + gn3 * u3
            else:
                c0 = W[(R_Y + LS_RED1) * L + b] + c_in * W[(R_K + LS_RED1) * L + b]
                c1 = W[(R_Y + LS_RED1 + 1) * L + b] + c_in * W[(R_K + LS_RED1 + 1) * L + b]
                c2 = W[(R_Y + LS_RED1 + 2) * L + b] + c_in * W[(R_K + LS_RED1 + 2) * L + b]
                c3 = W[(R_Y + LS_RED1 + 3) * L + b] + c_in * W[(R_K + LS_RED1 + 3) * L + b]
                rd0 = W[(R_Y + LS_RED0) * L + b] + c_in * W[(R_K + LS_RED0) * L + b]
                rd1 = W[(R_Y + LS_RED0 + 1) * L + b] + c_in * W[(R_K + LS_RED0 + 1) * L + b]
                rd2 = W[(R_Y + LS_RED0 + 2) * L + b] + c_in * W[(R_K + LS_RED0 + 2) * L + b]
                rd3 = W[(R_Y + LS_RED0 + 3) * L + b] + c_in * W[(R_K + LS_RED0 + 3) * L + b]
                lam0 = W[c + LP_LAM0 * L]
                lam1 = W[c + LP_LAM1 * L]
                er0 = rd0 - y6
                er1 = rd1 - y7
                er2 = rd2 - y8
                er3 = rd3 - y9
                sg0 = _sign(W, b, 4, er0, HELD, h)
                sg1 = _sign(W, b, 5, er1, HELD, h)
                sg2 = _sign(W, b, 6, er2, HELD, h)
                sg3 = _sign(W, b, 7, er3, HELD, h)
                lp0 = W[c + LP_LIP * L]
                lp1 = W[c + (LP_LIP + 1) * L]
                lp2 = W[c + (LP_LIP + 2) * L]
                lp3 = W[c + (LP_LIP + 3) * L]
                dr00 = -lam1 * math.sqrt(abs(lp0 * abs(er0))) * sg0 + c0
                dr01 = -lam1 * math.sqrt(abs(lp1 * abs(er1))) * sg1 + c1
                dr02 = -lam1 * math.sqrt(abs(lp2 * abs(er2))) * sg2 + c2
                dr03 = -lam1 * math.sqrt(abs(lp3 * abs(er3))) * sg3 + c3
                dr10 = -lam0 * lp0 * sg0
                dr11 = -lam0 * lp1 * sg1
                dr12 = -lam0 * lp2 * sg2
                dr13 = -lam0 * lp3 * sg3

            e0, z10, z20, md0, sf0, sd0 = _surface(
                W, b, 0, y0, y6, zt0, in0, c0, RSHARED, (q0, q1, q2, q3)
            )
            e1, z11, z21, md1, sf1, sd1 = _surface(
                W, b, 1, y1, y7, zt1, in1, c1, RSHARED, (q4, q5, q6, q7)
            )
            e2, z12, z22, md2, sf2, sd2 = _surface(
                W, b, 2, y2, y8, zt2, in2, c2, RSHARED, (q8, q9, q10, q11)
            )
            e3, z13, z23, md3, sf3, sd3 = _surface(
                W, b, 3, y3, y9, zt3, in3, c3, RSHARED, (q12, q13, q14, q15)
            )
            as0 = abs(sf0)
            as1 = abs(sf1)
            as2 = abs(sf2)
            as3 = abs(sf3)
            if FIFTHS:
                pw0, pm0 = _fifths(as0, FIFTHS)
                pw1, pm1 = _fifths(as1, FIFTHS)
                pw2, pm2 = _fifths(as2, FIFTHS)
                pw3, pm3 = _fifths(as3, FIFTHS)
            else:
                pw0, pm0 = _pows(as0, W[c + LP_GAMMA * L])
                pw1, pm1 = _pows(as1, W[c + (LP_GAMMA + 1) * L])
                pw2, pm2 = _pows(as2, W[c + (LP_GAMMA + 2) * L])
                pw3, pm3 = _pows(as3, W[c + (LP_GAMMA + 3) * L])
            sig0, br0 = _second(W, b, 0, sf0, sd0, z20, md0, pw0, pm0, SING)
            sig1, br1 = _second(W, b, 1, sf1, sd1, z21, md1, pw1, pm1, SING)
            sig2, br2 = _second(W, b, 2, sf2, sd2, z22, md2, pw2, pm2, SING)
            sig3, br3 = _second(W, b, 3, sf3, sd3, z23, md3, pw3, pm3, SING)
            bsum = W[c + LP_B1 * L] * abs(zt0) + W[c + LP_B2 * L] * abs(e0)
            bsum += W[c + (LP_B1 + 1) * L] * abs(zt1) + W[c + (LP_B2 + 1) * L] * abs(e1)
            bsum += W[c + (LP_B1 + 2) * L] * abs(zt2) + W[c + (LP_B2 + 2) * L] * abs(e2)
            bsum += W[c + (LP_B1 + 3) * L] * abs(zt3) + W[c + (LP_B2 + 3) * L] * abs(e3)
            norm2 = sig0 * sig0
            norm2 += sig1 * sig1
            norm2 += sig2 * sig2
            norm2 += sig3 * sig3
            if NREG == 0:
                nden = norm2 + W[c + LP_NEPS * L]
            else:
                nden = max(norm2, W[c + LP_NEPS * L])

            # f' along the motion (Omega held) and -g_4' u_4
            fd0 = -((c1 * y8 + y7 * c2) * W[m + Q_RX * L] - W[m + Q_GX * L] * c1 * omm)
            fd1 = -((c0 * y8 + y6 * c2) * W[m + Q_RY * L] + W[m + Q_GY * L] * c0 * omm)
            fd2 = -(c0 * y7 + y6 * c1) * W[m + Q_RZ * L]
            gdot3 = -(stheta * cphi * y7 + ctheta * sphi * y6) * W[m + Q_IM * L]
            fd3 = -gdot3 * u3
            s0 = _sign(W, b, 0, sig0, HELD, h)
            s1 = _sign(W, b, 1, sig1, HELD, h)
            s2 = _sign(W, b, 2, sig2, HELD, h)
            s3 = _sign(W, b, 3, sig3, HELD, h)
            # 1 / nden and 1 / g_4 from one division; g_1..3 are constants whose
            # reciprocals (the design model's inertias) are per-lane data
            rg = 1.0 / (nden * gn3)
            inv_norm = rg * gn3
            un = W[c + LP_USE_UN * L] * bsum * inv_norm
            du0 = (fd0 + br0 - kh0 * s0 - un * sig0) * W[c + LP_IX * L]
            du1 = (fd1 + br1 - kh1 * s1 - un * sig1) * W[c + LP_IY * L]
            du2 = (fd2 + br2 - kh2 * s2 - un * sig2) * W[c + LP_IZ * L]
            du3 = (fd3 + br3 - kh3 * s3 - un * sig3) * (rg * nden)
            dk0 = _adapt(W, b, 0, kh0, abs(sig0), LAW, ADAPT)
            dk1 = _adapt(W, b, 1, kh1, abs(sig1), LAW, ADAPT)
            dk2 = _adapt(W, b, 2, kh2, abs(sig2), LAW, ADAPT)
            dk3 = _adapt(W, b, 3, kh3, abs(sig3), LAW, ADAPT)
            dz3 = e3
            di3 = z13
            # anti-windup of the thrust (inactive with infinite bounds)
            if (u3 >= W[c + LP_TMAX * L] and du3 > 0.0) or (u3 <= W[c + LP_TMIN * L] and du3 < 0.0):
                du3 = 0.0
                dz3 = 0.0
                di3 = 0.0

            W[(R_SIG + 0) * L + b] = sig0
            W[(R_SIG + 1) * L + b] = sig1
            W[(R_SIG + 2) * L + b] = sig2
            W[(R_SIG + 3) * L + b] = sig3
            # the input the plant got at this stage, RK4-weighted into the step's sum
            # (weights 1, 2, 2, 1; the interval's average is taken in the block loop)
            _weigh(W, b, 0, u0, st)
            _weigh(W, b, 1, u1, st)
            _weigh(W, b, 2, u2, st)
            _weigh(W, b, 3, uo3, st)

            # the stage's derivative, and its share of the RK4 update
            _put(W, b, 0, y6, st, dt6)
            _put(W, b, 1, y7, st, dt6)
            _put(W, b, 2, y8, st, dt6)
            _put(W, b, 3, y9, st, dt6)
            _put(W, b, 4, y10, st, dt6)
            _put(W, b, 5, y11, st, dt6)
            _put(W, b, 6, a0, st, dt6)
            _put(W, b, 7, a1, st, dt6)
            _put(W, b, 8, a2, st, dt6)
            _put(W, b, 9, a3, st, dt6)
            _put(W, b, 10, a4, st, dt6)
            _put(W, b, 11, a5, st, dt6)
            _put(W, b, LS_ZETA, e0, st, dt6)
            _put(W, b, LS_ZETA + 1, e1, st, dt6)
            _put(W, b, LS_ZETA + 2, e2, st, dt6)
            _put(W, b, LS_ZETA + 3, dz3, st, dt6)
            _put(W, b, LS_INT, z10, st, dt6)
            _put(W, b, LS_INT + 1, z11, st, dt6)
            _put(W, b, LS_INT + 2, z12, st, dt6)
            _put(W, b, LS_INT + 3, di3, st, dt6)
            _put(W, b, LS_U, du0, st, dt6)
            _put(W, b, LS_U + 1, du1, st, dt6)
            _put(W, b, LS_U + 2, du2, st, dt6)
            _put(W, b, LS_U + 3, du3, st, dt6)
            _put(W, b, LS_K, dk0, st, dt6)
            _put(W, b, LS_K + 1, dk1, st, dt6)
            _put(W, b, LS_K + 2, dk2, st, dt6)
            _put(W, b, LS_K + 3, dk3, st, dt6)
            if SRC == 2:
                _put(W, b, LS_RED0, dr00, st, dt6)
                _put(W, b, LS_RED0 + 1, dr01, st, dt6)
                _put(W, b, LS_RED0 + 2, dr02, st, dt6)
                _put(W, b, LS_RED0 + 3, dr03, st, dt6)
                _put(W, b, LS_RED1, dr10, st, dt6)
                _put(W, b, LS_RED1 + 1, dr11, st, dt6)
                _put(W, b, LS_RED1 + 2, dr12, st, dt6)
                _put(W, b, LS_RED1 + 3, dr13, st, dt6)

    KEY = (SRC, SING, NREG, LAW, ADAPT, HELD, MASK, SAME_OMEGA, RSHARED, FIFTHS)

    def block(
        W,
        rtab,
        dtab,
        dshared,
        r0,
        n_runs,
        t0,
        dt,
        n0,
        n1,
        n_steps,
        save_every,
        saved,
        means,
        info,
        tmp,
        tab,
        damp,
        dofs,
        rec,
        buf,
    ):
        """RK4 steps n0 .. n1 - 1 (of ``n_steps``) for the runs r0 .. r0 + LANES - 1 of
        block array W. ``tab``: the time inputs of these steps (`_time_table`), or an
        empty array to evaluate them here (runs that differ in more than amplitudes).
        ``rec`` (N_REC * LANES, n_save), unless empty: record the signals `_record` lists
        at every saved sample instead of saving states (only the initial one) and input
        averages. ``means``: each lane's average input over each saved interval, as
        `quadsmc.sim.scalar.integrate_one` computes it (not written when recording: the record
        holds them)."""
        if KEY[0] < 0:  # never: KEY is referenced so that it keys numba's cache
            return
        _wide_vectors()
        if n0 == 0:
            for b in range(L):
                if W[R_LIVE * L + b] != 0.0:
                    _start(W, b, r0 + b, saved, info)
            for k in range(NA * L):
                W[R_K * L + k] = 0.0
        n_live = 0
        for b in range(L):
            if W[R_LIVE * L + b] == 1.0:
                n_live += 1
        if n_live == 0:
            return
        table = tab.shape[0] > 0
        recording = rec.shape[0] > 0
        h1 = 1 if HELD else 0
        h2 = 2 if HELD else 0
        half = 0.5 * dt
        for n in range(n0, n1):
            t = t0 + n * dt
            # one call site of the stage in the step loop, with a run-time stage number
            # (constants would compile one stage per value; inlined, the stage is
            # compiled here and once more for the last sample below)
            for st in range(4):
                k = 0 if st == 0 else (1 if st < 3 else 2)
                if table:
                    if st != 2:
                        _table_inputs(W, tab, n - n0, k, damp, dofs, r0)
                elif st != 2:
                    _time_inputs(
                        W,
                        t + (0.0 if k == 0 else (half if k == 1 else dt)),
                        rtab,
                        dtab,
                        r0,
                        n_runs,
                        RSHARED,
                        dshared,
                        tmp,
                    )
                c_in = 0.0 if st == 0 else (half if st < 3 else dt)
                q = _ref16(tab[n - n0, k]) if table else _ref16(tmp)
                _stage_(W, dt, c_in, st, h1 if st == 0 else h2, q)
                if st == 0 and recording and n % save_every == 0:
                    _record(W, n // save_every, buf)  # f(t_n, y_n) is the sample's
            done = n % save_every  # steps of this saved interval before this one
            if _update(W, NA, dt / 6.0) > 0:
                # lanes that fail now get the average of the interval's earlier steps
                n_live = _diverged(
                    W,
                    r0,
                    n,
                    t + dt,
                    info,
                    n_live,
                    n // save_every,
                    1.0 / (6.0 * done) if done > 0 else 0.0,
                    means,
                )
                if n_live == 0:
                    if recording and done > 0:
                        _record_input(W, rec, n // save_every, 1.0 / (6.0 * done), buf)
                    if recording:
                        _flush(rec, n // save_every + 1, buf)
                    return
            _interval(W, done)
            if (n + 1) % save_every == 0:
                row = (n + 1) // save_every
                scale = 1.0 / (6.0 * save_every)
                if recording:
                    _record_input(W, rec, row - 1, scale, buf)
                else:
                    _save(W, r0, row, saved)
                    _save_means(W, r0, row - 1, scale, means)
        if n1 == n_steps and n_steps % save_every != 0:
            # the last saved sample's interval is cut short by t_final
            last = n_steps // save_every
            scale = 1.0 / (6.0 * (n_steps % save_every))
            if recording:
                _record_input(W, rec, last, scale, buf)
            else:
                _save_means(W, r0, last, scale, means)
        if recording and n1 == n_steps and n_steps % save_every == 0:
            # the last sample has no step after it: one more evaluation at t_N (its input:
            # the one applied at that instant)
            _time_inputs(W, t0 + n_steps * dt, rtab, dtab, r0, n_runs, RSHARED, dshared, tmp)
            _stage_(W, dt, 0.0, 0, h1, _ref16(tmp))
            _record(W, n_steps // save_every, buf)
        if recording and n1 == n_steps:
            _flush(rec, (n_steps // save_every) + 1, buf)
        if n1 == n_steps:
            for b in range(L):
                if W[R_LIVE * L + b] != 0.0:
                    info[r0 + b, 3] = n_steps

    def integrate(
        W, rtab, dtab, dshared, n_runs, t0, dt, n_steps, save_every, saved, means, info, rec, ttab
    ):
        """Classical RK4 over ``n_steps`` of ``dt`` for every block of W, blocks spread
        over the cores (in the ``serial`` twin, all on the calling thread); saves every
        ``save_every``-th state, in ``means`` each saved interval's average input, and
        reports each run's (status, failing state index, failing time, steps taken) in
        ``info`` as
        `quadsmc.sim.scalar.integrate_one` does. ``rec`` (blocks, N_REC * LANES, n_save), or
        `no_record` to save states: record the signals of `_record` at the samples
        instead (``saved`` then gets the initial states only).

        When every run has the same reference and disturbance tables but for the
        amplitudes, the time inputs of ``CHUNK`` steps are evaluated once for the batch
        (`_time_table`) and the blocks advance chunk by chunk (``ttab``: `time_table` of
        the whole horizon, when the caller has it; else `no_table`); otherwise each block
        evaluates its own over the whole horizon."""
        if KEY[0] < 0:
            return
        nblk = W.shape[0]
        tmp = np.zeros((nblk, N_REF))
        shared = RSHARED and dshared
        nd = dtab.shape[1]
        damp = np.zeros((nd, nblk * L))
        for row in range(nd):
            for r in range(nblk * L):
                damp[row, r] = dtab[min(r, n_runs - 1), row, DR.amplitude]
        dofs = np.zeros(nd, dtype=np.int64)
        for row in range(nd):
            ch = int(dtab[0, row, DR.channel])
            dofs[row] = ((R_RS if int(dtab[0, row, DR.kind]) == DIST_RATE_SINE else R_DT) + ch) * L
        full = shared and ttab.shape[0] == n_steps
        tab = ttab if full else np.zeros((CHUNK if shared else 0, 3, 16 + nd))
        buf = np.zeros((nblk if rec.shape[0] == nblk else 1, REC_BUF, N_REC * L))
        # one parallel region per table chunk; one for the whole horizon when the caller
        # gave the table (fewer barriers at which a block on a slower core holds the rest)
        step = n_steps if full or not shared else CHUNK
        for n0 in range(0, n_steps, step):
            n1 = min(n0 + step, n_steps)
            if shared and not full:
                _time_table(tab, rtab[0], dtab[0], t0, dt, n0, n1, tmp[0])
            tb = tab[n0:n1] if full else tab
            for blk in numba.prange(nblk):
                _block_(
                    W[blk],
                    rtab,
                    dtab,
                    dshared,
                    blk * L,
                    n_runs,
                    t0,
                    dt,
                    n0,
                    n1,
                    n_steps,
                    save_every,
                    saved,
                    means,
                    info,
                    tmp[blk],
                    tb,
                    damp,
                    dofs,
                    rec[blk] if rec.shape[0] == nblk else rec[0],
                    buf[blk] if rec.shape[0] == nblk else buf[0],
                )

    # The callees are globals of these two functions, not closure variables: numba keys its
    # cache on a function's closure variables, and a dispatcher pickles differently in
    # every process (the cache would never hit). KEY, a closure variable, keys it instead.
    block = numba.njit(cache=True, error_model="numpy", _nrt=False)(
        function_copy(block, _stage_=stage)
    )
    parallel = numba.njit(cache=True, parallel=True, error_model="numpy")(
        function_copy(integrate, _block_=block)
    )
    # the same driver on the calling thread only, the GIL released: several such calls run
    # at once in threads (quadsmc.studies.montecarlo runs its chunks so), which numba's threading
    # layers do not all allow for parallel regions
    parallel.serial = numba.njit(cache=True, nogil=True, error_model="numpy")(
        function_copy(integrate, integrate.__qualname__ + "_serial", _block_=block)
    )
    parallel.stage = stage
    parallel.block = block
    return parallel


@jit
def _weigh(W, b, j, v, st):
    """Add stage st's value v of input j to the step's RK4-weighted sum (row R_UB + j):
    v at the first stage, + 2 v at the middle two, + v at the last (selects, as `_put`)."""
    o = (R_UB + j) * L + b
    acc = W[o]
    W[o] = v if st == 0 else (acc + 2.0 * v if st < 3 else acc + v)


@jit
def _interval(W, n):
    """Add the step's input sums (R_UB) to the saved interval's (R_UM), which the step
    that starts an interval (``n`` = its steps so far, 0) replaces."""
    for k in range(4 * L):
        W[R_UM * L + k] = (0.0 if n == 0 else W[R_UM * L + k]) + W[R_UB * L + k]


@jit
def _save_means(W, r0, row, scale, means):
    """Each live lane's average input over the interval that starts at saved ``row``."""
    for b in range(L):
        if W[R_LIVE * L + b] != 0.0:
            for j in range(4):
                means[r0 + b, row, j] = W[(R_UM + j) * L + b] * scale


@jit
def _put(W, b, j, k, st, dt6):
    """Row j's stage derivative k: kept for the next stage's input (and, at the last stage,
    for `_update`) and added to the RK4 sum k1 + 2 k2 + 2 k3. Every store is unconditional
    (selects), so the stage number may be a run-time value."""
    ok = (R_K + j) * L + b
    oa = (R_A + j) * L + b
    acc = W[oa]
    W[ok] = k
    W[oa] = k if st == 0 else (acc + 2.0 * k if st < 3 else acc)


#: Steps whose time inputs `_time_table` evaluates at once (3 x 20 doubles per step: 0.5 MB
#: for the paper's tables, in cache while the blocks use it).
CHUNK = 2048


@jit
def _time_table(tab, rtab, dtab, t0, dt, n0, n1, tmp):
    """The time inputs of steps n0 .. n1 - 1 shared by every run: at each step's three
    stage times (t, t + dt/2, t + dt, computed as the block computes them), the 16
    reference values, then each disturbance row's time factor (its sine, or 1 while a
    step, rate_sine or pulse is on, 0 while off), as `_time_inputs` would multiply them by
    each run's amplitude."""
    half = 0.5 * dt
    for n in range(n0, n1):
        t = t0 + n * dt
        for k in range(3):
            tk = t if k == 0 else (t + half if k == 1 else t + dt)
            reference(tk, rtab, tmp)
            row_out = tab[n - n0, k]
            for j in range(16):
                row_out[j] = tmp[j]
            for row in range(dtab.shape[0]):
                row_out[16 + row] = _time_factor(dtab[row], tk)


@jit
def _table_inputs(W, tab, i, k, damp, dofs, r0):
    """The disturbance rows of every lane from `_time_table`'s factors (step i of the
    table, stage time k), each lane's amplitudes ``damp[row, run]`` and each term's row
    of W ``dofs[row]``: `_time_inputs`' sums, term by term in the same order."""
    for j in range(12 * L):
        W[R_DT * L + j] = 0.0  # R_DT and R_RS
    for row in range(damp.shape[0]):
        f = tab[i, k, 16 + row]
        if f != 0.0:
            o = dofs[row]
            for b in range(L):
                W[o + b] += damp[row, r0 + b] * f


@jit
def _update(W, na, dt6):
    """y += dt/6 (k1 + 2 k2 + 2 k3 + k4) for the first na states of every lane, and how
    many states of the block are then outside their limits or not finite (one vectorised
    pass; which lane and state only when there are any)."""
    nb = 0
    for k in range(na * L):
        y = W[R_Y * L + k] + dt6 * (W[R_A * L + k] + W[R_K * L + k])
        W[R_Y * L + k] = y
        nb += 0 if abs(y) <= W[R_LIM * L + k] else 1
    for k in range(na * L, NY * L):
        nb += 0 if abs(W[R_Y * L + k]) <= W[R_LIM * L + k] else 1
    return nb


@jit
def _ref16(tmp):
    """The 16 reference values of roll, pitch, yaw and altitude in ``tmp`` as a tuple."""
    return (
        tmp[0],
        tmp[1],
        tmp[2],
        tmp[3],
        tmp[4],
        tmp[5],
        tmp[6],
        tmp[7],
        tmp[8],
        tmp[9],
        tmp[10],
        tmp[11],
        tmp[12],
        tmp[13],
        tmp[14],
        tmp[15],
    )


@jit
def _start(W, b, r, saved, info):
    info[r, 0] = STATUS_OK
    info[r, 1] = -1.0
    info[r, 2] = np.nan
    info[r, 3] = 0.0
    for j in range(NY):
        saved[r, 0, j] = W[(R_Y + j) * L + b]


@jit
def _diverged(W, r0, n, t, info, n_live, row, scale, means):
    """Report the live lanes whose state left its limits after step n (ending at t), as
    `quadsmc.sim.scalar.integrate_one` does, with their average input over the saved interval
    ``row`` before this step (``scale`` 0: none; not written when ``means`` is empty);
    every lane that left them (reported now, earlier, or padding) becomes a copy of a live
    lane, so the block's next steps stay finite and the fast check stays clean. Returns
    the number of live lanes."""
    for b in range(L):
        for j in range(NY):
            v = W[(R_Y + j) * L + b]
            if not (abs(v) <= W[(R_LIM + j) * L + b]):
                if W[R_LIVE * L + b] != 0.0:
                    r = r0 + b
                    info[r, 0] = STATUS_NONFINITE if not np.isfinite(v) else STATUS_LIMIT
                    info[r, 1] = j
                    info[r, 2] = t
                    info[r, 3] = n + 1
                    if scale > 0.0 and means.shape[1] > row:
                        for c in range(4):
                            means[r, row, c] = W[(R_UM + c) * L + b] * scale
                    W[R_LIVE * L + b] = 0.0
                    n_live -= 1
                W[R_LIVE * L + b] = -1.0  # to be replaced
                break
    src = -1
    for b in range(L):
        if W[R_LIVE * L + b] == 1.0:
            src = b
            break
    if src < 0:
        return 0
    for b in range(L):
        if W[R_LIVE * L + b] == -1.0:
            # (its input sums too: a later record of this lane is never read)
            for k in range(N_ROWS):
                W[k * L + b] = W[k * L + src]
            W[R_LIVE * L + b] = 0.0
    return n_live


#: Signals `_record` keeps per sample (rows of the record, N_REC x LANES, one per signal
#: and lane, each a time series): the four outputs (roll, pitch, yaw, altitude) and the
#: four sigma of eq. (35) at the sample, and the four inputs averaged over the saved
#: interval that starts there as the plant integrated them (`_record_input`; at the last
#: sample, which has no interval after it, the input applied at that instant).
REC_Y, REC_U, REC_SIGMA = 0, 4, 8
N_REC = 12


def no_table():
    """The ``ttab`` argument of a kernel call that evaluates its own time inputs."""
    return np.zeros((0, 3, 1))


def time_table(rtab, dtab, t0, dt, n_steps):
    """The time inputs of every step (`_time_table`) for runs with the reference table
    ``rtab`` and disturbance table ``dtab`` but for the amplitudes: a kernel call's
    ``ttab``, to compute once for many calls (3 x (16 + rows) doubles per step)."""
    tab = np.zeros((n_steps, 3, 16 + dtab.shape[0]))
    _time_table(tab, rtab, dtab, t0, dt, 0, n_steps, np.zeros(N_REF))
    return tab


def no_record():
    """The ``rec`` argument of a kernel call that saves states instead of recording."""
    return np.zeros((1, 0, 0))


def no_means():
    """The ``means`` argument of a recording kernel call (the record holds the inputs)."""
    return np.zeros((1, 0, 4))


#: Samples `_record` gathers per block before writing them to the record (each signal's
#: row of the record is a time series: writing one sample at a time would touch N_REC x
#: LANES pages per sample).
REC_BUF = 64


@jit
def _record(W, row, buf):
    """The sample's outputs and sigma of every lane, after the step's first stage (its
    derivative is f(t_n, y_n)), and the input applied at that instant (replaced by the
    interval's average by `_record_input`, where the sample has an interval), into the
    block's buffer; lanes that are not live are recorded too (never read)."""
    out = buf[row % REC_BUF]
    c = R_C * L
    for j in range(4 * L):
        out[REC_Y * L + j] = W[R_Y * L + j]
        out[REC_U * L + j] = W[(R_Y + LS_U) * L + j]
        out[REC_SIGMA * L + j] = W[R_SIG * L + j]
    for b in range(L):
        out[(REC_U + 3) * L + b] = min(
            max(W[(R_Y + LS_U + 3) * L + b], W[c + LP_TMIN * L + b]), W[c + LP_TMAX * L + b]
        )


@jit
def _record_input(W, rec, row, scale, buf):
    """Saved ``row``'s input averaged over its interval (the interval's sums R_UM times
    ``scale``) into the block's buffer, which goes to the record once full."""
    out = buf[row % REC_BUF]
    for j in range(4 * L):
        out[REC_U * L + j] = W[R_UM * L + j] * scale
    if row % REC_BUF == REC_BUF - 1:
        _flush(rec, row + 1, buf)


@jit
def _flush(rec, end, buf):
    """Write the buffered samples before ``end`` (those since the last full buffer)."""
    start = ((end - 1) // REC_BUF) * REC_BUF
    for j in range(N_REC * L):
        for k in range(start, end):
            rec[j, k] = buf[k - start, j]


@jit
def _save(W, r0, row, saved):
    for b in range(L):
        if W[R_LIVE * L + b] != 0.0:
            r = r0 + b
            for j in range(NY):
                saved[r, row, j] = W[(R_Y + j) * L + b]
