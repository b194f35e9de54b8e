"""What a figure reads from a result: its signals aligned with its time vector, the
tracking errors, the finite samples, the time span to show and the disturbance intervals.

Every reader tolerates what a diverged, truncated or foreign result lacks: a missing signal
is ``None``, a short one is padded with NaN, and non-finite samples are dropped before
anything is drawn.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from quadsmc.sim.result import Result


def _has(result, name) -> bool:
    try:
        return name in result.signals
    except AttributeError:  # pragma: no cover
        return False


def _time(result) -> np.ndarray:
    t = np.asarray(getattr(result, "t", np.zeros(0)), dtype=float).ravel()
    return t


def _sig(result, name):
    """Signal ``name`` as a float array aligned with ``result.t`` (truncated or padded
    with NaN to its length), or ``None`` when the result has no such signal."""
    if not _has(result, name):
        return None
    y = np.asarray(result.signals[name], dtype=float).ravel()
    n = _time(result).size
    if y.size >= n:
        return y[:n]
    return np.concatenate([y, np.full(n - y.size, np.nan)])


def _error(result, channel):
    """Tracking error e = y - y_d of eq. (26); from the states when no diagnostic exists."""
    e = _sig(result, f"e_{channel}")
    if e is None:
        y, r = _sig(result, channel), _sig(result, f"ref_{channel}")
        if y is not None and r is not None:
            e = y - r
    return e


def _finite(t, y, positive=False):
    """(t, y) without non-finite samples (and without y <= 0 when ``positive``)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    m = np.isfinite(t) & np.isfinite(y)
    if positive:
        m &= y > 0
    return t[m], y[m]


def _enough(result) -> bool:
    t = _time(result)
    return int(np.count_nonzero(np.isfinite(t))) >= 2


def _time_limits(result):
    """The scenario's intended interval, so a truncated run shows where it stopped."""
    t = _time(result)
    tf = t[np.isfinite(t)]
    lo, hi = (float(tf.min()), float(tf.max())) if tf.size else (0.0, 1.0)
    solver = getattr(getattr(result, "scenario", None), "solver", None)
    t0 = getattr(solver, "t_start", None)
    t1 = getattr(solver, "t_final", None)
    if t0 is not None and t1 is not None and math.isfinite(t0) and math.isfinite(t1) and t1 > t0:
        lo, hi = min(lo, float(t0)), max(hi, float(t1))
    if hi <= lo:
        hi = lo + 1.0
    return lo, hi


def disturbance_intervals(
    result: Result, channel: str = "altitude", *, merge_gap: float | None = None
) -> list[tuple[float, float]]:
    """Time intervals ``[(t0, t1), ...]`` where ``dist_{channel}`` is non-zero.

    Isolated zero samples (a sinusoidal disturbance crossing zero) do not split an
    interval: gaps up to ``merge_gap`` seconds (default: three sample intervals) merge.
    """
    t = _time(result)
    d = _sig(result, f"dist_{channel}")
    if d is None or t.size == 0:
        return []
    on = np.isfinite(d) & (np.abs(d) > 0) & np.isfinite(t)
    if not on.any():
        return []
    if merge_gap is None:
        dt = np.diff(t[np.isfinite(t)])
        merge_gap = 3.0 * float(np.median(dt)) if dt.size else 0.0
    idx = np.flatnonzero(on)
    breaks = np.flatnonzero(np.diff(t[idx]) > merge_gap + 1e-12)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]])
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]
