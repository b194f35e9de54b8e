"""Super-twisting (second-order sliding-mode) baseline.

Derafa, Benallegue & Fridman (2012), "Super twisting control algorithm for the attitude
tracking of a four rotors UAV", J. Franklin Inst. 349(2), Sec. 4 (their eqs. 25-28, the
algorithm of Levant 1993), applied per channel on the design model of eq. (20), with
e = y - r::

    s   = e' + lambda e
    a   = r'' - lambda e' - k1 |s|^(1/2) sgn(s) + w,     w' = -k2 sgn(s)
    u_i = (a - f_i) / g_i

u is continuous (the switching sits in w'), and s = s' = 0 is reached in finite time when
the derivative of the matched perturbation is bounded by L and the gains are large enough.
The defaults use k1 = 1.5 sqrt(L), k2 = 1.1 L, the tuning Levant (1998, "Robust exact
differentiation") gives for his differentiator; it is not the conservative sufficient
condition of Levant (1993) (for k2 = 1.1 L that asks for k1 >= 9.2 sqrt(L)), but it
converges on every scenario here (tests/controllers/test_baselines.py), and the tuned gains
replace it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from quadsmc.controllers.base import (
    POSITIVE,
    SLIDING_DIAG_FIELDS,
    ChannelGainController,
    diag_layout,
    gain_layout,
    held_sign,
    inputs_for_accelerations,
    linear_surface,
    store_channel,
)
from quadsmc.core.jit import jit
from quadsmc.core.schema import Spec
from quadsmc.vehicle.paper_model import CHANNELS, N_STATE

#: The packed parameters (`quadsmc.controllers.base.gain_layout`), declared once.
PARAMS = gain_layout("SuperTwistingParams", ("slope", "sqrt_gain", "integral_gain"), __name__)
C_SLOPE, C_K1, C_K2, C_MODEL = PARAMS.offsets
N_CPARAM = PARAMS.size
ZO = N_STATE
N_CSTATE = 4  # w, the integral part, per channel
DIAG_FIELDS = SLIDING_DIAG_FIELDS
DIAG = diag_layout("SuperTwistingDiag", DIAG_FIELDS, __name__)
N_DIAG = DIAG.size

SPECS = {
    "slope": Spec("vec4", **POSITIVE),
    "sqrt_gain": Spec("vec4", **POSITIVE),
    "integral_gain": Spec("vec4", **POSITIVE),
}

#: Bounds L of the perturbation's derivative behind the default gains: 10 rad/s^3 on the
#: attitude channels (sin(rate) with angular accelerations of a few rad/s^2), 25 m/s^3 on
#: altitude (the paper's d_z = 20 sin t has a derivative of at most 20).
DEFAULT_LIPSCHITZ = (10.0, 10.0, 10.0, 25.0)


@dataclass(frozen=True)
class SuperTwisting(ChannelGainController):
    """Gains of the super-twisting baseline. Channel order: roll, pitch, yaw, altitude.

    Attributes
    ----------
    slope : tuple of 4 float
        lambda, 1/s, of s = e' + lambda e. Range (0, inf).
    sqrt_gain : tuple of 4 float
        k1, (unit/s^2) / (unit/s)^(1/2). Range (0, inf).
    integral_gain : tuple of 4 float
        k2, unit/s^3. Range (0, inf).

    Notes
    -----
    Defaults: lambda = 2 and k1 = 1.5 sqrt(L), k2 = 1.1 L with L of
    `DEFAULT_LIPSCHITZ`.

    Examples
    --------
    >>> import quadsmc
    >>> c = quadsmc.SuperTwisting(slope=(3.0, 3.0, 3.0, 2.0))
    >>> c.slope, round(c.sqrt_gain[0], 3), c.state_labels[0]
    ((3.0, 3.0, 3.0, 2.0), 4.743, 'w_roll')
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"]).with_controller(
    ...     {"kind": "super_twisting"})
    >>> r = quadsmc.simulate(s)
    >>> r.status, round(float(r["roll"][-1]), 4)     # roll(0) = 0.1 rad, after 0.5 s
    ('ok', 0.0395)
    """

    slope: tuple = (2.0, 2.0, 2.0, 2.0)
    sqrt_gain: tuple = tuple(1.5 * math.sqrt(v) for v in DEFAULT_LIPSCHITZ)
    integral_gain: tuple = tuple(1.1 * v for v in DEFAULT_LIPSCHITZ)

    name = "super_twisting"
    title = "super-twisting (Derafa, Benallegue & Fridman 2012)"
    state_labels = tuple(f"w_{c}" for c in CHANNELS)
    specs = SPECS
    tuning_space = {
        "slope": (0.2, 20.0, "log"),
        "sqrt_gain": (0.1, 50.0, "log"),
        "integral_gain": (0.1, 200.0, "log"),
    }
    params_layout = PARAMS
    diag_fields = DIAG_FIELDS
    n_state = N_CSTATE


@jit
def _command(y, ref, cp, i):
    e, edot, s, a_eq = linear_surface(y, ref, cp[C_SLOPE + i], i)
    return e, edot, s, a_eq - cp[C_K1 + i] * math.copysign(math.sqrt(abs(s)), s) + y[ZO + i]


@jit
def output(t, y, ref, trig, cp, u, hold, sbuf):
    inputs_for_accelerations(
        y,
        trig,
        cp,
        C_MODEL,
        _command(y, ref, cp, 0)[3],
        _command(y, ref, cp, 1)[3],
        _command(y, ref, cp, 2)[3],
        _command(y, ref, cp, 3)[3],
        u,
    )


@jit
def derivative(t, y, ref, trig, cp, dy, accel, cw, hold, sbuf, diag):
    for i in range(4):
        e, edot, s, a = _command(y, ref, cp, i)
        dy[ZO + i] = -cp[C_K2 + i] * held_sign(s, hold, sbuf, i)
        store_channel(diag, i, e, edot, s, a)


#: The classes of this law (`quadsmc.controllers.registry`).
CONTROLLER_CLASSES = (SuperTwisting,)
