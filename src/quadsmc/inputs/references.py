"""Reference commands per channel with their first three time derivatives.

The controller needs the reference up to its third derivative (mu-double-dot, erratum E9),
so every primitive here is at least C^3 unless the user asks for a hard step (or a minimum-
jerk kind, C^2). A channel's reference is the sum of its primitives. Each primitive is one
row of a float table so the compiled kernel can evaluate it:

    [channel, kind, t_start, t_end, amplitude, angular_frequency, phase, duration]

A waypoint trajectory (``min_snap_waypoints``, ``min_jerk_waypoints``) is solved for in
Python when the table is packed (`waypoint_polynomials`) and stored as two rows per
polynomial segment, in the same eight columns, so the table of every other kind is
unchanged::

    [channel, REF_POLY,      t_i,         t_(i+1),    a0, a1, a2, a3]
    [channel, REF_POLY_TAIL, hold_before, hold_after, a4, a5, a6, a7]

with p(s) = sum_k a_k s^k in the segment's normalised time s = (t - t_i) / (t_(i+1) - t_i);
``hold_before`` (first segment) and ``hold_after`` (last segment) are 1 where the trajectory
holds its first waypoint before t_0 and its last one after t_n, 0 otherwise. The kernel
skips tail rows on their own.

Channels: 0 roll (rad), 1 pitch (rad), 2 yaw (rad), 3 altitude (m), 4 x (m), 5 y (m) (x and y
are used by the position loop, `quadsmc.controllers.position`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np

from quadsmc.core.jit import jit
from quadsmc.core.schema import ConfigError

REF_CHANNELS = ("roll", "pitch", "yaw", "altitude", "x", "y")
#: Length of the reference vector: four derivatives (0..3) per channel.
N_REF = 4 * len(REF_CHANNELS)
N_REF_COLS = 8
REF_CONSTANT, REF_SMOOTH_STEP, REF_SINUSOID, REF_STEP, REF_MIN_JERK = 0, 1, 2, 3, 4
#: Head and tail rows of one polynomial segment of a waypoint trajectory (module docstring).
REF_POLY, REF_POLY_TAIL = 5, 6
#: Derivative order r whose integral of squares each waypoint kind minimises; its segments
#: have degree 2 r - 1 (7: minimum snap, 5: minimum jerk).
WAYPOINT_ORDER = {"min_snap_waypoints": 4, "min_jerk_waypoints": 3}
#: Most waypoints one term may have. The kernel scans every row of the table at each of the
#: four RK4 stages of every step, so a term's cost per step grows with its segments (two
#: rows each), and the dense KKT system of `waypoint_polynomials` grows with their
#: square; 50 waypoints (98 rows) keep both small. Longer paths: split them over time.
MAX_WAYPOINTS = 50


@jit
def smoothstep(tau):
    """Septic smoothstep h(tau) on [0, 1] and its first three derivatives (C^3 at both ends)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0, 0.0
    t2 = tau * tau
    t3 = t2 * tau
    t4 = t3 * tau
    return (
        t4 * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t3),
        t3 * (140.0 - 420.0 * tau + 420.0 * t2 - 140.0 * t3),
        t2 * (420.0 - 1680.0 * tau + 2100.0 * t2 - 840.0 * t3),
        tau * (840.0 - 5040.0 * tau + 8400.0 * t2 - 4200.0 * t3),
    )


@jit
def min_jerk(tau):
    """Quintic minimum-jerk step h(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1] and its
    first three derivatives (C^2; the jerk jumps at both ends, finite)."""
    if tau <= 0.0 or tau >= 1.0:
        return (0.0 if tau <= 0.0 else 1.0), 0.0, 0.0, 0.0
    t2 = tau * tau
    return (
        t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - tau) ** 2,
        60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
        60.0 * (1.0 - 6.0 * tau + 6.0 * t2),
    )


@jit
def reference(t, table, ref):
    """Fill ``ref[4*ch + k]`` with the k-th derivative (k = 0..3) of channel ch at time t."""
    for i in range(N_REF):
        ref[i] = 0.0
    for row in range(table.shape[0]):
        ch = int(table[row, 0])
        kind = int(table[row, 1])
        t0 = table[row, 2]
        t1 = table[row, 3]
        amp = table[row, 4]
        base = 4 * ch
        if kind == REF_CONSTANT:
            ref[base] += amp
        elif kind == REF_STEP:
            if t >= t0:
                ref[base] += amp
        elif kind == REF_SMOOTH_STEP or kind == REF_MIN_JERK:
            dur = table[row, 7]
            if kind == REF_SMOOTH_STEP:
                h0, h1, h2, h3 = smoothstep((t - t0) / dur)
            else:
                h0, h1, h2, h3 = min_jerk((t - t0) / dur)
            ref[base] += amp * h0
            ref[base + 1] += amp * h1 / dur
            ref[base + 2] += amp * h2 / (dur * dur)
            ref[base + 3] += amp * h3 / (dur * dur * dur)
        elif kind == REF_SINUSOID:
            if t < t0 or t >= t1:
                continue
            om = table[row, 5]
            arg = om * (t - t0) + table[row, 6]
            sn = math.sin(arg)
            cs = math.cos(arg)
            s0 = sn
            s1 = om * cs
            s2 = -om * om * sn
            s3 = -om * om * om * cs
            ramp = table[row, 7]
            w0, w1, w2, w3 = 1.0, 0.0, 0.0, 0.0
            if ramp > 0.0:
                if t < t0 + ramp:
                    w0, w1, w2, w3 = smoothstep((t - t0) / ramp)
                    w1 /= ramp
                    w2 /= ramp * ramp
                    w3 /= ramp * ramp * ramp
                elif t > t1 - ramp:
                    # Fade-out: the window mirrored in time, so odd derivatives flip sign.
                    w0, w1, w2, w3 = smoothstep((t1 - t) / ramp)
                    w1 /= -ramp
                    w2 /= ramp * ramp
                    w3 /= -(ramp * ramp * ramp)
            # Leibniz rule for the windowed sinusoid.
            ref[base] += amp * w0 * s0
            ref[base + 1] += amp * (w1 * s0 + w0 * s1)
            ref[base + 2] += amp * (w2 * s0 + 2.0 * w1 * s1 + w0 * s2)
            ref[base + 3] += amp * (w3 * s0 + 3.0 * w2 * s1 + 3.0 * w1 * s2 + w0 * s3)
        elif kind == REF_POLY:
            tail = row + 1
            held = False
            # Compare times, not s, so that rounding in s never leaves an instant between
            # two segments uncovered.
            if t < t0:
                if table[tail, 2] == 0.0:
                    continue
                s, held = 0.0, True
            elif t >= t1:
                if table[tail, 3] == 0.0:
                    continue
                s, held = 1.0, True
            else:
                s = (t - t0) / (t1 - t0)
            # Horner's scheme for p and its first three s-derivatives at once (p_k holds
            # p^(k)(s) / k!).
            p0 = p1 = p2 = p3 = 0.0
            for k in range(7, -1, -1):
                c = table[row, 4 + k] if k < 4 else table[tail, k]
                p3 = p3 * s + p2
                p2 = p2 * s + p1
                p1 = p1 * s + p0
                p0 = p0 * s + c
            ref[base] += p0
            if not held:
                dur = t1 - t0
                ref[base + 1] += p1 / dur
                ref[base + 2] += 2.0 * p2 / (dur * dur)
                ref[base + 3] += 6.0 * p3 / (dur * dur * dur)


# ---------------------------------------------------------------- waypoint trajectories
def waypoint_polynomials(times, waypoints, order) -> np.ndarray:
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


def check_waypoints(term, where: str = "reference") -> None:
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


# ---------------------------------------------------------------- terms and packing
@dataclass(frozen=True)
class ReferenceTerm:
    """One primitive of a channel's reference.

    Attributes
    ----------
    channel : str
        ``roll``, ``pitch``, ``yaw`` (rad), ``altitude``, ``x`` or ``y`` (m).
    kind : str
        ``constant`` (``amplitude`` at all times), ``smooth_step`` (C^3 septic transition of
        height ``amplitude`` from ``t_start`` over ``duration``), ``sinusoid``
        (``amplitude * sin(angular_frequency (t - t_start) + phase)`` on
        [``t_start``, ``t_end``), faded in and out over ``duration`` with the same septic
        window; ``duration = 0`` switches it hard) or ``step`` (a hard step at ``t_start``
        whose derivatives are taken as zero: not C^0, for users who want the literal step)
        or ``min_jerk_step`` (the quintic minimum-jerk rest-to-rest segment, C^2: its jerk
        jumps at the ends; ``smooth_step`` is the septic minimum-snap rest-to-rest segment,
        C^3). A sequence of either flies through waypoints, stopping at each.
        ``min_snap_waypoints`` and ``min_jerk_waypoints`` fly through ``waypoints`` at
        ``times`` without stopping (`waypoint_polynomials`): degree-7 segments, C^6
        at the interior waypoints and at rest to the jerk at both ends (C^3 there), or
        degree-5 segments, C^4 inside and at rest to the acceleration at the ends (C^2
        there, the jerk jumps); the first waypoint is held before its time and the last
        after it. These two take only ``waypoints`` and ``times``.
    amplitude : float
        rad or m.
    t_start, t_end : float
        s. ``t_end`` is used by ``sinusoid`` only.
    angular_frequency : float
        rad/s, ``sinusoid`` only.
    phase : float
        rad, ``sinusoid`` only.
    duration : float
        s: transition time of ``smooth_step``, fade time of ``sinusoid``.
    waypoints : tuple of float
        rad or m: the values the waypoint kinds pass through.
    times : tuple of float
        s, strictly increasing: when they pass through each of ``waypoints``.
    """

    channel: str
    kind: str
    amplitude: float = 0.0
    t_start: float = 0.0
    t_end: float = math.inf
    angular_frequency: float = 0.0
    phase: float = 0.0
    duration: float = 0.0
    waypoints: tuple = ()
    times: tuple = ()

    KINDS = {
        "constant": REF_CONSTANT,
        "smooth_step": REF_SMOOTH_STEP,
        "min_jerk_step": REF_MIN_JERK,
        "sinusoid": REF_SINUSOID,
        "step": REF_STEP,
        "min_snap_waypoints": REF_POLY,
        "min_jerk_waypoints": REF_POLY,
    }

    def __post_init__(self):
        # Tuples keep the frozen term hashable whatever sequence it was given.
        object.__setattr__(self, "waypoints", tuple(map(float, self.waypoints)))
        object.__setattr__(self, "times", tuple(map(float, self.times)))

    @property
    def is_waypoints(self) -> bool:
        return self.kind in WAYPOINT_ORDER

    def to_dict(self) -> dict:
        """The term's fields as a scenario gives them: the waypoint kinds' two lists, or
        every other kind's scalars (an infinite ``t_end`` left out)."""
        if self.is_waypoints:
            return {
                "channel": self.channel,
                "kind": self.kind,
                "waypoints": list(self.waypoints),
                "times": list(self.times),
            }
        return {
            k: v
            for k, v in asdict(self).items()
            if k not in ("waypoints", "times") and not (isinstance(v, float) and math.isinf(v))
        }

    def to_row(self) -> np.ndarray:
        """The single table row of a kind other than the waypoint kinds."""
        if self.is_waypoints:
            raise ValueError(f"a {self.kind} term packs into several rows: use to_rows")
        return np.array(
            [
                REF_CHANNELS.index(self.channel),
                self.KINDS[self.kind],
                self.t_start,
                self.t_end,
                self.amplitude,
                self.angular_frequency,
                self.phase,
                self.duration,
            ],
            dtype=np.float64,
        )

    def to_rows(self) -> np.ndarray:
        """Table rows (k, 8) of the term: one, or two per segment of a waypoint kind."""
        if not self.is_waypoints:
            return self.to_row()[None]
        check_waypoints(self)
        coeffs = waypoint_polynomials(self.times, self.waypoints, WAYPOINT_ORDER[self.kind])
        n = coeffs.shape[0]
        padded = np.zeros((n, 8))
        padded[:, : coeffs.shape[1]] = coeffs
        ch = REF_CHANNELS.index(self.channel)
        rows = np.zeros((2 * n, N_REF_COLS))
        for i in range(n):
            rows[2 * i] = [ch, REF_POLY, self.times[i], self.times[i + 1], *padded[i, :4]]
            rows[2 * i + 1] = [ch, REF_POLY_TAIL, float(i == 0), float(i == n - 1), *padded[i, 4:]]
        return rows


def pack_reference(terms) -> np.ndarray:
    """Float table (n_rows, 8) for `reference`; at least one (zero) row."""
    rows = [t.to_rows() for t in terms]
    if not rows:
        rows = [ReferenceTerm("roll", "constant", 0.0).to_rows()]
    return np.vstack(rows)


def evaluate_reference(terms_or_table, t) -> np.ndarray:
    """Reference at times ``t``: array of shape (len(t), 6 channels, 4 derivative orders).

    Examples
    --------
    >>> from quadsmc.inputs.references import ReferenceTerm, evaluate_reference
    >>> r = evaluate_reference([ReferenceTerm("altitude", "smooth_step", 10.0, 0.0,
    ...                         duration=2.0)], [0.0, 1.0, 2.0])
    >>> r[:, 3, 0].round(3).tolist()
    [0.0, 5.0, 10.0]
    >>> wp = ReferenceTerm("x", "min_snap_waypoints", waypoints=[0.0, 2.0, 1.0],
    ...                    times=[0.0, 2.0, 4.0])
    >>> evaluate_reference([wp], [-1.0, 2.0, 5.0])[:, 4, 0].round(6).tolist()
    [0.0, 2.0, 1.0]
    """
    table = (
        terms_or_table if isinstance(terms_or_table, np.ndarray) else pack_reference(terms_or_table)
    )
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    out = np.empty((t.size, N_REF))
    for n in range(t.size):
        reference(t[n], table, out[n])
    return out.reshape(t.size, len(REF_CHANNELS), 4)
