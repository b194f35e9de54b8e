"""Control-effort metrics of a sliding-mode design's chattering: the power of a control
signal above a cutoff (`hf_power`, from the Welch estimate `welch_psd`) and how often its
rate switches sign (`sign_changes_per_s`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from quadsmc.metrics.windows import _uniform_step

#: Default cutoff of `hf_power`, Hz. Well above the closed-loop bandwidth of every
#: controller here (about 1 Hz: the paper's references move at 0.25 Hz and settle in
#: seconds), so what lies above it is chattering rather than commanded motion, and well
#: below the 250 Hz Nyquist frequency of the default 500 Hz save rate.
HF_CUTOFF_HZ = 10.0
#: Length of one Welch segment, s: 1 s gives a 1 Hz frequency resolution, fine enough to
#: separate the cutoff from the closed-loop band, with several segments to average in a
#: window of a few seconds.
WELCH_SEGMENT_S = 1.0
#: Relative tolerance of `sign_changes_per_s`: samples with |du/dt| at most this
#: fraction of the window's max |du/dt| carry no sign.
SIGN_REL_TOL = 1e-9
#: Variation at rounding level, relative to the signal's magnitude (1000 ulp): below it a
#: signal counts as constant (no HF fraction, no sign changes of its finite difference).
_ROUNDING = 1e3 * np.finfo(float).eps


class HFPower(NamedTuple):
    """Result of `hf_power` (unpacks as ``power, fraction``)."""

    #: Power of the signal above the cutoff, (unit of u)^2.
    power: float
    #: ``power`` over the total power above DC, in [0, 1].
    fraction: float


def welch_psd(u: np.ndarray, fs: float, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """One-sided power spectral density by Welch's method, as ``scipy.signal.welch(u, fs,
    window="hann", nperseg=nperseg, detrend="constant", scaling="density")`` computes it
    (periodic Hann window, segments overlapping by half, each detrended by its mean, the
    incomplete last segment dropped), with every segment in one FFT call: scipy's loop over
    segments cost most of a Monte Carlo study's metrics.

    Parameters
    ----------
    u : ndarray
        The signal, at least ``nperseg`` samples.
    fs : float
        Sampling frequency, Hz.
    nperseg : int
        Samples per segment (no unit), at least 2.

    Returns
    -------
    (ndarray, ndarray)
        Frequencies (Hz) and the density ((unit of u)^2 / Hz).

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.signal import welch
    >>> u = np.random.default_rng(0).standard_normal(1000)
    >>> f, p = welch_psd(u, 100.0, 128)
    >>> f2, p2 = welch(u, 100.0, window="hann", nperseg=128, detrend="constant")
    >>> bool(np.allclose(p, p2, rtol=1e-12, atol=0.0)), bool(np.array_equal(f, f2))
    (True, True)
    """
    step = nperseg - nperseg // 2
    segs = np.lib.stride_tricks.sliding_window_view(u, nperseg)[::step]
    segs = segs - segs.mean(axis=1, keepdims=True)
    win = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(nperseg) / nperseg)
    spec = np.abs(np.fft.rfft(segs * win, axis=1)) ** 2 / (fs * float(np.sum(win * win)))
    psd = spec.mean(axis=0)
    # one-sided: every bin but DC (and Nyquist, for an even segment) counts twice
    psd[1 : (nperseg + 1) // 2] *= 2.0
    return np.fft.rfftfreq(nperseg, 1.0 / fs), psd


def hf_power(
    t: ArrayLike, u: ArrayLike, cutoff_hz: float = HF_CUTOFF_HZ, nperseg: int | None = None
) -> HFPower:
    """Power of a control signal above ``cutoff_hz``, from Welch's method.

    The one-sided power spectral density of ``u`` (``scipy.signal.welch``: Hann window,
    segments overlapping by half, each detrended by its mean) is summed over the bins
    strictly above the cutoff times the bin width, so that, by Parseval, the sum over all
    bins is the variance of ``u``: a sine of amplitude A above the cutoff contributes A^2/2.

    Parameters
    ----------
    t : array_like
        Uniformly sampled times, s.
    u : array_like
        The signal (a channel's input: N m or N).
    cutoff_hz : float
        Frequency above which the power is counted, Hz (default `HF_CUTOFF_HZ`).
    nperseg : int, optional
        Samples per Welch segment. Default: `WELCH_SEGMENT_S` (1 s) of samples,
        capped by the number of samples, so the resolution is 1 Hz in any window of 1 s or
        more and the window's length below that.

    Returns
    -------
    HFPower
        ``power`` in (unit of u)^2 (N^2 m^2 for a torque, N^2 for the thrust) and
        ``fraction``, the share of the total power without DC (the variance of ``u`` over
        the window) lying above the cutoff, at most 1. Both are NaN when the cutoff is not
        below the Nyquist frequency (the samples cannot tell); ``fraction`` is NaN when
        ``u`` is constant to rounding.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 10, 0.002)                      # 500 Hz, 10 s
    >>> u = np.sin(2 * np.pi * 1 * t) + 0.1 * np.sin(2 * np.pi * 50 * t)
    >>> p = hf_power(t, u, cutoff_hz=10.0)
    >>> round(p.power, 4), round(p.fraction, 4)          # 0.1^2 / 2 and 0.01 / 1.01
    (0.005, 0.0099)
    """
    t = np.asarray(t, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    fs = 1.0 / _uniform_step(t)
    if not cutoff_hz < 0.5 * fs:
        return HFPower(float("nan"), float("nan"))
    if nperseg is None:
        nperseg = int(round(WELCH_SEGMENT_S * fs))
    nperseg = max(2, min(int(nperseg), u.size))
    f, psd = welch_psd(u, fs, nperseg)
    df = float(f[1] - f[0])
    power = float(np.sum(psd[f > cutoff_hz]) * df)
    # The total is the variance over the whole window, not the spectrum's sum: with 1 Hz
    # bins the Hann window leaks part of a ~1 Hz motion into the DC bin (17 % of a 1 Hz
    # sine), and slow drifts longer than a segment are detrended away segment by segment;
    # both are non-DC power of u all the same.
    total = float(np.var(u))
    # A constant u (a hovering PID thrust, say) only has rounding noise: its "fraction" would
    # be the spectrum of that noise, so it is left undefined.
    constant = float(np.ptp(u)) <= _ROUNDING * float(np.max(np.abs(u)))
    fraction = min(1.0, power / total) if total > 0.0 and not constant else float("nan")
    return HFPower(power, fraction)


def sign_changes_per_s(
    t: ArrayLike, udot: ArrayLike, rel_tol: float = SIGN_REL_TOL, abs_tol: float = 0.0
) -> float:
    """Number of sign changes of ``udot`` per second of ``t``.

    Samples with ``|udot| <= max(rel_tol * max|udot|, abs_tol)`` carry no sign: they are
    skipped, and the signs of the samples either side of them are compared. So exact zeros
    (a constant u) count nothing, and a rate that dithers about zero at rounding level
    neither.

    Parameters
    ----------
    t : array_like
        Times, s (increasing; the rate is over ``t[-1] - t[0]``).
    udot : array_like
        du/dt (unit of u per s).
    rel_tol : float
        Tolerance relative to the window's max |udot|, dimensionless (default
        `SIGN_REL_TOL`, 1e-9: far below any real excursion, far above rounding).
    abs_tol : float
        Absolute tolerance, unit of udot (default 0). `channel_metrics` sets it to
        rounding level of a finite-difference derivative.

    Returns
    -------
    float
        Sign changes per second, 1/s; 0 when ``udot`` never leaves the tolerance.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 10.0, 5001)
    >>> sign_changes_per_s(t, np.cos(2 * np.pi * 5 * t))  # 100 zeros in 10 s
    10.0
    >>> sign_changes_per_s(t, np.zeros_like(t))
    0.0
    """
    t = np.asarray(t, dtype=np.float64)
    udot = np.asarray(udot, dtype=np.float64)
    span = float(t[-1] - t[0]) if t.size else 0.0
    if not span > 0:
        raise ValueError("t must span a positive time")
    mag = np.abs(udot)
    tol = max(rel_tol * float(mag.max()), abs_tol)
    signs = np.sign(udot[mag > tol])
    return float(np.count_nonzero(signs[1:] != signs[:-1])) / span
