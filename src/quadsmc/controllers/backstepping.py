"""Backstepping and integral backstepping baselines, per channel on the design model.

Backstepping as in Bouabdallah & Siegwart (2005), "Backstepping and sliding-mode techniques
applied to an indoor micro quadrotor", ICRA, Sec. III-A (their eqs. 13-16 for roll);
integral backstepping as in Bouabdallah & Siegwart (2007), "Full control of a quadrotor",
IROS, Sec. IV (after Fang & Gao 2011 and Bouchoucha et al. 2011, who add the same integral
of the tracking error to the virtual control). Written here with this package's error sign
e = y - r (the papers use r - y) and the integral chi' = e::

    alpha = r' - c1 e - lambda chi                  virtual rate (lambda = 0: backstepping)
    z2    = y' - alpha = e' + c1 e + lambda chi     rate error
    a     = r'' - c1 e' - lambda e - e - c2 z2      commanded channel acceleration
    u_i   = (a - f_i) / g_i                         through the design model of eq. (20)

With V = (e^2 + lambda chi^2 + z2^2) / 2 this gives V' = -c1 e^2 - c2 z2^2 on the design
model, and the error obeys s^3 + (c1 + c2) s^2 + (1 + lambda + c1 c2) s + c2 lambda = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

from quadsmc.controllers.base import (
    NONNEGATIVE,
    POSITIVE,
    ChannelGainController,
    diag_layout,
    gain_layout,
    inputs_for_accelerations,
    store_channel,
)
from quadsmc.core.jit import jit
from quadsmc.core.schema import Spec
from quadsmc.vehicle.paper_model import CHANNELS, N_STATE

#: The packed parameters (`quadsmc.controllers.base.gain_layout`), declared once.
PARAMS = gain_layout(
    "BacksteppingParams", ("error_gain", "rate_error_gain", "integral_gain"), __name__
)
C_C1, C_C2, C_LAMBDA, C_MODEL = PARAMS.offsets
N_CPARAM = PARAMS.size

ZO = N_STATE
N_CSTATE = 4  # chi = integral of e, per channel
DIAG_FIELDS = ("e", "edot", "rate_error", "accel_command")
DIAG = diag_layout("BacksteppingDiag", DIAG_FIELDS, __name__)
N_DIAG = DIAG.size

SPECS = {
    "error_gain": Spec("vec4", **POSITIVE),
    "rate_error_gain": Spec("vec4", **POSITIVE),
}


@dataclass(frozen=True)
class Backstepping(ChannelGainController):
    """Gains of the backstepping baseline. Channel order: roll, pitch, yaw, altitude.

    Attributes
    ----------
    error_gain : tuple of 4 float
        c1, 1/s: the virtual rate pulls the error back at this rate. Range (0, inf).
    rate_error_gain : tuple of 4 float
        c2, 1/s: decay rate of the rate error z2. Range (0, inf).

    Notes
    -----
    The defaults (c1 = c2 = 4) give s^2 + 8 s + 17: damping 0.97, natural frequency 4.1
    rad/s, the bandwidth of the PID baseline's defaults.

    Examples
    --------
    >>> import quadsmc
    >>> c = quadsmc.Backstepping(error_gain=(5.0, 5.0, 5.0, 4.0))
    >>> c.error_gain, c.rate_error_gain, c.state_labels[:2]
    ((5.0, 5.0, 5.0, 4.0), (4.0, 4.0, 4.0, 4.0), ('chi_roll', 'chi_pitch'))
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"]).with_controller(
    ...     {"kind": "backstepping"})
    >>> r = quadsmc.simulate(s)
    >>> r.status, round(float(r["roll"][-1]), 4)     # roll(0) = 0.1 rad, after 0.5 s
    ('ok', 0.0328)
    """

    error_gain: tuple = (4.0, 4.0, 4.0, 4.0)
    rate_error_gain: tuple = (4.0, 4.0, 4.0, 4.0)

    name = "backstepping"
    title = "backstepping (Bouabdallah & Siegwart 2005)"
    state_labels = tuple(f"chi_{c}" for c in CHANNELS)
    specs = SPECS
    #: Tuning ranges (low, high, scale) per channel entry, for ``quadsmc tune``.
    tuning_space = {"error_gain": (0.2, 40.0, "log"), "rate_error_gain": (0.2, 40.0, "log")}
    params_layout = PARAMS
    diag_fields = DIAG_FIELDS
    n_state = N_CSTATE
    #: lambda = 0: plain backstepping (a class constant here, a field of the subclass).
    integral_gain = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class IntegralBackstepping(Backstepping):
    """Gains of the integral backstepping baseline (Bouabdallah & Siegwart 2007).

    Attributes
    ----------
    error_gain, rate_error_gain : tuple of 4 float
        c1, c2 as in `Backstepping`, 1/s. Range (0, inf).
    integral_gain : tuple of 4 float
        lambda, 1/s^2: weight of the error integral in the virtual rate. Range [0, inf).

    Notes
    -----
    The defaults (c1 = c2 = 4, lambda = 2) give s^3 + 8 s^2 + 19 s + 8, roots -0.53 and
    -3.73 +/- 1.04 i: the integral removes a constant disturbance's offset in ~6 s.

    Examples
    --------
    >>> import quadsmc
    >>> c = quadsmc.IntegralBackstepping()
    >>> c.error_gain, c.integral_gain, c.name
    ((4.0, 4.0, 4.0, 4.0), (2.0, 2.0, 2.0, 2.0), 'integral_backstepping')
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"]).with_controller(
    ...     {"kind": "integral_backstepping"})
    >>> r = quadsmc.simulate(s)
    >>> r.status, round(float(r["roll"][-1]), 4)     # roll(0) = 0.1 rad, after 0.5 s
    ('ok', 0.0214)
    """

    integral_gain: tuple = (2.0, 2.0, 2.0, 2.0)

    name = "integral_backstepping"
    title = "integral backstepping (Bouabdallah & Siegwart 2007)"
    specs = SPECS | {"integral_gain": Spec("vec4", **NONNEGATIVE)}
    tuning_space = Backstepping.tuning_space | {"integral_gain": (0.05, 20.0, "log")}


@jit
def _command(y, ref, cp, i):
    e = y[i] - ref[4 * i]
    edot = y[6 + i] - ref[4 * i + 1]
    c1 = cp[C_C1 + i]
    lam = cp[C_LAMBDA + i]
    z2 = edot + c1 * e + lam * y[ZO + i]
    a = ref[4 * i + 2] - c1 * edot - lam * e - e - cp[C_C2 + i] * z2
    return e, edot, z2, a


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
        e, edot, z2, a = _command(y, ref, cp, i)
        dy[ZO + i] = e
        store_channel(diag, i, e, edot, z2, a)


#: The classes of this law (`quadsmc.controllers.registry`).
CONTROLLER_CLASSES = (
    Backstepping,
    IntegralBackstepping,
)
