"""Metrics: pure functions of a result and a time window.

Integrals use the trapezoidal rule over the saved samples; the total variations are sums
over consecutive saved samples, so they depend on ``solver.save_every`` (the paper scenario
saves at 500 Hz).

Besides the tracking metrics, the *comparison metrics* (`COMPARISON_METRICS`) put
controllers side by side on what a sliding-mode design trades for robustness: the
high-frequency power of the control (`hf_power`), how often its rate switches sign
(`sign_changes_per_s`), how long the sliding variable takes to come back to the
surface after each transient (`reaching_times`), and the rotor thrusts the inputs
demand (`vehicle_metrics`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from quadsmc.vehicle.paper_model import CHANNELS, INPUT_NAMES

#: Tracking metrics of `tracking_metrics`, per channel.
TRACKING_METRICS = (
    "rmse",
    "iae",
    "ise",
    "itae",
    "max_abs_error",
    "settling_time",
    "overshoot",
    "control_energy",
    "control_tv",
    "control_rate_tv",
)
#: Comparison metrics per channel, added by `channel_metrics`.
CHANNEL_COMPARISON_METRICS = (
    "hf_power",
    "hf_power_fraction",
    "udot_sign_changes_per_s",
    "reaching_time",
)
#: Comparison metrics of the whole vehicle, from `vehicle_metrics`.
VEHICLE_METRICS = ("peak_rotor_thrust", "min_rotor_thrust")
#: Every comparison metric (per channel, then of the vehicle).
COMPARISON_METRICS = CHANNEL_COMPARISON_METRICS + VEHICLE_METRICS
#: The keys of each channel's dict in `channel_metrics` (its JSON contract).
METRICS = TRACKING_METRICS + CHANNEL_COMPARISON_METRICS

#: Absolute floor of the settling band per channel (rad, rad, rad, m).
SETTLING_FLOOR = {"roll": 1e-3, "pitch": 1e-3, "yaw": 1e-3, "altitude": 1e-2}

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
#: Default band of `reaching_times`: this fraction of the segment's peak |sliding| ...
REACHING_REL_BAND = 1e-2
#: ... but never narrower than this (unit of the sliding variable). About twice the largest
#: chattering of sigma once on the surface in the paper scenario (measured acceleration,
#: dt = 1e-3: up to 9e-3 on roll, 2e-4 to 7e-4 on the other channels), so a transient that
#: does not knock sigma off the surface reads 0 s instead of NaN (a band narrower than the
#: discretisation chattering can never be entered).
REACHING_FLOOR = 2e-2
#: Variation at rounding level, relative to the signal's magnitude (1000 ulp): below it a
#: signal counts as constant (no HF fraction, no sign changes of its finite difference).
_ROUNDING = 1e3 * np.finfo(float).eps
#: Disturbance channels a sliding variable can see: x and y act on the horizontal position
#: only, which no controller here regulates, so their terms are no transients.
_CONTROLLED = frozenset(CHANNELS)


def _trapz(y, x):
    if y.size < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


#: Tolerance of a window's edges, s: a sample time within it of t0 counts as t0, of t1 as
#: t1 (sample times t_start + k dt carry rounding).
WINDOW_EDGE_S = 1e-9


def window_mask(t, window):
    """The samples of ``t`` in ``window`` = (t0, t1): t0 <= t < t1, the half-open window of
    every reference, disturbance, claim and metric (a sample at t1 belongs to the next
    window), edges within `WINDOW_EDGE_S`.

    Examples
    --------
    >>> import numpy as np
    >>> window_mask(np.array([0.0, 1.0, 2.0, 3.0]), (1.0, 3.0)).tolist()
    [False, True, True, False]
    """
    t0, t1 = window
    if not t0 < t1:
        raise ValueError(f"window = {window!r}: T0 must be smaller than T1")
    m = (t >= t0 - WINDOW_EDGE_S) & (t < t1 - WINDOW_EDGE_S)
    if m.sum() < 2:
        raise ValueError(
            f"window = {window!r} holds fewer than two samples of the run "
            f"(t from {t[0]:g} to {t[-1]:g} s)"
        )
    return m


def tracking_metrics(t, y, r, u, udot=None, settling_fraction=0.02, settling_floor=1e-3):
    """Metrics of one channel over the given samples (already cut to the window).

    Parameters
    ----------
    t : ndarray
        Times, s.
    y, r : ndarray
        Output and reference (rad or m).
    u : ndarray
        The channel's generalised input (N m or N).
    udot : ndarray, optional
        Its time derivative, for ``control_rate_tv``.
    settling_fraction, settling_floor : float
        The settling band is ``max(settling_fraction * scale, settling_floor)`` with
        ``scale`` the larger of the reference's range and the initial |error|:
        ``settling_fraction`` dimensionless, ``settling_floor`` in the unit of ``y`` (rad
        or m).

    Returns
    -------
    dict
        ``rmse``, ``iae``, ``ise``, ``itae`` (time from the window's start), ``max_abs_error``,
        ``settling_time`` (s after the window's start; NaN if never settled),
        ``overshoot`` (% of the reference change, or of the initial error when the
        reference is constant; NaN when neither exceeds the settling band or when the
        reference is not monotone in the window, e.g. a sinusoid), ``control_energy`` (integral of
        u^2),
        ``control_tv`` and ``control_rate_tv`` (total variations of u and du/dt).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 101)
    >>> m = tracking_metrics(t, np.ones_like(t), np.zeros_like(t), np.ones_like(t))
    >>> round(m["rmse"], 6), round(m["itae"], 6)
    (1.0, 0.5)
    """
    e = y - r
    ae = np.abs(e)
    span = t[-1] - t[0]
    ise = _trapz(e * e, t)
    out = {
        "rmse": math.sqrt(ise / span) if span > 0 else float(ae[0]),
        "iae": _trapz(ae, t),
        "ise": ise,
        "itae": _trapz((t - t[0]) * ae, t),
        "max_abs_error": float(ae.max()),
    }
    scale = max(float(r.max() - r.min()), float(ae[0]))
    band = max(settling_fraction * scale, settling_floor)
    outside = np.nonzero(ae > band)[0]
    if outside.size == 0:
        out["settling_time"] = 0.0
    elif outside[-1] == ae.size - 1:
        out["settling_time"] = float("nan")
    else:
        out["settling_time"] = float(t[outside[-1] + 1] - t[0])
    dr = float(r[-1] - r[0])
    steps = np.diff(r)
    tiny = 1e-9 * (1.0 + float(np.abs(r).max()))
    monotone = bool(np.all(steps >= -tiny) or np.all(steps <= tiny))
    if not monotone:
        out["overshoot"] = float("nan")  # undefined for a reference that turns back
    elif abs(dr) > 1e-6 * (1.0 + float(np.abs(r).max())):
        out["overshoot"] = max(0.0, float(np.max((y - r[-1]) * np.sign(dr))) / abs(dr) * 100)
    elif ae[0] > band:
        out["overshoot"] = max(0.0, float(np.max(-e * np.sign(e[0]))) / ae[0] * 100)
    else:
        out["overshoot"] = float("nan")
    out["control_energy"] = _trapz(u * u, t)
    out["control_tv"] = float(np.sum(np.abs(np.diff(u))))
    out["control_rate_tv"] = (
        float(np.sum(np.abs(np.diff(udot)))) if udot is not None else float("nan")
    )
    return out


# ------------------------------------------------------------------ comparison metrics
def _uniform_step(t) -> float:
    """The sampling period of uniformly sampled ``t`` (s); ValueError otherwise."""
    if t.size < 2:
        raise ValueError("need at least two samples")
    steps = np.diff(t)
    dt = float(steps.mean())
    if not dt > 0 or float(np.ptp(steps)) > 1e-6 * dt:
        raise ValueError("t must be strictly increasing and uniformly sampled")
    return dt


class HFPower(NamedTuple):
    """Result of `hf_power` (unpacks as ``power, fraction``)."""

    #: Power of the signal above the cutoff, (unit of u)^2.
    power: float
    #: ``power`` over the total power above DC, in [0, 1].
    fraction: float


def welch_psd(u, fs, nperseg):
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
        Samples per segment, at least 2.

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


def hf_power(t, u, cutoff_hz=HF_CUTOFF_HZ, nperseg=None) -> HFPower:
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


def sign_changes_per_s(t, udot, rel_tol=SIGN_REL_TOL, abs_tol=0.0) -> float:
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


def reaching_times(
    t, sliding, transients, band=None, *, rel_band=REACHING_REL_BAND, band_floor=REACHING_FLOOR
) -> np.ndarray:
    """Time after each transient until |sliding| enters the band for good.

    The transients, sorted, cut the samples into segments: the segment of ``t_k`` holds the
    samples with ``t_k <= t < t_(k+1)`` (up to the last sample for the last transient). Its
    reaching time is ``t_i - t_k`` with ``t_i`` the earliest sample of the segment from which
    |sliding| stays within the band to the segment's end, so it resolves one sample period.

    Parameters
    ----------
    t : array_like
        Times, s (increasing).
    sliding : array_like
        The sliding variable (any unit).
    transients : array_like
        Instants t_k, s, within ``[t[0], t[-1]]``; exact duplicates count once.
    band : float, optional
        Absolute half-width of the band for every segment (unit of ``sliding``). By default
        each segment has its own, ``max(rel_band * peak, band_floor)`` with ``peak`` the
        segment's max |sliding|: relative so the measure does not depend on the size of the
        excursion, floored (`REACHING_FLOOR`) above the discretisation chattering of a
        sliding variable held on its surface.
    rel_band, band_floor : float
        The default band's parts (`REACHING_REL_BAND`, `REACHING_FLOOR`): ``rel_band``
        dimensionless, ``band_floor`` in the unit of ``sliding``.

    Returns
    -------
    ndarray
        Reaching time per sorted distinct transient, s; NaN where |sliding| is still outside
        the band at the segment's end (it never reaches before the next transient or the
        end of the samples) and where the segment holds no sample.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> s = np.exp(-t)                                   # band 1e-2: ln(100) = 4.605 s
    >>> reaching_times(t, s, [0.0], rel_band=1e-2, band_floor=0.0).round(3).tolist()
    [4.606]
    """
    t = np.asarray(t, dtype=np.float64)
    mag = np.abs(np.asarray(sliding, dtype=np.float64))
    tk = np.unique(np.asarray(transients, dtype=np.float64))
    if tk.size and (tk[0] < t[0] - 1e-9 or tk[-1] > t[-1] + 1e-9):
        raise ValueError(f"transients must lie in [{t[0]:g}, {t[-1]:g}] s, the samples' span")
    starts = np.searchsorted(t, tk - 1e-9, side="left")  # first sample at or after t_k
    ends = np.append(starts[1:], t.size)
    out = np.full(tk.size, np.nan)
    for k in range(tk.size):
        seg = mag[starts[k] : ends[k]]
        if seg.size == 0:
            continue
        half = band if band is not None else max(rel_band * float(seg.max()), band_floor)
        outside = np.flatnonzero(seg > half)
        if outside.size == 0:
            out[k] = max(0.0, float(t[starts[k]] - tk[k]))
        elif outside[-1] < seg.size - 1:
            out[k] = float(t[starts[k] + outside[-1] + 1] - tk[k])
    return out


def _all_instants(result) -> np.ndarray:
    """Every finite transient instant of the run (see `transient_instants`), sorted."""
    instants = [float(result.t[0])]
    scenario = getattr(result, "scenario", None)
    for r in getattr(scenario, "reference", ()) or ():
        if r.kind == "constant":
            continue
        # A waypoint trajectory starts moving at its first waypoint and does not stop
        # before its last, so only its start is a transient.
        instants.append(r.times[0] if r.times else r.t_start)
        if r.kind == "sinusoid":
            instants.append(r.t_end)
    for d in getattr(scenario, "disturbances", ()) or ():
        if d.channel in _CONTROLLED:
            instants += [d.t_start, d.t_end]
    return np.unique(np.array([x for x in instants if math.isfinite(x)], dtype=np.float64))


def _reaching_setup(result, window):
    """(sample indices, transients) for the reaching times in ``window``: the window's
    samples, less its last one when that is itself a transient instant (the sample already
    belongs to the phase that transient starts, e.g. d_z switching off at 30 s in a 20-30 s
    window, and would otherwise count against the previous one), and
    `transient_instants`."""
    t = result.t
    window = window or (float(t[0]), float(t[-1]))
    idx = np.flatnonzero(window_mask(t, window))
    tk = transient_instants(result, window)
    if np.any(np.abs(_all_instants(result) - t[idx[-1]]) <= 1e-9):
        idx = idx[:-1]
    return idx, tk


def transient_instants(result, window=None) -> np.ndarray:
    """The instants, s, that start a reaching phase in ``result`` within ``window``.

    They are the run's start; each reference term's ``t_start`` (``smooth_step`` counts from
    its start; a ``sinusoid`` also at its finite ``t_end``; a ``constant`` term is none; a
    waypoint kind's first waypoint time);
    and each disturbance term's finite ``t_start`` and ``t_end``, on the four controlled
    channels (x and y disturbances act on the horizontal position only, which no controller
    regulates). Every channel takes them all: the channels are coupled (e.g. the thrust's
    rotor speeds enter the attitude dynamics), so an excursion of one channel's sliding
    variable caused by another channel's transient is charged to that transient rather than
    to the run's start. Kept are the instants from the window's first sample to before its
    last; instants closer than one sample period keep the earliest. The instants are sorted.
    """
    t = result.t
    window = window or (float(t[0]), float(t[-1]))
    tw = t[window_mask(t, window)]
    tk = _all_instants(result)
    tk = tk[(tk >= tw[0] - 1e-9) & (tk < tw[-1] - 1e-9)]
    if tk.size < 2:
        return tk
    first = np.searchsorted(tw, tk - 1e-9, side="left")
    keep = np.concatenate(([True], first[1:] != first[:-1]))
    return tk[keep]


def sliding_signal(result, channel):
    """The channel's sliding variable: signal ``sliding_{channel}`` if the controller has
    one, else ``sigma_{channel}`` (the proposed controller's second layer, eq. 35), else
    ``None`` (e.g. the PID baseline)."""
    for name in (f"sliding_{channel}", f"sigma_{channel}"):
        if name in result.signals:
            return result.signals[name]
    return None


def channel_reaching_times(result, channel, window=None, band=None):
    """Every reaching time of ``channel``'s sliding variable in ``window``.

    Returns
    -------
    instants, times : ndarray
        The transients of `transient_instants` (s) and the reaching time after each
        (s, `reaching_times` with its default band unless ``band`` is given); the
        times are all NaN when the controller has no sliding variable.
    """
    idx, tk = _reaching_setup(result, window)
    sliding = sliding_signal(result, channel)
    if sliding is None:
        return tk, np.full(tk.size, np.nan)
    return tk, reaching_times(result.t[idx], sliding[idx], tk, band)


def _rotor_thrusts(result, window):
    t = result.t
    window = window or (float(t[0]), float(t[-1]))
    m = window_mask(t, window)
    return np.column_stack([result[f"thrust_{j}"][m] for j in range(1, 5)])


def peak_rotor_thrust(result, window=None) -> float:
    """Largest thrust of any rotor at any saved time in ``window``, N."""
    return float(_rotor_thrusts(result, window).max())


def min_rotor_thrust(result, window=None) -> float:
    """Smallest thrust of any rotor at any saved time in ``window``, N. A negative value is
    a thrust no fixed-pitch rotor can give: the paper's model leaves the inputs unsaturated,
    so it shows where the run is not physically realisable."""
    return float(_rotor_thrusts(result, window).min())


def vehicle_metrics(result, window=None) -> dict:
    """``{"peak_rotor_thrust": N, "min_rotor_thrust": N}`` over ``window`` (whole run by
    default), the extremes over the four rotors and the saved times.

    Parameters
    ----------
    result : Result
        A run (its ``thrust_1`` ... ``thrust_4`` signals).
    window : (float, float), optional
        ``(t0, t1)``, s; the whole run by default.

    Returns
    -------
    dict
        ``peak_rotor_thrust`` and ``min_rotor_thrust``, N (`VEHICLE_METRICS`).

    Examples
    --------
    >>> import quadsmc
    >>> from quadsmc.metrics import vehicle_metrics
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=2"]))
    >>> {k: round(v, 3) for k, v in vehicle_metrics(r, (0.0, 2.0)).items()}
    {'peak_rotor_thrust': 1.654, 'min_rotor_thrust': 1.531}
    """
    f = _rotor_thrusts(result, window)
    return {"peak_rotor_thrust": float(f.max()), "min_rotor_thrust": float(f.min())}


def position_metrics(result, window=None):
    """Horizontal tracking of a run with x, y references (position control): RMSE and the
    largest distance between (x, y) and (x_r, y_r) over ``window``, m; None without x, y
    references."""
    if "ref_x" not in result.signals:
        return None
    t = result.t
    m = window_mask(t, window or (float(t[0]), float(t[-1])))
    d = np.hypot(result["x"] - result["ref_x"], result["y"] - result["ref_y"])[m]
    return {
        "rmse": math.sqrt(_trapz(d * d, t[m]) / (t[m][-1] - t[m][0])),
        "max_abs_error": float(d.max()),
    }


def channel_metrics(result, window=None) -> dict:
    """``{channel: {metric: value}}`` for roll, pitch, yaw and altitude over ``window``.

    Each channel has the keys of `METRICS`: those of `tracking_metrics` and

    ``hf_power``, ``hf_power_fraction``
        `hf_power` of the channel's input above `HF_CUTOFF_HZ`, (N m)^2 or N^2.
    ``udot_sign_changes_per_s``
        `sign_changes_per_s` of du/dt, 1/s, du/dt being the forward difference of the
        saved input for every controller (so it depends on ``solver.save_every``), with
        rounding-level rates of a constant input ignored.
    ``reaching_time``
        The largest of `channel_reaching_times` (s): the worst case, so a controller
        is not credited for its easy transients; NaN when any transient in the window is
        not followed by a reach (a controller whose sliding variable is still off the band
        at the next transient has no finite worst case; a transient just before the
        window's end can give NaN too), when there is no transient in the window, or when
        the controller has no sliding variable.

    Parameters
    ----------
    result : Result
        A run (`quadsmc.simulate`).
    window : (float, float), optional
        ``(t0, t1)``, s, with at least two saved samples; the whole run by default.

    Returns
    -------
    dict of str -> dict of str -> float
        Channel -> metric -> value, in the units given above and in `tracking_metrics`.

    Raises
    ------
    ValueError
        A window with ``t0 >= t1`` or fewer than two samples.

    Examples
    --------
    >>> import quadsmc
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=2"]))
    >>> m = quadsmc.channel_metrics(r, (0.0, 2.0))
    >>> list(m)
    ['roll', 'pitch', 'yaw', 'altitude']
    >>> m["roll"]["max_abs_error"], round(m["roll"]["rmse"], 4)   # from roll(0) = 0.1 rad
    (0.1, 0.0531)
    """
    t = result.t
    window = window or (float(t[0]), float(t[-1]))
    m = window_mask(t, window)
    tw = t[m]
    idx, tk = _reaching_setup(result, window)
    out = {}
    for i, c in enumerate(CHANNELS):
        u = result[INPUT_NAMES[i]][m]
        # One estimator of du/dt for every controller, so the rate metrics compare them:
        # the forward difference of the recorded input, i.e. the rate the plant's input
        # had over each saved interval (a central difference would cancel an alternation
        # at the sampling rate; the proposed controller's analytic u' at the samples is a
        # sample of a switching signal and is not used here).
        step = _uniform_step(tw)
        rate = np.diff(u) / step
        out[c] = tracking_metrics(
            tw, result[c][m], result[f"ref_{c}"][m], u, rate, settling_floor=SETTLING_FLOOR[c]
        )
        hf = hf_power(tw, u)
        out[c]["hf_power"] = hf.power
        out[c]["hf_power_fraction"] = hf.fraction
        abs_tol = _ROUNDING * float(np.max(np.abs(u))) / step
        out[c]["udot_sign_changes_per_s"] = sign_changes_per_s(tw[:-1], rate, abs_tol=abs_tol)
        sliding = sliding_signal(result, c)
        if sliding is None or tk.size == 0:
            out[c]["reaching_time"] = float("nan")
        else:
            out[c]["reaching_time"] = float(np.max(reaching_times(t[idx], sliding[idx], tk)))
    return out


def flat_metrics(result, window=None) -> dict:
    """Every channel and vehicle metric of ``result`` as one flat row:
    ``{"altitude.rmse": ..., "vehicle.peak_rotor_thrust": ...}`` (tables, Parquet).

    Parameters
    ----------
    result : Result
        A run.
    window : (float, float), optional
        ``(t0, t1)``, s; the whole run by default.

    Returns
    -------
    dict of str -> float
        ``"<channel>.<metric>"`` of `channel_metrics`, then ``"vehicle.<metric>"`` of
        `vehicle_metrics`, in their units.

    Examples
    --------
    >>> import quadsmc
    >>> from quadsmc.metrics import flat_metrics
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=2"]))
    >>> row = flat_metrics(r)
    >>> len(row), list(row)[:2], list(row)[-1]
    (58, ['roll.rmse', 'roll.iae'], 'vehicle.min_rotor_thrust')
    """
    row = {f"{c}.{k}": v for c, m in channel_metrics(result, window).items() for k, v in m.items()}
    row.update({f"vehicle.{k}": v for k, v in vehicle_metrics(result, window).items()})
    return row


def jsonable(obj):
    """Replace NaN/inf by None (JSON has no NaN) and numpy scalars by floats."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj
