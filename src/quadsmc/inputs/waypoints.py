"""Waypoint trajectories: the piecewise polynomials of ``min_snap_waypoints`` and
``min_jerk_waypoints`` (`waypoint_polynomials`), solved in Python when a reference table is
packed, and the check of a waypoint term's fields (`check_waypoints`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

from quadsmc.core.schema import ConfigError

if TYPE_CHECKING:
    from quadsmc.inputs.references import ReferenceTerm

#: Derivative order r whose integral of squares each waypoint kind minimises; its segments
#: have degree 2 r - 1 (7: minimum snap, 5: minimum jerk).
WAYPOINT_ORDER = {"min_snap_waypoints": 4, "min_jerk_waypoints": 3}
#: Most waypoints one term may have. The kernel scans every row of the table at each of the
#: four RK4 stages of every step, so a term's cost per step grows with its segments (two
#: rows each), and the dense KKT system of `waypoint_polynomials` grows with their
#: square; 50 waypoints (98 rows) keep both small. Longer paths: split them over time.
MAX_WAYPOINTS = 50


def waypoint_polynomials(
    times: Sequence[float], waypoints: Sequence[float], order: int
) -> np.ndarray:
    """Piecewise polynomial through waypoints minimising the integral of the squared
    ``order``-th derivative, at rest at both ends.

    The fixed-time problem of Mellinger & Kumar (2011): segment i is a polynomial of degree
    2 r - 1 (r = ``order``) on [t_i, t_(i+1)], and the cost sum_i integral (p_i^(r))^2 dt,
    a quadratic form in the coefficients, is minimised subject to

    - p_i(t_i) = w_i and p_i(t_(i+1)) = w_(i+1) (each segment joins its two waypoints),
    - derivatives 1 .. r - 1 zero at t_0 and t_n (rest: velocity, acceleration and, for
      minimum snap, jerk),
    - derivatives 1 .. r - 1 continuous at each interior waypoint.

    It is solved in the closed form of Richter, Bry & Roy (2013), which is better
    conditioned than the KKT system of the constrained QP and meets the constraints
    exactly: a segment's coefficients are a linear map (the inverse of the endpoint-
    derivative matrix) of the derivatives 0 .. r - 1 at its two ends; adjacent segments
    share the derivatives at their common waypoint, so continuity holds by construction;
    the positions and the end derivatives are fixed (d_F), the interior derivatives free
    (d_P), and the cost d' R d is minimised by d_P = -R_PP^-1 R_PF d_F. Waypoint times are
    given, not optimised.

    The minimiser is continuous up to derivative 2 r - 2 at the interior waypoints (6 for
    minimum snap, 4 for minimum jerk), not only r - 1: integrating the cost by parts, the
    free derivatives 1 .. r - 1 there make the jumps of derivatives r .. 2 r - 2 vanish at
    the optimum, as for the natural splines minimising integral (f'')^2 (de Boor 1978).

    Each segment is written in its normalised time s = (t - t_i) / T_i, T_i = t_(i+1) - t_i,
    so that the coefficients stay of the order of the waypoints whatever the durations;
    derivatives in time are then p^(k)(s) / T_i^k.

    Parameters
    ----------
    times : sequence of float
        Waypoint times t_0 < ... < t_n, s (at least two).
    waypoints : sequence of float
        Values w_0 .. w_n at those times, rad or m.
    order : int
        r: 4 minimum snap (degree-7 segments), 3 minimum jerk (degree 5).

    Returns
    -------
    numpy.ndarray
        (n segments, 2 r) coefficients a[i, k] of p_i(s) = sum_k a[i, k] s^k, in the
        waypoints' unit.

    References
    ----------
    D. Mellinger and V. Kumar, "Minimum snap trajectory generation and control for
    quadrotors", IEEE ICRA 2011, pp. 2520-2525.
    C. Richter, A. Bry and N. Roy, "Polynomial trajectory planning for aggressive quadrotor
    flight in dense indoor environments", ISRR 2013 (Springer Tracts in Advanced Robotics
    114, 2016, pp. 649-666), section 3.
    C. de Boor, "A Practical Guide to Splines", Springer 1978.

    Examples
    --------
    Two waypoints leave nothing free: the rest-to-rest segment, i.e. the septic smooth step
    (minimum snap) or the quintic minimum-jerk step:

    >>> from quadsmc.inputs.references import waypoint_polynomials
    >>> (waypoint_polynomials([0.0, 2.0], [0.0, 1.0], 4).round(9) + 0.0).tolist()
    [[0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0]]
    >>> (waypoint_polynomials([0.0, 2.0], [0.0, 1.0], 3).round(9) + 0.0).tolist()
    [[0.0, 0.0, 0.0, 10.0, -15.0, 6.0]]
    """
    return np.array(
        _solve_waypoints(tuple(map(float, times)), tuple(map(float, waypoints)), int(order))
    )


@lru_cache(maxsize=256)
def _solve_waypoints(times: tuple, waypoints: tuple, r: int) -> np.ndarray:
    # Cached: every pack of a scenario (each run of a study, each evaluate) solves again.
    n = len(times) - 1
    m = 2 * r  # coefficients per segment
    dur = np.diff(np.asarray(times))
    # Time in units of the mean duration: the derivative unknowns are then of comparable
    # size, and rescaling time only rescales the cost, not its minimiser.
    tau = dur / dur.mean()
    k = np.arange(m)
    # Endpoint-derivative matrix: rows j = 0..r-1 give p^(j)(0), rows r + j give p^(j)(1).
    ends = np.zeros((m, m))
    for j in range(r):
        ends[j, j] = math.factorial(j)
        ends[r + j, j:] = [math.perm(int(kk), j) for kk in k[j:]]
    to_coeffs = np.linalg.inv(ends)
    # Hessian of integral_0^1 (p^(r)(s))^2 ds in the coefficients.
    fall = np.array([math.perm(int(kk), r) if kk >= r else 0 for kk in k], dtype=float)
    expo = k[:, None] + k[None, :] - 2 * r + 1
    hess = np.where(expo > 0, np.outer(fall, fall) / np.maximum(expo, 1), 0.0)
    per_end = to_coeffs.T @ hess @ to_coeffs

    # Unknowns: d[j * r + q] = q-th time derivative at waypoint j (times scaled by tau).
    big = np.zeros((r * (n + 1), r * (n + 1)))
    for i in range(n):
        # s-derivatives are time derivatives times tau^q; the segment's cost in time is the
        # s-integral divided by tau^(2 r - 1).
        scale = np.tile(tau[i] ** np.arange(r), 2)
        idx = np.r_[i * r : (i + 1) * r, (i + 1) * r : (i + 2) * r]
        big[np.ix_(idx, idx)] += scale[:, None] * per_end * scale[None, :] * tau[i] ** (1 - 2 * r)
    d = np.zeros(r * (n + 1))
    d[::r] = waypoints  # positions; end derivatives stay 0 (rest)
    free = np.array([j * r + q for j in range(1, n) for q in range(1, r)], dtype=int)
    if free.size:
        fixed = np.setdiff1d(np.arange(d.size), free)
        d[free] = np.linalg.solve(big[np.ix_(free, free)], -big[np.ix_(free, fixed)] @ d[fixed])
    coeffs = np.empty((n, m))
    for i in range(n):
        scale = np.tile(tau[i] ** np.arange(r), 2)
        coeffs[i] = to_coeffs @ (scale * d[i * r : (i + 2) * r])
    coeffs.setflags(write=False)
    return coeffs


def check_waypoints(term: ReferenceTerm, where: str = "reference") -> None:
    """Raise `quadsmc.ConfigError` unless a waypoint term's ``times`` and
    ``waypoints`` define a trajectory: as many of each, 2 to `MAX_WAYPOINTS`, finite,
    times strictly increasing. ``where`` names the term in the message
    (``reference.3``)."""
    times, values = term.times, term.waypoints
    if len(times) != len(values):
        raise ConfigError(
            f"{where}.times has {len(times)} entries and {where}.waypoints "
            f"{len(values)}: give one time per waypoint"
        )
    if not 2 <= len(times) <= MAX_WAYPOINTS:
        raise ConfigError(
            f"{where}.waypoints has {len(values)} entries: a {term.kind} needs "
            f"between 2 and {MAX_WAYPOINTS} waypoints (split a longer path "
            "into several terms over time)"
        )
    for name, seq in (("times", times), ("waypoints", values)):
        for i, v in enumerate(seq):
            if not math.isfinite(v):
                raise ConfigError(
                    f"{where}.{name}[{i}] = {v!r} is outside the allowed range: a finite number"
                )
    for i in range(1, len(times)):
        if not times[i] > times[i - 1]:
            raise ConfigError(
                f"{where}.times[{i}] = {times[i]!r} must exceed {where}.times"
                f"[{i - 1}] = {times[i - 1]!r}: waypoint times must be "
                "strictly increasing"
            )
