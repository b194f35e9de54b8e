"""Tracking and step-response metrics of one channel: error integrals, settling time,
overshoot, and the control energy and total variations that come with them
(`tracking_metrics`); the horizontal tracking of a position-controlled run
(`position_metrics`).

Integrals use the trapezoidal rule over the saved samples; the total variations are sums
over consecutive saved samples, so they depend on ``solver.save_every`` (the paper scenario
saves at 500 Hz).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from quadsmc.metrics.windows import _trapz, window_mask

if TYPE_CHECKING:
    from quadsmc.sim.result import Result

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

#: Absolute floor of the settling band per channel (rad, rad, rad, m).
SETTLING_FLOOR = {"roll": 1e-3, "pitch": 1e-3, "yaw": 1e-3, "altitude": 1e-2}


def tracking_metrics(
    t: np.ndarray,
    y: np.ndarray,
    r: np.ndarray,
    u: np.ndarray,
    udot: np.ndarray | None = None,
    settling_fraction: float = 0.02,
    settling_floor: float = 1e-3,
) -> dict[str, float]:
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


def position_metrics(
    result: Result, window: tuple[float, float] | None = None
) -> dict[str, float] | None:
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
