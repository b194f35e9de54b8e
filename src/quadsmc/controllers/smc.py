"""Conventional first-order sliding-mode baseline, with sgn or with a boundary layer.

Bouabdallah & Siegwart (2005), "Backstepping and sliding-mode techniques applied to an
indoor micro quadrotor", ICRA, Sec. III-B (their eqs. 20-23): per channel, on the design
model of eq. (20), with e = y - r::

    s   = e' + lambda e                            sliding surface
    s'  = -k sgn(s) - q s                          reaching law
    a   = r'' - lambda e' - k sgn(s) - q s         commanded channel acceleration
    u_i = (a - f_i) / g_i

With a boundary layer (Slotine & Li 1991, Sec. 7.2), sgn(s) becomes sat(s / phi): no
chattering, but inside the layer only the linear gain k / phi acts, so the error is no
longer driven exactly to zero. The switching is in u itself: the discontinuity the paper's
controller moves into u'.
"""

from __future__ import annotations

from dataclasses import dataclass

from quadsmc.controllers.base import (
    NONNEGATIVE,
    POSITIVE,
    SLIDING_DIAG_FIELDS,
    ChannelGainController,
    diag_layout,
    gain_layout,
    held_sign,
    inputs_for_accelerations,
    linear_surface,
    saturation,
    store_channel,
)
from quadsmc.core.jit import jit
from quadsmc.core.schema import Spec

#: The packed parameters (`quadsmc.controllers.base.gain_layout`), declared once.
PARAMS = gain_layout(
    "SlidingModeParams", ("slope", "switching_gain", "reaching_gain", "boundary_layer"), __name__
)
C_SLOPE, C_K, C_Q, C_PHI, C_MODEL = PARAMS.offsets
N_CPARAM = PARAMS.size
N_CSTATE = 0
DIAG_FIELDS = SLIDING_DIAG_FIELDS
DIAG = diag_layout("SlidingModeDiag", DIAG_FIELDS, __name__)
N_DIAG = DIAG.size

SPECS = {
    "slope": Spec("vec4", **POSITIVE),
    "switching_gain": Spec("vec4", **NONNEGATIVE),
    "reaching_gain": Spec("vec4", **NONNEGATIVE),
    "boundary_layer": Spec("vec4", **NONNEGATIVE),
}


@dataclass(frozen=True)
class SlidingMode(ChannelGainController):
    """Gains of the first-order sliding-mode baseline with sgn(s). Channel order: roll,
    pitch, yaw, altitude.

    Attributes
    ----------
    slope : tuple of 4 float
        lambda, 1/s: on s = 0 the error decays as exp(-lambda t). Range (0, inf).
    switching_gain : tuple of 4 float
        k, channel acceleration (rad/s^2 or m/s^2): must exceed the bound of the matched
        uncertainty and disturbance for sliding. Range [0, inf).
    reaching_gain : tuple of 4 float
        q, 1/s: proportional part of the reaching law. Range [0, inf).
    boundary_layer : tuple of 4 float
        phi, unit of s (rad/s or m/s): half-width of the layer where sat(s/phi) replaces
        sgn(s); 0 keeps sgn. Range [0, inf).

    Notes
    -----
    Defaults: lambda = 2 (the paper's alpha on pitch and yaw), q = 2; k = 2 rad/s^2 on the
    attitude channels (the paper's Delta f = sin(rate) is bounded by 1) and 25 m/s^2 on
    altitude (above the paper's d_z amplitude, 20 m/s^2).

    Examples
    --------
    >>> import quadsmc
    >>> c = quadsmc.SlidingMode(switching_gain=(3.0, 3.0, 3.0, 25.0))
    >>> c.switching_gain, c.boundary_layer, c.state_labels
    ((3.0, 3.0, 3.0, 25.0), (0.0, 0.0, 0.0, 0.0), ())
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"]).with_controller(
    ...     {"kind": "smc"})
    >>> r = quadsmc.simulate(s)
    >>> r.status, round(float(r["roll"][-1]), 4)     # roll(0) = 0.1 rad, after 0.5 s
    ('ok', 0.0402)
    """

    slope: tuple = (2.0, 2.0, 2.0, 2.0)
    switching_gain: tuple = (2.0, 2.0, 2.0, 25.0)
    reaching_gain: tuple = (2.0, 2.0, 2.0, 2.0)
    boundary_layer: tuple = (0.0, 0.0, 0.0, 0.0)

    name = "smc"
    title = "first-order sliding mode with sgn (Bouabdallah & Siegwart 2005)"
    state_labels = ()
    specs = SPECS
    tuning_space = {
        "slope": (0.2, 20.0, "log"),
        "switching_gain": (0.1, 60.0, "log"),
        "reaching_gain": (0.05, 20.0, "log"),
    }
    params_layout = PARAMS
    diag_fields = DIAG_FIELDS
    n_state = N_CSTATE


@dataclass(frozen=True)
class BoundaryLayerSlidingMode(SlidingMode):
    """`SlidingMode` with a boundary layer by default: phi = 0.05 rad/s on the
    attitude channels and 0.5 m/s on altitude (inside it the linear gains k/phi are 40 and
    50 1/s, 20-25 times the slope, so the layer is thin compared with the error dynamics).

    Attributes
    ----------
    slope, switching_gain, reaching_gain : tuple of 4 float
        lambda (1/s), k (rad/s^2 or m/s^2) and q (1/s) as in `SlidingMode`, with its
        defaults.
    boundary_layer : tuple of 4 float
        phi, unit of s (rad/s or m/s): half-width of the layer where sat(s/phi) replaces
        sgn(s). Default (0.05, 0.05, 0.05, 0.5). Range [0, inf).

    Examples
    --------
    >>> import quadsmc
    >>> c = quadsmc.BoundaryLayerSlidingMode()
    >>> c.boundary_layer, c.slope, c.name
    ((0.05, 0.05, 0.05, 0.5), (2.0, 2.0, 2.0, 2.0), 'smc_boundary_layer')
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"]).with_controller(
    ...     {"kind": "smc_boundary_layer"})
    >>> r = quadsmc.simulate(s)
    >>> r.status, round(float(r["roll"][-1]), 4)     # roll(0) = 0.1 rad, after 0.5 s
    ('ok', 0.0396)
    """

    boundary_layer: tuple = (0.05, 0.05, 0.05, 0.5)

    name = "smc_boundary_layer"
    title = "first-order sliding mode with a boundary layer (sat)"
    tuning_space = SlidingMode.tuning_space | {"boundary_layer": (0.005, 2.0, "log")}


@jit
def _command(y, ref, cp, i, hold, sbuf):
    e, edot, s, a_eq = linear_surface(y, ref, cp[C_SLOPE + i], i)
    phi = cp[C_PHI + i]
    switch = saturation(s / phi) if phi > 0.0 else held_sign(s, hold, sbuf, i)
    return e, edot, s, a_eq - cp[C_K + i] * switch - cp[C_Q + i] * s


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
    """No states; the diagnostics reuse the signs ``output`` stored at this stage."""
    for i in range(4):
        e, edot, s, a = _command(y, ref, cp, i, 2, sbuf)
        store_channel(diag, i, e, edot, s, a)


#: The classes of this law (`quadsmc.controllers.registry`).
CONTROLLER_CLASSES = (
    SlidingMode,
    BoundaryLayerSlidingMode,
)
