"""The lane kernel for the baselines on the ideal paper plant: PID, backstepping (and
integral backstepping), sliding mode (and its boundary layer), super-twisting and adaptive
sliding mode, 16 runs per block as for the proposed controller (`quadsmc.sim.lanes`).

Each law's commanded channel acceleration and state derivative is written once more here on
scalars (`_pid` ... `_adaptive_smc`), straight-line code that LLVM vectorises over the
lanes; each names its twin, the law's ``_command``/``derivative`` in
`quadsmc.controllers`, and tests/sim/test_lane_baselines.py holds the two equal (the
same saved states to 1e-11 relative, the same statuses) for every law and option. The
plant (`quadsmc.sim.lanes.plant`), the block loop and the batch driver
(`quadsmc.sim.lanes.kernel.drivers`) are the proposed controller's.

What the block array holds for a baseline: the closed-loop state in the first 12 +
``N_CSTATE`` state rows (the other state rows stay 0, their limits infinite), the plant's
parameters in the plant rows (`_PLANT`), and the law's whole packed parameter vector in
the controller rows, read at the law module's own ``C_*`` offsets (so the two cannot
disagree on a layout). Only the trajectory is saved (no Monte Carlo record: a study of a
baseline runs its chunks through `quadsmc.sim.engine.simulate_batch`, which picks this
kernel).

Eligible (`baseline_key`): every run with the same baseline law, the ideal plant
(``dynamics.model = "paper"``, ideal actuators and sensors, continuous control, no wind,
no position loop) and disturbances of the four built-in kinds.
"""

from __future__ import annotations

import math
import threading
from typing import NamedTuple

import numba
import numpy as np

from quadsmc.controllers import adaptive_smc as ASMC
from quadsmc.controllers import backstepping as BS
from quadsmc.controllers import pid as PID
from quadsmc.controllers import smc as SMC
from quadsmc.controllers import supertwisting as STW
from quadsmc.core.jit import FASTMATH, function_copy, jit
from quadsmc.core.vmath import vsincos
from quadsmc.inputs.disturbances import DIST_PULSE, DIST_RATE_SINE, DR
from quadsmc.sim.lanes.kernel import cache_name, drivers
from quadsmc.sim.lanes.plant import _disturbances, _ideal_plant
from quadsmc.sim.lanes.rows import (
    _PLANT,
    N_C,
    N_ROWS,
    N_W,
    NY,
    R_C,
    R_K,
    R_LIM,
    R_LIVE,
    R_P,
    R_REF,
    R_Y,
    L,
)
from quadsmc.sim.lanes.steps import _put, _weigh
from quadsmc.sim.lanes.vector import _inline_into_callers, _sign, _wide_vectors
from quadsmc.vehicle.assembly import E
from quadsmc.vehicle.paper_model import (
    P_G,
    P_GYRO_X,
    P_GYRO_Y,
    P_INV_IX,
    P_INV_IY,
    P_INV_IZ,
    P_INV_MASS,
    P_MASS,
    P_RATIO_X,
    P_RATIO_Y,
    P_RATIO_Z,
)

#: The baseline laws this kernel has: their modules, by name (their kernel ids are their
#: positions in `quadsmc.controllers.registry.LAWS`).
LANE_LAWS = {"pid": PID, "backstepping": BS, "smc": SMC, "supertwisting": STW, "adaptive_smc": ASMC}

#: The law's number in the stage (a compile-time constant), by module.
_LAW_NUMBER = {m: k for k, m in enumerate(LANE_LAWS.values())}


class BaselineLaneOptions(NamedTuple):
    """The compile-time options of a batch of one baseline law (`baseline_key`); one kernel
    is compiled per value (`baseline_kernel_for`)."""

    family: str  #: "baseline" (the proposed controller's keys are `LaneOptions`)
    law: int  #: position in `LANE_LAWS`
    held: bool  #: sgn() held over each RK4 step (False for the laws without sgn())
    rate_sine_mask: int  #: bit per disturbance channel with a rate_sine term (merged)
    shared_reference: bool  #: every run has the same reference table


def _law_of(cid: int):
    from quadsmc.controllers.registry import law_modules

    mods = law_modules()
    return mods[cid] if 0 <= cid < len(mods) and mods[cid] in _LAW_NUMBER else None


def baseline_key(packs, held) -> BaselineLaneOptions | None:
    """The option set of packed runs of one baseline law on the ideal plant, or None when
    this kernel cannot run them."""
    law = _law_of(int(packs[0].cid))
    if law is None:
        return None
    mask = 0
    for p in packs:
        if p.cid != packs[0].cid or p.pp[E.ideal] != 1.0:
            return None
        if p.y0.size != 12 + law.N_CSTATE or p.cp.size != law.N_CPARAM or p.cp.size > N_C:
            return None
        kinds = p.dtab[:, DR.kind].astype(int)
        if np.any((kinds < 0) | (kinds > DIST_PULSE)):
            return None
        for ch, kind in zip(p.dtab[:, DR.channel].astype(int), kinds):
            if kind == DIST_RATE_SINE:
                mask |= 1 << ch
    rshared = all(
        p.rtab.shape == packs[0].rtab.shape and np.array_equal(p.rtab, packs[0].rtab) for p in packs
    )
    signs = law in (SMC, STW, ASMC)
    return BaselineLaneOptions("baseline", _LAW_NUMBER[law], bool(held) and signs, mask, rshared)


def baseline_blocks(packs) -> np.ndarray:
    """Block arrays W (blocks, N_W) of packed baseline runs (the module docstring says what
    they hold); the last block is padded with copies of the last run (never reported)."""
    n = len(packs)
    nblk = -(-n // L)
    pad = np.minimum(np.arange(nblk * L), n - 1)
    ny = packs[0].y0.size
    y0 = np.stack([p.y0 for p in packs])[pad]
    pp = np.stack([p.pp for p in packs])[pad]
    cp = np.stack([p.cp for p in packs])[pad]
    W = np.zeros((nblk * L, N_ROWS))
    W[:, R_Y : R_Y + ny] = y0
    W[:, R_P : R_P + len(_PLANT)] = pp[:, list(_PLANT)]
    W[:, R_C : R_C + cp.shape[1]] = cp
    W[:, R_LIM : R_LIM + NY] = math.inf
    W[:, R_LIM : R_LIM + ny] = packs[0].limits
    W[:n, R_LIVE] = 1.0
    return np.ascontiguousarray(W.reshape(nblk, L, N_ROWS).transpose(0, 2, 1)).reshape(nblk, N_W)


# ---- the laws, per channel (twins of the law modules' own) ----------------------------
@jit
def _pid(W, c, i, e, edot, rdd, z, b, held, h):
    """`quadsmc.controllers.pid._command` and ``derivative``: (a_i, zeta_i')."""
    a = (
        -W[c + (PID.C_KP + i) * L] * e
        - W[c + (PID.C_KI + i) * L] * z
        - W[c + (PID.C_KD + i) * L] * edot
        + W[c + PID.C_FF_REF * L] * rdd
    )
    return a, e


@jit
def _backstepping(W, c, i, e, edot, rdd, z, b, held, h):
    """`quadsmc.controllers.backstepping._command` and ``derivative``: (a_i, chi_i')."""
    c1 = W[c + (BS.C_C1 + i) * L]
    lam = W[c + (BS.C_LAMBDA + i) * L]
    z2 = edot + c1 * e + lam * z
    a = rdd - c1 * edot - lam * e - e - W[c + (BS.C_C2 + i) * L] * z2
    return a, e


@jit
def _smc(W, c, i, e, edot, rdd, z, b, held, h):
    """`quadsmc.controllers.smc._command` (sgn() or, with a boundary layer phi > 0, sat()):
    (a_i, 0; no state)."""
    slope = W[c + (SMC.C_SLOPE + i) * L]
    s = edot + slope * e
    phi = W[c + (SMC.C_PHI + i) * L]
    # sgn() unconditionally (the store of a held sign must not depend on the lane: a
    # conditional store would stop the vectorisation); with phi > 0 it is not used
    sg = _sign(W, b, i, s, held, h)
    switch = min(1.0, max(-1.0, s / phi)) if phi > 0.0 else sg
    return rdd - slope * edot - W[c + (SMC.C_K + i) * L] * switch - W[
        c + (SMC.C_Q + i) * L
    ] * s, 0.0


@jit
def _supertwisting(W, c, i, e, edot, rdd, z, b, held, h):
    """`quadsmc.controllers.supertwisting._command` and ``derivative``: (a_i, v_i')."""
    slope = W[c + (STW.C_SLOPE + i) * L]
    s = edot + slope * e
    a = rdd - slope * edot - W[c + (STW.C_K1 + i) * L] * math.copysign(math.sqrt(abs(s)), s) + z
    return a, -W[c + (STW.C_K2 + i) * L] * _sign(W, b, i, s, held, h)


@jit
def _adaptive_smc(W, c, i, e, edot, rdd, z, b, held, h):
    """`quadsmc.controllers.adaptive_smc._command` and ``derivative``: (a_i, K_i')."""
    slope = W[c + (ASMC.C_SLOPE + i) * L]
    s = edot + slope * e
    a = rdd - slope * edot - z * _sign(W, b, i, s, held, h)
    grow = _sign(W, b, 4 + i, abs(s) - W[c + (ASMC.C_EPS + i) * L], held, h)
    mu = W[c + (ASMC.C_MU + i) * L]
    return a, (W[c + (ASMC.C_RATE + i) * L] * abs(s) * grow if z > mu else mu)


_LAWS = (_pid, _backstepping, _smc, _supertwisting, _adaptive_smc)


# ---- the kernel ------------------------------------------------------------------------
def baseline_kernel_for(key):
    """The compiled block integrator for one baseline option set (`BaselineLaneOptions`),
    compiled once per process (cached on disk by numba); the same call signature as
    `quadsmc.sim.lanes.kernel_for`'s, ``serial`` twin included."""
    key = BaselineLaneOptions(*key)
    fn = _KERNELS.get(key)
    if fn is None:
        with _KERNELS_LOCK:
            fn = _KERNELS.get(key)
            if fn is None:
                fn = _KERNELS[key] = _build_baseline(*key)
    return fn


_KERNELS: dict = {}


_KERNELS_LOCK = threading.Lock()


def _build_baseline(FAMILY, LAW, HELD, MASK, RSHARED):
    module = list(LANE_LAWS.values())[LAW]
    NC = module.N_CSTATE
    NA = 12 + NC
    PIDLAW = module is PID
    CM = module.C_MODEL
    RS0 = (MASK & 1) != 0
    RS1 = (MASK & 2) != 0
    RS2 = (MASK & 4) != 0
    RS3 = (MASK & 8) != 0
    RS4 = (MASK & 16) != 0
    RS5 = (MASK & 32) != 0

    def stage(W, dt, c_in, st, h, q):
        """One RK4 stage of every lane (`quadsmc.sim.lanes.kernel`'s stage, this law's
        controller): the closed loop at Y + c_in K and its share of the update."""
        _wide_vectors()
        _inline_into_callers()
        if LAW < 0:  # never: LAW is referenced so that it keys numba's cache (_law_ does not)
            return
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
            z0 = z1 = z2 = z3 = 0.0
            if NC:
                z0 = W[(R_Y + 12) * L + b] + c_in * W[(R_K + 12) * L + b]
                z1 = W[(R_Y + 13) * L + b] + c_in * W[(R_K + 13) * L + b]
                z2 = W[(R_Y + 14) * L + b] + c_in * W[(R_K + 14) * L + b]
                z3 = W[(R_Y + 15) * L + b] + c_in * W[(R_K + 15) * L + b]
            if not RSHARED:
                q0 = W[(R_REF + 0) * L + b]
                q1 = W[(R_REF + 1) * L + b]
                q2 = W[(R_REF + 2) * L + b]
                q4 = W[(R_REF + 4) * L + b]
                q5 = W[(R_REF + 5) * L + b]
                q6 = W[(R_REF + 6) * L + b]
                q8 = W[(R_REF + 8) * L + b]
                q9 = W[(R_REF + 9) * L + b]
                q10 = W[(R_REF + 10) * L + b]
                q12 = W[(R_REF + 12) * L + b]
                q13 = W[(R_REF + 13) * L + b]
                q14 = W[(R_REF + 14) * L + b]
            p = R_P * L + b
            c = R_C * L + b
            sphi, cphi = vsincos(y0)
            stheta, ctheta = vsincos(y1)

            # the law, channel by channel: e = y - r, e' = y' - r', r''
            a0, dz0 = _law_(W, c, 0, y0 - q0, y6 - q1, q2, z0, b, HELD, h)
            a1, dz1 = _law_(W, c, 1, y1 - q4, y7 - q5, q6, z1, b, HELD, h)
            a2, dz2 = _law_(W, c, 2, y2 - q8, y8 - q9, q10, z2, b, HELD, h)
            a3, dz3 = _law_(W, c, 3, y3 - q12, y9 - q13, q14, z3, b, HELD, h)
            if PIDLAW:
                # pid.output: tau_i = a_i / g_i, T = m (a_4 + g) / (c phi c theta)
                u0 = a0 / W[c + (CM + P_INV_IX) * L]
                u1 = a1 / W[c + (CM + P_INV_IY) * L]
                u2 = a2 / W[c + (CM + P_INV_IZ) * L]
                a3 = a3 + W[c + PID.C_FF_GRAVITY * L] * W[c + (CM + P_G) * L]
                tilt = cphi * ctheta if W[c + PID.C_TILT * L] != 0.0 else 1.0
                u3 = W[c + (CM + P_MASS) * L] * a3 / tilt
            else:
                # base.inputs_for_accelerations: u_i = (a_i - f_i) / g_i, Omega = 0
                om0 = 0.0
                u0 = (
                    a0
                    - (
                        y7 * y8 * W[c + (CM + P_RATIO_X) * L]
                        - W[c + (CM + P_GYRO_X) * L] * y7 * om0
                    )
                ) / W[c + (CM + P_INV_IX) * L]
                u1 = (
                    a1
                    - (
                        y6 * y8 * W[c + (CM + P_RATIO_Y) * L]
                        + W[c + (CM + P_GYRO_Y) * L] * y6 * om0
                    )
                ) / W[c + (CM + P_INV_IY) * L]
                u2 = (a2 - y6 * y7 * W[c + (CM + P_RATIO_Z) * L]) / W[c + (CM + P_INV_IZ) * L]
                u3 = (a3 - -W[c + (CM + P_G) * L]) / (ctheta * cphi * W[c + (CM + P_INV_MASS) * L])

            dist = _disturbances(W, b, y6, y7, y8, y9, y10, y11, RS0, RS1, RS2, RS3, RS4, RS5)
            _, ac0, ac1, ac2, ac3, ac4, ac5 = _ideal_plant(
                W, p, y6, y7, y8, u0, u1, u2, u3, dist, sphi, cphi, stheta, ctheta
            )
            _weigh(W, b, 0, u0, st)
            _weigh(W, b, 1, u1, st)
            _weigh(W, b, 2, u2, st)
            _weigh(W, b, 3, u3, st)
            _put(W, b, 0, y6, st, dt6)
            _put(W, b, 1, y7, st, dt6)
            _put(W, b, 2, y8, st, dt6)
            _put(W, b, 3, y9, st, dt6)
            _put(W, b, 4, y10, st, dt6)
            _put(W, b, 5, y11, st, dt6)
            _put(W, b, 6, ac0, st, dt6)
            _put(W, b, 7, ac1, st, dt6)
            _put(W, b, 8, ac2, st, dt6)
            _put(W, b, 9, ac3, st, dt6)
            _put(W, b, 10, ac4, st, dt6)
            _put(W, b, 11, ac5, st, dt6)
            if NC:
                _put(W, b, 12, dz0, st, dt6)
                _put(W, b, 13, dz1, st, dt6)
                _put(W, b, 14, dz2, st, dt6)
                _put(W, b, 15, dz3, st, dt6)

    # the law is a global of the stage, not a closure variable (see kernel.drivers)
    # numbers only (the drivers test KEY[0] >= 0), 100 + LAW apart from the proposed
    # controller's keys, whose first entry is its acceleration source (0..2)
    KEY = (100 + LAW, HELD, MASK, RSHARED)
    stage = numba.njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)(
        function_copy(stage, cache_name(stage, KEY), _law_=_LAWS[LAW])
    )
    return drivers(stage, NA, HELD, RSHARED, KEY, NS=NA)
