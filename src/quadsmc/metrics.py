"""Metrics: pure functions of a result and a time window.

Integrals use the trapezoidal rule over the saved samples; the total variations are sums
over consecutive saved samples, so they depend on ``solver.save_every`` (the paper scenario
saves at 500 Hz).
"""

from __future__ import annotations

import math

import numpy as np

from .plant import CHANNELS, INPUT_NAMES

METRICS = ("rmse", "iae", "ise", "itae", "max_abs_error", "settling_time", "overshoot",
           "control_energy", "control_tv", "control_rate_tv")

#: Absolute floor of the settling band per channel (rad, rad, rad, m).
SETTLING_FLOOR = {"roll": 1e-3, "pitch": 1e-3, "yaw": 1e-3, "altitude": 1e-2}


def _trapz(y, x):
    if y.size < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def window_mask(t, window):
    t0, t1 = window
    if not t0 < t1:
        raise ValueError(f"window = {window!r}: T0 must be smaller than T1")
    m = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
    if m.sum() < 2:
        raise ValueError(f"window = {window!r} holds fewer than two samples of the run "
                         f"(t from {t[0]:g} to {t[-1]:g} s)")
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
        ``scale`` the larger of the reference's range and the initial |error|.

    Returns
    -------
    dict
        ``rmse``, ``iae``, ``ise``, ``itae`` (time from the window's start), ``max_abs_error``,
        ``settling_time`` (s after the window's start; NaN if never settled),
        ``overshoot`` (% of the reference change, or of the initial error when the
        reference is constant; NaN when neither exceeds the settling band or when the
        reference is not monotone in the window, e.g. a sinusoid), ``control_energy`` (integral of u^2),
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
    out["control_rate_tv"] = (float(np.sum(np.abs(np.diff(udot)))) if udot is not None
                              else float("nan"))
    return out


def channel_metrics(result, window=None) -> dict:
    """``{channel: {metric: value}}`` for roll, pitch, yaw and altitude over ``window``.

    ``window`` is ``(t0, t1)`` in s; the whole run by default.
    """
    t = result.t
    window = window or (float(t[0]), float(t[-1]))
    m = window_mask(t, window)
    out = {}
    for i, c in enumerate(CHANNELS):
        udot = result.signals.get(f"udot_{c}")
        out[c] = tracking_metrics(
            t[m], result[c][m], result[f"ref_{c}"][m], result[INPUT_NAMES[i]][m],
            None if udot is None else udot[m], settling_floor=SETTLING_FLOOR[c])
    return out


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
