"""Sensors: seeded noise and bias on what the controller measures.

The controller reads the plant's 12-entry view (`quadsmc.vehicle.paper_model.STATE_NAMES`) and, with
its ``measured`` acceleration source, the channel accelerations (assumption A1 read
literally: no real sensor gives the angular ones). With ``[sensors]`` each channel's
position (angle or altitude), rate and acceleration carries a constant bias plus zero-mean
Gaussian noise of a given standard deviation; the horizontal position carries noise of its
own. The disturbances, the plant and the metrics keep the true state.

**The accelerometer** (``accelerometer = true``, off by default) measures what a real one
does: the specific force, the non-gravitational acceleration in the body frame,

    f = R^T (a - g_vec) = R^T (a + g e_z)          (m/s^2, body axes x, y, z)

with a the true translational acceleration in the world frame (z up), g_vec = -g e_z, and
R the body-to-world rotation of the view's Z-Y-X Euler angles (roll, pitch, yaw). At rest or
in hover it reads f = (0, 0, +g) (up along body z, the thrust axis); in free fall f = 0.
Both plants go through the same function, from their own view and its derivative: the
rigid body's R is its quaternion's (the view's angles are its Z-Y-X angles, so the
rotation is the same), and the paper's model, whose eq. (16) has no rotation matrix, is
given the one of its Euler angles, so the two readings agree wherever the models do (eq.
16's thrust direction is that rotation's body z to first order in the angles: the thrust
reads off body z by second-order terms there). Each body axis carries a bias and held
Gaussian noise as below. The proposed controller's ``accelerometer`` acceleration source
rotates the reading back with the *measured* attitude (`vertical_acceleration`).

The noise is a pure function of the scenario's ``seed``, the sample index and the signal:
``noise(t) = std * N(seed, floor((t_n - t0) * rate), signal)`` with t_n the start of the
current RK4 step (or the sample instant), a Gaussian drawn by Box-Muller from the
splitmix64 hash of the three, held over each sample period. It needs no generator state;
every RK4 stage of a step sees the same sample, a batch of runs is
reproducible run by run, and any run can be regenerated from its seed alone.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from quadsmc.core.jit import jit
from quadsmc.core.layout import Layout


@dataclass(frozen=True)
class Sensors:
    """Noise and bias of the measurements; all zero by default (the paper's ideal sensors).

    Channel order of every 4-list: roll, pitch, yaw, altitude.

    Attributes
    ----------
    position_noise, position_bias : tuple of 4 float
        Standard deviation and bias of the measured angles (rad) and altitude (m).
        Range [0, inf) for the noise.
    rate_noise, rate_bias : tuple of 4 float
        The same for the angular rates (rad/s) and the climb rate (m/s).
    acceleration_noise, acceleration_bias : tuple of 4 float
        The same for the channel accelerations the controller's ``measured`` source reads
        (rad/s^2, m/s^2).
    horizontal_noise : float
        Standard deviation of the measured x and y, m (for position control). Range [0, inf).
    accelerometer : bool
        Model the accelerometer (its specific force, module docstring), read by the
        proposed controller's ``accelerometer`` acceleration source and recorded as the
        signals ``accelerometer_x``, ``_y``, ``_z``. Off by default (the paper has none).
    accelerometer_noise, accelerometer_bias : tuple of 3 float
        Standard deviation and bias of the specific force along body x, y, z, m/s^2; need
        ``accelerometer``. Range [0, inf) for the noise.
    rate : float
        Samples per second of the noise (a new draw each 1/rate s), Hz; 0 means one draw per
        RK4 step. With sampled control (``[control] rate``) it is also the rate at which the
        sensors are read, and must not exceed the plant's step rate. Range [0, inf).
    """

    position_noise: tuple = (0.0, 0.0, 0.0, 0.0)
    position_bias: tuple = (0.0, 0.0, 0.0, 0.0)
    rate_noise: tuple = (0.0, 0.0, 0.0, 0.0)
    rate_bias: tuple = (0.0, 0.0, 0.0, 0.0)
    acceleration_noise: tuple = (0.0, 0.0, 0.0, 0.0)
    acceleration_bias: tuple = (0.0, 0.0, 0.0, 0.0)
    horizontal_noise: float = 0.0
    accelerometer: bool = False
    accelerometer_noise: tuple = (0.0, 0.0, 0.0)
    accelerometer_bias: tuple = (0.0, 0.0, 0.0)
    rate: float = 0.0

    @property
    def ideal(self) -> bool:
        """True for the paper's sensors: nothing to add and no accelerometer to model."""
        return (
            not any(
                any(getattr(self, f))
                for f in (
                    "position_noise",
                    "position_bias",
                    "rate_noise",
                    "rate_bias",
                    "acceleration_noise",
                    "acceleration_bias",
                )
            )
            and self.horizontal_noise == 0
            and not self.accelerometer
        )

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    def pack(self, dt: float) -> list:
        """N_SENSOR_PARAM floats in the layout `SENSOR_PARAMS`: the six 4-lists, the
        horizontal noise, the draw rate (Hz; the step rate 1/dt where ``rate`` is 0), then
        the accelerometer's flag, noise and bias."""
        quads = {f: getattr(self, f) for f, w in SENSOR_PARAMS.fields if w == 4}
        return SENSOR_PARAMS.pack(
            **quads,
            horizontal_noise=self.horizontal_noise,
            rate=float(self.rate) if self.rate > 0 else 1.0 / dt,
            accelerometer=1.0 if self.accelerometer else 0.0,
            accelerometer_noise=self.accelerometer_noise,
            accelerometer_bias=self.accelerometer_bias,
        ).tolist()


#: The packed sensor parameters, declared once (`Sensors.pack`); they sit in the vehicle
#: vector (`quadsmc.vehicle.assembly.VEHICLE`'s ``sensors``), so offsets are relative.
SENSOR_PARAMS = Layout(
    "SensorParams",
    (
        ("position_noise", 4),
        ("position_bias", 4),
        ("rate_noise", 4),
        ("rate_bias", 4),
        ("acceleration_noise", 4),
        ("acceleration_bias", 4),
        ("horizontal_noise", 1),
        ("rate", 1),
        ("accelerometer", 1),
        ("accelerometer_noise", 3),
        ("accelerometer_bias", 3),
    ),
    module=__name__,
)
N_SENSOR_PARAM = SENSOR_PARAMS.size
(
    S_POS_STD, S_POS_BIAS, S_RATE_STD, S_RATE_BIAS, S_ACC_STD, S_ACC_BIAS,
    S_XY_STD, S_FS, S_ACCEL_ON, S_ACCEL_STD, S_ACCEL_BIAS,
) = SENSOR_PARAMS.offsets  # fmt: skip
#: Entries of the accelerometer's reading (body x, y, z).
N_ACCEL = 3
#: Signal indices of the noise draws (`gaussian`): view 0-9, channel accelerations
#: 10-13, accelerometer axes from here.
_ACCEL_SIGNAL = 14

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_TWO53 = 1.0 / 9007199254740992.0


@jit
def _mix(z):
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@jit
def gaussian(seed, sample, signal):
    """A standard normal number, a pure function of (seed, sample index, signal index)."""
    h = _mix(
        np.uint64(seed) * _GOLDEN + np.uint64(sample) * _M1 + np.uint64(signal) * _M2 + _GOLDEN
    )
    u1 = (float(_mix(h) >> np.uint64(11)) + 0.5) * _TWO53
    u2 = (float(_mix(h + _GOLDEN) >> np.uint64(11)) + 0.5) * _TWO53
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@jit
def corrupt_view(t, t0, sp, o, seed, v):
    """Add bias and held noise to the view ``v`` (positions, x/y, rates) in place; the
    sensor parameters are ``sp[o:o + N_SENSOR_PARAM]``."""
    k = int(math.floor((t - t0) * sp[o + S_FS] + 1e-9))
    for i in range(4):
        v[i] += sp[o + S_POS_BIAS + i] + sp[o + S_POS_STD + i] * gaussian(seed, k, i)
        v[6 + i] += sp[o + S_RATE_BIAS + i] + sp[o + S_RATE_STD + i] * gaussian(seed, k, 4 + i)
    v[4] += sp[o + S_XY_STD] * gaussian(seed, k, 8)
    v[5] += sp[o + S_XY_STD] * gaussian(seed, k, 9)


@jit
def corrupt_accelerations(t, t0, sp, o, seed, dv):
    """Add bias and held noise to the channel accelerations ``dv[6:10]`` in place."""
    k = int(math.floor((t - t0) * sp[o + S_FS] + 1e-9))
    for i in range(4):
        dv[6 + i] += sp[o + S_ACC_BIAS + i] + sp[o + S_ACC_STD + i] * gaussian(seed, k, 10 + i)


@jit
def specific_force(v, dv, g, out, o):
    """The true specific force f = R^T (a + g e_z) in the body frame into ``out[o:o+3]``,
    m/s^2, from the 12-entry view ``v`` (angles in rad) and its derivative ``dv`` (whose
    entries 9..11 are z'', x'', y'' in the paper's axes, which point along -x_w, -y_w);
    ``g`` is gravity, m/s^2. R = Rz(psi) Ry(theta) Rx(phi)."""
    sphi = math.sin(v[0])
    cphi = math.cos(v[0])
    sth = math.sin(v[1])
    cth = math.cos(v[1])
    spsi = math.sin(v[2])
    cpsi = math.cos(v[2])
    # a + g e_z in the world frame (the paper's x, y flip sign into x_w, y_w)
    wx = -dv[10]
    wy = -dv[11]
    wz = dv[9] + g
    # R^T: entry j of f takes column j of R (r_ij: row i, column j)
    out[o] = cpsi * cth * wx + spsi * cth * wy - sth * wz
    r01 = cpsi * sth * sphi - spsi * cphi
    r11 = spsi * sth * sphi + cpsi * cphi
    out[o + 1] = r01 * wx + r11 * wy + cth * sphi * wz
    r02 = cpsi * sth * cphi + spsi * sphi
    r12 = spsi * sth * cphi - cpsi * sphi
    out[o + 2] = r02 * wx + r12 * wy + cth * cphi * wz


@jit
def accelerometer(t, t0, sp, o, seed, v, dv, g, out, oo):
    """The accelerometer's reading into ``out[oo:oo+3]``: `specific_force` plus the
    bias and held noise of each body axis (sensor parameters ``sp[o:o + N_SENSOR_PARAM]``)."""
    specific_force(v, dv, g, out, oo)
    k = int(math.floor((t - t0) * sp[o + S_FS] + 1e-9))
    for i in range(N_ACCEL):
        out[oo + i] += sp[o + S_ACCEL_BIAS + i] + sp[o + S_ACCEL_STD + i] * gaussian(
            seed, k, _ACCEL_SIGNAL + i
        )


@jit
def vertical_acceleration(fx, fy, fz, trig, g):
    """z'' (m/s^2, world z up) from a specific force (fx, fy, fz) in the body frame and an
    attitude given by ``trig`` = (s phi, c phi, s theta, c theta): the world z component of
    R f, less gravity ``g``. Only R's third row enters, which does not depend on yaw."""
    return -trig[2] * fx + trig[0] * trig[3] * fy + trig[1] * trig[3] * fz - g


__all__ = [
    "N_ACCEL",
    "N_SENSOR_PARAM",
    "Sensors",
    "accelerometer",
    "corrupt_accelerations",
    "corrupt_view",
    "gaussian",
    "specific_force",
    "vertical_acceleration",
]
