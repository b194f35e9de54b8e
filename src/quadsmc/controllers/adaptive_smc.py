"""Adaptive first-order sliding mode with the gain law of Plestan et al. (2010).

Plestan, Shtessel, Brégeault & Poznyak (2010), "New methodologies for adaptive sliding mode
control", Int. J. Control 83(9), Sec. 3 (their eqs. 8-9), per channel on the design model
of eq. (20), with e = y - r::

    s   = e' + lambda e
    a   = r'' - lambda e' - K sgn(s)
    K'  = Kbar |s| sgn(|s| - eps)    if K > mu
          mu                          if K <= mu   (keeps K positive)
    u_i = (a - f_i) / g_i

K grows until the sliding mode is established (|s| < eps) and then shrinks, so the gain is
no larger than the perturbation needs; unlike the paper's eq. (42) it does not only grow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadsmc.controllers.base import (
    NONNEGATIVE,
    POSITIVE,
    SLIDING_DIAG_FIELDS,
    ChannelGainController,
    diag_layout,
    four_floats,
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
PARAMS = gain_layout(
    "AdaptiveSlidingModeParams",
    ("slope", "adaptation_rate", "adaptation_threshold", "gain_floor"),
    __name__,
)
C_SLOPE, C_RATE, C_EPS, C_MU, C_MODEL = PARAMS.offsets
N_CPARAM = PARAMS.size
ZO = N_STATE
N_CSTATE = 4  # K, the adaptive switching gain, per channel
DIAG_FIELDS = SLIDING_DIAG_FIELDS
DIAG = diag_layout("AdaptiveSlidingModeDiag", DIAG_FIELDS, __name__)
N_DIAG = DIAG.size

SPECS = {
    "slope": Spec("vec4", **POSITIVE),
    "adaptation_rate": Spec("vec4", **POSITIVE),
    "adaptation_threshold": Spec("vec4", **POSITIVE),
    "gain_floor": Spec("vec4", **POSITIVE),
    "initial_gain": Spec("vec4", **NONNEGATIVE),
}


@dataclass(frozen=True)
class AdaptiveSlidingMode(ChannelGainController):
    """Gains of the adaptive sliding-mode baseline. Channel order: roll, pitch, yaw,
    altitude.

    Attributes
    ----------
    slope : tuple of 4 float
        lambda, 1/s, of s = e' + lambda e. Range (0, inf).
    adaptation_rate : tuple of 4 float
        Kbar, (unit/s^2) per (unit/s) per s: how fast K moves. Range (0, inf).
    adaptation_threshold : tuple of 4 float
        eps, unit of s (rad/s or m/s): K grows while |s| > eps and shrinks inside.
        Range (0, inf).
    gain_floor : tuple of 4 float
        mu: K is kept above it, in unit/s^2, by growing at the rate mu (unit/s^3) while
        K <= mu, as in Plestan et al. (one number serves as both). Range (0, inf).
    initial_gain : tuple of 4 float
        K(0), unit/s^2. Range [0, inf).

    Notes
    -----
    Defaults: lambda = 2 (as the other first-order baselines); Kbar = 50 (K reaches the
    20 m/s^2 of the paper's d_z within a second at |s| ~ 0.5 m/s); eps = 0.01 rad/s and
    0.05 m/s; mu = 0.1; K(0) = 1.

    Examples
    --------
    >>> import quadsmc
    >>> c = quadsmc.AdaptiveSlidingMode(initial_gain=(2.0, 2.0, 2.0, 5.0))
    >>> c.initial_gain, c.adaptation_rate[0], c.state_labels[0]
    ((2.0, 2.0, 2.0, 5.0), 50.0, 'k_adaptive_roll')
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"]).with_controller(
    ...     {"kind": "adaptive_smc"})
    >>> r = quadsmc.simulate(s)
    >>> r.status, round(float(r["roll"][-1]), 4)     # roll(0) = 0.1 rad, after 0.5 s
    ('ok', 0.0426)
    """

    slope: tuple = (2.0, 2.0, 2.0, 2.0)
    adaptation_rate: tuple = (50.0, 50.0, 50.0, 50.0)
    adaptation_threshold: tuple = (0.01, 0.01, 0.01, 0.05)
    gain_floor: tuple = (0.1, 0.1, 0.1, 0.1)
    initial_gain: tuple = (1.0, 1.0, 1.0, 1.0)

    name = "adaptive_smc"
    title = "adaptive sliding mode, Plestan et al. (2010) gain law"
    state_labels = tuple(f"k_adaptive_{c}" for c in CHANNELS)
    specs = SPECS
    # eps is kept above the sliding variable's discretisation chattering (~K dt): below it
    # |s| never enters the threshold and K grows without end.
    tuning_space = {
        "slope": (0.2, 20.0, "log"),
        "adaptation_rate": (1.0, 500.0, "log"),
        "adaptation_threshold": (0.05, 0.5, "log"),
    }
    params_layout = PARAMS
    diag_fields = DIAG_FIELDS
    n_state = N_CSTATE

    def initial_state(self, x0, ref0, model_params) -> np.ndarray:
        return np.array(four_floats(self.initial_gain))


@jit
def _command(y, ref, cp, i, hold, sbuf):
    e, edot, s, a_eq = linear_surface(y, ref, cp[C_SLOPE + i], i)
    return e, edot, s, a_eq - y[ZO + i] * held_sign(s, hold, sbuf, i)


@jit
def output(t, y, ref, trig, cp, u, hold, sbuf):
    inputs_for_accelerations(
        y,
        trig,
        cp,
        C_MODEL,
        _command(y, ref, cp, 0, hold, sbuf)[3],
        _command(y, ref, cp, 1, hold, sbuf)[3],
        _command(y, ref, cp, 2, hold, sbuf)[3],
        _command(y, ref, cp, 3, hold, sbuf)[3],
        u,
    )


@jit
def derivative(t, y, ref, trig, cp, dy, accel, cw, hold, sbuf, diag):
    """K' of Plestan et al.; sgn(s) reuses the sign ``output`` stored at this stage."""
    for i in range(4):
        e, edot, s, a = _command(y, ref, cp, i, 2, sbuf)
        # Evaluated on every stage, so a held sign exists whichever branch the stage takes.
        grow = held_sign(abs(s) - cp[C_EPS + i], hold, sbuf, 4 + i)
        if y[ZO + i] > cp[C_MU + i]:
            dy[ZO + i] = cp[C_RATE + i] * abs(s) * grow
        else:
            dy[ZO + i] = cp[C_MU + i]
        store_channel(diag, i, e, edot, s, a)


#: The classes of this law (`quadsmc.controllers.registry`).
CONTROLLER_CLASSES = (AdaptiveSlidingMode,)
