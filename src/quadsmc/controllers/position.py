"""Position control (the paper's Remark 2): an outer loop that turns x, y references into
roll and pitch commands for the inner (attitude and altitude) controller.

Per horizontal axis, a PD law with reference feed-forward gives the acceleration the
vehicle needs, a = r'' - kd (v - r') - kp (p - r); the thrust direction, linearised about
hover with the yaw psi as the rigid body's Z-Y-X rotation has it (on the paper's model,
whose eq. 16 has no psi, with psi = 0) (x'' = -(c psi theta + s psi phi) g, y'' = -(s psi theta -
c psi phi) g),
gives the attitude that produces it::

    theta_d = -(c psi a_x + s psi a_y) / g,     phi_d = -(s psi a_x - c psi a_y) / g

clipped to +/- ``max_tilt``. The inner controller needs the roll and pitch references with
three derivatives (mu'' of eq. 28 needs r'''), which a raw phi_d does not have; each command
therefore passes through a critically damped fourth-order command filter,
w^4 / (s + w)^4, whose four states are the reference and its first three derivatives
(Farrell et al. 2009, "Command filtered backstepping"). The filter states are controller
states: advanced by the integrator (or, with sampled control, by the flight computer's
discrete law).

The x and y references are the scenario's ``[[reference]]`` terms on channels ``x`` and
``y``: a circle or a figure-eight from sinusoids (a figure-eight: x at w, y at 2 w),
waypoints flown without stopping from ``min_snap_waypoints`` or ``min_jerk_waypoints``, and
waypoints with a stop at each from smooth steps (the septic smooth step is the minimum-snap
rest-to-rest segment: C^3, zero velocity, acceleration and jerk at both ends).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from quadsmc.core.jit import jit
from quadsmc.core.layout import Layout
from quadsmc.vehicle.assembly import N_VEHICLE_PARAM

N_POSITION_STATE = 8
POSITION_STATE_NAMES = tuple(
    f"cmd_{c}{s}" for c in ("roll", "pitch") for s in ("", "_d1", "_d2", "_d3")
)


@dataclass(frozen=True)
class Position:
    """Outer position loop. Off by default (the paper controls attitude and altitude only).

    Attributes
    ----------
    enabled : bool
        Close the x, y loop; roll and pitch references then come from it (the scenario may
        not give roll or pitch reference terms).
    proportional : tuple of 2 float
        kp for x and y, 1/s^2. Range (0, inf).
    derivative : tuple of 2 float
        kd for x and y, 1/s. Range (0, inf).
    filter_bandwidth : float
        w of the command filter w^4/(s + w)^4, rad/s: faster than the position loop, slower
        than the attitude loop. Range (0, inf).
    max_tilt : float
        Largest roll or pitch command, rad. Range (0, pi/2).

    Notes
    -----
    Defaults: kp = 1, kd = 2 (each axis s^2 + 2 s + 1, critically damped at 1 rad/s, well
    inside the paper's attitude bandwidth); w = 8 rad/s; 0.35 rad (20 deg).
    """

    enabled: bool = False
    proportional: tuple = (1.0, 1.0)
    derivative: tuple = (2.0, 2.0)
    filter_bandwidth: float = 8.0
    max_tilt: float = 0.35

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    def pack(self) -> list:
        """The floats of `POSITION_PARAMS`."""
        return POSITION_PARAMS.pack(
            enabled=1.0 if self.enabled else 0.0,
            proportional=self.proportional,
            derivative=self.derivative,
            filter_bandwidth=self.filter_bandwidth,
            max_tilt=self.max_tilt,
        ).tolist()


#: The position loop's packed parameters, declared once; they follow the vehicle's in the
#: packed plant vector (`quadsmc.vehicle.assembly.pack_vehicle`), so the offsets are
#: absolute: ``pp[PQ.enabled]``; `position_loop` reads them relative to ``q = PQ.enabled``.
POSITION_PARAMS = Layout(
    "PositionParams",
    (
        ("enabled", 1),
        ("proportional", 2),
        ("derivative", 2),
        ("filter_bandwidth", 1),
        ("max_tilt", 1),
    ),
    start=N_VEHICLE_PARAM,
    module=__name__,
)
PQ = POSITION_PARAMS.offsets
N_POSITION_PARAM = POSITION_PARAMS.size


@jit
def _filter(y, o, command, w, d, k):
    """Derivatives of the fourth-order command filter whose states are y[o:o+4], into
    d[k:k+4]."""
    w2 = w * w
    d[k] = y[o + 1]
    d[k + 1] = y[o + 2]
    d[k + 2] = y[o + 3]
    d[k + 3] = (
        w2 * w2 * (command - y[o])
        - 4.0 * w2 * w * y[o + 1]
        - 6.0 * w2 * y[o + 2]
        - 4.0 * w * y[o + 3]
    )


@jit
def position_loop(v, ref, y, o, pp, q, g, yaw_aware, dpos):
    """Roll and pitch references (with three derivatives) into ``ref[0:8]`` from the filter
    states ``y[o:o+8]``, and the filters' derivatives into ``dpos[0:8]``, for the measured
    view ``v`` and the x, y references ``ref[16:24]``; ``pp[q:]`` holds the parameters.
    ``yaw_aware``: the plant's thrust direction turns with the yaw (the rigid body); the
    paper's eq. (16) does not contain psi, so there psi = 0 is used."""
    for j in range(8):
        ref[j] = y[o + j]
    ax = ref[18] - pp[q + 3] * (v[10] - ref[17]) - pp[q + 1] * (v[4] - ref[16])
    ay = ref[22] - pp[q + 4] * (v[11] - ref[21]) - pp[q + 2] * (v[5] - ref[20])
    psi = v[2] if yaw_aware else 0.0
    cpsi = math.cos(psi)
    spsi = math.sin(psi)
    tilt = pp[q + 6]
    theta_d = min(tilt, max(-tilt, -(cpsi * ax + spsi * ay) / g))
    phi_d = min(tilt, max(-tilt, -(spsi * ax - cpsi * ay) / g))
    _filter(y, o, phi_d, pp[q + 5], dpos, 0)
    _filter(y, o + 4, theta_d, pp[q + 5], dpos, 4)


__all__ = [
    "N_POSITION_PARAM",
    "N_POSITION_STATE",
    "POSITION_STATE_NAMES",
    "Position",
    "position_loop",
]
