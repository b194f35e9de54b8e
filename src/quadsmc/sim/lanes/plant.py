"""The ideal paper plant in one lane, shared by every lane stage (the proposed controller's,
`quadsmc.sim.lanes.kernel`, and the baselines', `quadsmc.sim.lanes.baselines`): the
disturbance of the stage (`_disturbances`) and the accelerations of eqs. (16)-(20)
(`_ideal_plant`). The stages read their states and write their derivatives themselves:
moving those 22 loads and 12 stores into functions here cost the lane kernel its
vectorisation (measured: the paper batch 2.5 -> 1.4 x 10^6 steps/s on AVX2).
Straight-line code on scalars, inlined into the stage by LLVM; the ``rs*`` flags are
compile-time constants of the calling stage, folded after inlining."""

from __future__ import annotations

from quadsmc.core.jit import jit
from quadsmc.core.vmath import vsin
from quadsmc.sim.lanes.rows import (
    Q_G,
    Q_GX,
    Q_GY,
    Q_IIX,
    Q_IIY,
    Q_IIZ,
    Q_IM,
    Q_INV_ARM,
    Q_INV_C,
    Q_INV_K,
    Q_RX,
    Q_RY,
    Q_RZ,
    R_DT,
    R_RS,
    L,
)
from quadsmc.sim.lanes.vector import _residual


@jit
def _disturbances(W, b, y6, y7, y8, y9, y10, y11, rs0, rs1, rs2, rs3, rs4, rs5):
    """The disturbance of lane b on (roll, pitch, yaw, altitude, x, y): the time-only part
    plus the rate_sine terms (eq. 62) of the channels flagged ``rs*``."""
    d0 = W[(R_DT + 0) * L + b]
    d1 = W[(R_DT + 1) * L + b]
    d2 = W[(R_DT + 2) * L + b]
    d3 = W[(R_DT + 3) * L + b]
    d4 = W[(R_DT + 4) * L + b]
    d5 = W[(R_DT + 5) * L + b]
    if rs0:
        d0 = d0 + W[(R_RS + 0) * L + b] * vsin(y6)
    if rs1:
        d1 = d1 + W[(R_RS + 1) * L + b] * vsin(y7)
    if rs2:
        d2 = d2 + W[(R_RS + 2) * L + b] * vsin(y8)
    if rs3:
        d3 = d3 + W[(R_RS + 3) * L + b] * vsin(y9)
    if rs4:
        d4 = d4 + W[(R_RS + 4) * L + b] * vsin(y10)
    if rs5:
        d5 = d5 + W[(R_RS + 5) * L + b] * vsin(y11)
    return d0, d1, d2, d3, d4, d5


@jit
def _ideal_plant(W, p, y6, y7, y8, u0, u1, u2, u3, d, sphi, cphi, stheta, ctheta):
    """(Omega, the six accelerations) of the paper's plant, eqs. (16)-(20), for input u
    and disturbance ``d`` (`_disturbances`); ``p``: the lane's plant rows (`_PLANT`)."""
    d0, d1, d2, d3, d4, d5 = d
    om = _residual(u0, u1, u2, u3, W[p + Q_INV_C * L], W[p + Q_INV_ARM * L], W[p + Q_INV_K * L])
    f0 = y7 * y8 * W[p + Q_RX * L] - W[p + Q_GX * L] * y7 * om
    f1 = y6 * y8 * W[p + Q_RY * L] + W[p + Q_GY * L] * y6 * om
    f2 = y6 * y7 * W[p + Q_RZ * L]
    f3 = -W[p + Q_G * L]
    g3 = ctheta * cphi * W[p + Q_IM * L]
    a0 = f0 + W[p + Q_IIX * L] * u0 + d0
    a1 = f1 + W[p + Q_IIY * L] * u1 + d1
    a2 = f2 + W[p + Q_IIZ * L] * u2 + d2
    a3 = f3 + g3 * u3 + d3
    thrust_acc = u3 * W[p + Q_IM * L]
    a4 = -stheta * thrust_acc + d4
    a5 = ctheta * sphi * thrust_acc + d5
    return om, a0, a1, a2, a3, a4, a5
