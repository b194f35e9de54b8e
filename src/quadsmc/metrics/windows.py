"""Windows and sampling: which saved samples a metric sees, and the two sums over them.

Every metric is taken over a half-open window t0 <= t < t1 (`window_mask`) of the saved
samples. Integrals use the trapezoidal rule over those samples (`_trapz`); the spectral and
rate metrics need them uniformly sampled (`_uniform_step`).
"""

from __future__ import annotations

import numpy as np


def _trapz(y: np.ndarray, x: np.ndarray) -> float:
    if y.size < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


#: Tolerance of a window's edges, s: a sample time within it of t0 counts as t0, of t1 as
#: t1 (sample times t_start + k dt carry rounding).
WINDOW_EDGE_S = 1e-9


def window_mask(t: np.ndarray, window: tuple[float, float]) -> np.ndarray:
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


def _uniform_step(t: np.ndarray) -> float:
    """The sampling period of uniformly sampled ``t`` (s); ValueError otherwise."""
    if t.size < 2:
        raise ValueError("need at least two samples")
    steps = np.diff(t)
    dt = float(steps.mean())
    if not dt > 0 or float(np.ptp(steps)) > 1e-6 * dt:
        raise ValueError("t must be strictly increasing and uniformly sampled")
    return dt
