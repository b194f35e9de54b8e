"""PID per channel with gravity feed-forward on altitude: the baseline a practitioner tries first.

Per channel i (roll, pitch, yaw, altitude), with e = y - r, its rate e' = x_{2i} - r' and
the integral state zeta (zeta' = e), the commanded channel acceleration is::

    a_i = -kp_i e - ki_i zeta - kd_i e' (+ r'' if reference_feedforward)

and the plant input inverts the design model's input gain of eq. (20) (Bouabdallah,
Noth & Siegwart 2004, "PID vs LQ control techniques applied to an indoor micro quadrotor",
Sec. 4, which applies the PID to the attitude torques in this form)::

    tau_i = a_i / g_i = I_i a_i                       (i = roll, pitch, yaw)
    T     = m (g + a_4) / (cos(phi) cos(theta))       (gravity feed-forward, tilt compensated)

The gains are in acceleration units (1/s^2, 1/s^3, 1/s per unit of the channel), so one set
of gains means the same closed-loop poles on every channel (the characteristic polynomial
of e is s^3 + kd s^2 + kp s + ki when the design model is exact). No derivative filter: the
rates are measured states of the model.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import ClassVar

import numpy as np

from quadsmc.controllers.base import (
    NONNEGATIVE,
    POSITIVE,
    channel_blocks,
    diag_layout,
    four_floats,
)
from quadsmc.core.jit import jit
from quadsmc.core.layout import Layout
from quadsmc.core.schema import Spec
from quadsmc.vehicle.paper_model import (
    CHANNELS,
    N_PLANT_PARAM,
    N_STATE,
    P_G,
    P_INV_IX,
    P_INV_IY,
    P_INV_IZ,
    P_MASS,
)

# ---- packed-parameter layout, declared once --------------------------------------------
PARAMS = Layout(
    "PIDParams",
    (
        ("proportional", 4),
        ("integral", 4),
        ("derivative", 4),
        ("reference_feedforward", 1),
        ("gravity_feedforward", 1),
        ("tilt_compensation", 1),
        ("model", N_PLANT_PARAM),
    ),
    module=__name__,
)
C_KP, C_KI, C_KD, C_FF_REF, C_FF_GRAVITY, C_TILT, C_MODEL = PARAMS.offsets
N_CPARAM = PARAMS.size

# ---- state and diagnostics layouts ---------------------------------------------------------
ZO = N_STATE
N_CSTATE = 4  # zeta = integral of e, per channel
DIAG_FIELDS = ("e", "edot", "accel_command")
DIAG = diag_layout("PIDDiag", DIAG_FIELDS, __name__)
D_E, D_EDOT, D_ACMD = DIAG.offsets
N_DIAG = DIAG.size

SPECS = {
    "proportional": Spec("vec4", **POSITIVE),
    "integral": Spec("vec4", **NONNEGATIVE),
    "derivative": Spec("vec4", **POSITIVE),
    "reference_feedforward": Spec("bool"),
    "gravity_feedforward": Spec("bool"),
    "tilt_compensation": Spec("bool"),
}


@dataclass(frozen=True)
class PID:
    """Gains and options of the PID baseline. Channel order: roll, pitch, yaw, altitude.

    Attributes
    ----------
    proportional : tuple of 4 float
        kp_i, 1/s^2 (commanded acceleration per unit of error). Range (0, inf).
    integral : tuple of 4 float
        ki_i, 1/s^3. Range [0, inf) (0: PD).
    derivative : tuple of 4 float
        kd_i, 1/s. Range (0, inf).
    reference_feedforward : bool
        Add the reference's second derivative r'' to the commanded acceleration (default
        false: the plain PID a practitioner writes).
    gravity_feedforward : bool
        Add g to the commanded vertical acceleration, so the thrust holds hover without
        waiting for the integral (default true).
    tilt_compensation : bool
        Divide the thrust by cos(phi) cos(theta) (default true).

    Notes
    -----
    The defaults give every channel the characteristic polynomial s^3 + 9 s^2 + 24 s + 16
    = (s + 1)(s + 4)^2: no overshoot to a step, settling in about 4 s, a time scale close
    to the paper's altitude transition (5 s).

    Examples
    --------
    >>> import quadsmc
    >>> pid = quadsmc.PID(integral=(0.0, 0.0, 0.0, 16.0))    # PD on the attitude
    >>> pid.integral, pid.derivative, pid.name
    ((0.0, 0.0, 0.0, 16.0), (9.0, 9.0, 9.0, 9.0), 'pid')
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"]).with_controller(
    ...     {"kind": "pid"})
    >>> r = quadsmc.simulate(s)
    >>> r.status, round(float(r["roll"][-1]), 4)     # roll(0) = 0.1 rad, after 0.5 s
    ('ok', 0.0102)
    """

    proportional: tuple = (24.0, 24.0, 24.0, 24.0)
    integral: tuple = (16.0, 16.0, 16.0, 16.0)
    derivative: tuple = (9.0, 9.0, 9.0, 9.0)
    reference_feedforward: bool = False
    gravity_feedforward: bool = True
    tilt_compensation: bool = True

    name = "pid"
    kernel_id: ClassVar[int] = -1  # set by quadsmc.controllers.registry
    title = "PID per channel, gravity feed-forward and tilt compensation"
    state_labels = tuple(f"zeta_{c}" for c in CHANNELS)
    specs = SPECS

    def to_dict(self) -> dict:
        return asdict(self)

    def check_design_model(self, model) -> None:
        """Gains per channel work with any design model."""

    def pack(self, model_params) -> np.ndarray:
        """Flat parameter vector for the kernel; ``model_params`` is the design-model plant."""
        return PARAMS.pack(
            proportional=four_floats(self.proportional),
            integral=four_floats(self.integral),
            derivative=four_floats(self.derivative),
            reference_feedforward=float(self.reference_feedforward),
            gravity_feedforward=float(self.gravity_feedforward),
            tilt_compensation=float(self.tilt_compensation),
            model=model_params.pack(),
        )

    def initial_state(self, x0, ref0, model_params) -> np.ndarray:
        """The integrators start empty."""
        return np.zeros(N_CSTATE)

    def diagnostics(self, diags, signals) -> dict:
        """Per channel e, e' and the commanded acceleration a_i."""
        return channel_blocks(diags, DIAG_FIELDS)


@jit
def _command(y, ref, cp, i):
    e = y[i] - ref[4 * i]
    edot = y[6 + i] - ref[4 * i + 1]
    a = (
        -cp[C_KP + i] * e
        - cp[C_KI + i] * y[ZO + i]
        - cp[C_KD + i] * edot
        + cp[C_FF_REF] * ref[4 * i + 2]
    )
    return e, edot, a


@jit
def output(t, y, ref, trig, cp, u, hold, sbuf):
    """u from the state and the reference (PID has feed-through of the reference);
    ``trig`` = (s phi, c phi, s theta, c theta) of the state, computed once by the kernel."""
    m = C_MODEL
    u[0] = _command(y, ref, cp, 0)[2] / cp[m + P_INV_IX]
    u[1] = _command(y, ref, cp, 1)[2] / cp[m + P_INV_IY]
    u[2] = _command(y, ref, cp, 2)[2] / cp[m + P_INV_IZ]
    a3 = _command(y, ref, cp, 3)[2] + cp[C_FF_GRAVITY] * cp[m + P_G]
    tilt = trig[1] * trig[3] if cp[C_TILT] != 0.0 else 1.0
    u[3] = cp[m + P_MASS] * a3 / tilt


@jit
def derivative(t, y, ref, trig, cp, dy, accel, cw, hold, sbuf, diag):
    """zeta' = e per channel; the diagnostics hold e, e' and the commanded acceleration."""
    for i in range(4):
        e, edot, a = _command(y, ref, cp, i)
        dy[ZO + i] = e
        diag[D_E + i] = e
        diag[D_EDOT + i] = edot
        diag[D_ACMD + i] = a


#: The classes of this law (`quadsmc.controllers.registry`).
CONTROLLER_CLASSES = (PID,)
