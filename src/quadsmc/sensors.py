"""Sensors: seeded noise and bias on what the controller measures.

The controller reads the plant's 12-entry view (`quadsmc.plant.STATE_NAMES`) and, with
its ``measured`` acceleration source, the channel accelerations (an accelerometer and
angular-acceleration estimate). With ``[sensors]`` each channel's position (angle or
altitude), rate and acceleration carries a constant bias plus zero-mean Gaussian noise of a
given standard deviation; the horizontal position carries noise of its own. The
disturbances, the plant and the metrics keep the true state.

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

from ._jit import jit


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
    rate: float = 0.0

    @property
    def ideal(self) -> bool:
        return not any(any(getattr(self, f)) for f in (
            "position_noise", "position_bias", "rate_noise", "rate_bias",
            "acceleration_noise", "acceleration_bias")) and self.horizontal_noise == 0

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    def pack(self, dt: float) -> list:
        """25 floats: the six 4-lists, the horizontal noise, the draw rate (Hz)."""
        out = []
        for f in ("position_noise", "position_bias", "rate_noise", "rate_bias",
                  "acceleration_noise", "acceleration_bias"):
            out += [float(v) for v in getattr(self, f)]
        return out + [float(self.horizontal_noise), float(self.rate) if self.rate > 0
                      else 1.0 / dt]


N_SENSOR_PARAM = 26
S_POS_STD, S_POS_BIAS, S_RATE_STD, S_RATE_BIAS, S_ACC_STD, S_ACC_BIAS = 0, 4, 8, 12, 16, 20
S_XY_STD, S_FS = 24, 25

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
    h = _mix(np.uint64(seed) * _GOLDEN + np.uint64(sample) * _M1 + np.uint64(signal) * _M2
             + _GOLDEN)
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


__all__ = ["N_SENSOR_PARAM", "Sensors", "corrupt_accelerations", "corrupt_view", "gaussian"]
