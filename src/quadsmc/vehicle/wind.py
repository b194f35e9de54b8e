"""Wind: constant, a 1-cosine gust and Dryden turbulence, acting through linear drag.

The wind velocity w(t) (m/s, in the paper's axes x, y and up) is the sum of

* ``mean``: a constant wind;
* a 1-cosine gust, w = A/2 (1 - cos(2 pi (t - t_g)/L_g)) for t_g <= t <= t_g + L_g
  (the discrete gust of MIL-F-8785C, Sec. 3.7.3, in time);
* Dryden turbulence of intensity sigma and scale length L per axis, advected at the
  airspeed V (Taylor's frozen turbulence), realised as a sum of ``TURBULENCE_COMPONENTS``
  sinusoids per axis with amplitudes from the Dryden spectra (MIL-F-8785C, Sec. 3.7.2:
  first order along x, the along-wind axis; second order across, y and z) and phases drawn
  from the scenario's seed (Shinozuka's spectral representation). It is smooth, needs no
  generator state, and the same seed gives the same gusts.

It acts through the vehicle's linear drag D (``[dynamics] linear_drag``): a force
D (w - v) per axis, whose wind part D w is an additive acceleration D w / m on x, y and
altitude (the vehicle part -D v / m is the plant's drag), and, with the centre of pressure
``pressure_height`` h above the centre of mass, the torque h e_z x F of that force on the
air-relative velocity: roll acceleration h D_y (w_y - v_y) / I_x and pitch acceleration
-h D_x (w_x - v_x) / I_y (body x and y point along -x and -y of the paper's axes). Without
drag the wind has no effect.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from quadsmc.core.jit import jit

TURBULENCE_COMPONENTS = 48
#: Frequency band of the turbulence's sinusoids, rad/s, at least: well below and above the
#: band a quadrotor's attitude and altitude loops respond to. It is widened to
#: [0.01, 100] / tau (tau = L / V) when the spectrum's corner lies outside, so the
#: sinusoids always carry the stated variance.
TURBULENCE_BAND = (0.002, 60.0)
#: Layout of the packed wind: mean (3), gust amplitude (3), gust start, gust length,
#: centre-of-pressure height, then per axis and component (amplitude, frequency, phase).
N_WIND_HEAD = 9
N_WIND_PARAM = N_WIND_HEAD + 3 * TURBULENCE_COMPONENTS * 3


@dataclass(frozen=True)
class Wind:
    """Wind in the paper's axes (x, y, up), m/s. All zero by default (the paper's calm air).

    Attributes
    ----------
    mean : tuple of 3 float
        Constant wind velocity, m/s.
    gust_amplitude : tuple of 3 float
        Peak velocity of the 1-cosine gust per axis, m/s.
    gust_start, gust_length : float
        When the gust starts and how long it lasts, s. Range [0, inf) and (0, inf).
    turbulence_intensity : tuple of 3 float
        Dryden sigma per axis, m/s. Range [0, inf).
    turbulence_scale : tuple of 3 float
        Dryden scale length L per axis, m. Range (0, inf).
    turbulence_airspeed : float
        Airspeed V that advects the frozen turbulence past the vehicle, m/s (for a
        hovering vehicle, the mean wind speed). Range (0, inf).
    pressure_height : float
        Height of the drag's centre of pressure above the centre of mass, m (the lever
        arm of the wind torque). Range (-inf, inf).
    """

    mean: tuple = (0.0, 0.0, 0.0)
    gust_amplitude: tuple = (0.0, 0.0, 0.0)
    gust_start: float = 0.0
    gust_length: float = 1.0
    turbulence_intensity: tuple = (0.0, 0.0, 0.0)
    turbulence_scale: tuple = (50.0, 50.0, 50.0)
    turbulence_airspeed: float = 5.0
    pressure_height: float = 0.0

    @property
    def calm(self) -> bool:
        return not (any(self.mean) or any(self.gust_amplitude) or any(self.turbulence_intensity))

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    def pack(self, seed: int) -> np.ndarray:
        out = np.zeros(N_WIND_PARAM)
        out[0:3] = self.mean
        out[3:6] = self.gust_amplitude
        out[6] = self.gust_start
        out[7] = self.gust_length
        out[8] = self.pressure_height
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x57494E44]))
        for axis in range(3):
            amp, freq = dryden_components(
                self.turbulence_intensity[axis],
                self.turbulence_scale[axis],
                self.turbulence_airspeed,
                axis,
            )
            phase = rng.uniform(0.0, 2.0 * math.pi, TURBULENCE_COMPONENTS)
            o = N_WIND_HEAD + 3 * TURBULENCE_COMPONENTS * axis
            out[o : o + 3 * TURBULENCE_COMPONENTS : 3] = amp
            out[o + 1 : o + 3 * TURBULENCE_COMPONENTS : 3] = freq
            out[o + 2 : o + 3 * TURBULENCE_COMPONENTS : 3] = phase
        return out


def dryden_psd(omega, sigma, scale, airspeed, axis):
    """One-sided Dryden spectrum of axis 0 (longitudinal, first order) or 1, 2 (lateral and
    vertical, second order) in time frequency omega (rad/s), (m/s)^2 / (rad/s)."""
    tau = scale / airspeed
    x = (tau * omega) ** 2
    if axis == 0:
        return sigma**2 * 2.0 * tau / math.pi / (1.0 + x)
    return sigma**2 * tau / math.pi * (1.0 + 3.0 * x) / (1.0 + x) ** 2


def dryden_components(sigma, scale, airspeed, axis):
    """(amplitudes, frequencies) of the sinusoids that realise the spectrum: log-spaced
    frequencies over `TURBULENCE_BAND` (widened with tau = L / V), amplitude
    sqrt(2 S(w) dw) each."""
    tau = scale / airspeed
    lo = min(TURBULENCE_BAND[0], 0.01 / tau)
    hi = max(TURBULENCE_BAND[1], 100.0 / tau)
    edges = np.geomspace(lo, hi, TURBULENCE_COMPONENTS + 1)
    freq = np.sqrt(edges[1:] * edges[:-1])
    width = np.diff(edges)
    if sigma == 0.0:
        return np.zeros(TURBULENCE_COMPONENTS), freq
    psd = np.array([dryden_psd(w, sigma, scale, airspeed, axis) for w in freq])
    return np.sqrt(2.0 * psd * width), freq


@jit
def wind_velocity(t, pw, o, axis):
    """Wind velocity along ``axis`` (0 x, 1 y, 2 up) at time t, m/s; ``pw[o:]`` is the
    packed wind."""
    w = pw[o + axis]
    t0 = pw[o + 6]
    length = pw[o + 7]
    if t0 <= t <= t0 + length:
        w += 0.5 * pw[o + 3 + axis] * (1.0 - math.cos(2.0 * math.pi * (t - t0) / length))
    base = o + N_WIND_HEAD + 3 * TURBULENCE_COMPONENTS * axis
    if pw[base] != 0.0:
        for k in range(TURBULENCE_COMPONENTS):
            j = base + 3 * k
            w += pw[j] * math.cos(pw[j + 1] * t + pw[j + 2])
    return w


__all__ = [
    "N_WIND_PARAM",
    "TURBULENCE_BAND",
    "TURBULENCE_COMPONENTS",
    "Wind",
    "dryden_components",
    "dryden_psd",
    "wind_velocity",
]
