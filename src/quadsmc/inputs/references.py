"""Reference commands per channel with their first three time derivatives: the terms a
scenario gives (`ReferenceTerm`), packed into the float table the compiled kernel evaluates
(`pack_reference`), and their values at given times (`evaluate_reference`).

The controller needs the reference up to its third derivative (mu-double-dot, erratum E9),
so every primitive here is at least C^3 unless the user asks for a hard step (or a minimum-
jerk kind, C^2). A channel's reference is the sum of its primitives. The table's layout and
its compiled evaluation are `quadsmc.inputs.reference_kernel`; the waypoint kinds' polynomials
are solved in `quadsmc.inputs.waypoints`. Every name of both stays importable from here.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

from quadsmc.core.jit import jit as jit
from quadsmc.core.schema import ConfigError as ConfigError
from quadsmc.inputs.reference_kernel import (
    N_REF,
    N_REF_COLS,
    REF_CHANNELS,
    REF_CONSTANT,
    REF_MIN_JERK,
    REF_POLY,
    REF_POLY_TAIL,
    REF_SINUSOID,
    REF_SMOOTH_STEP,
    REF_STEP,
    min_jerk,
    reference,
    smoothstep,
)
from quadsmc.inputs.waypoints import (
    MAX_WAYPOINTS,
    WAYPOINT_ORDER,
    check_waypoints,
    waypoint_polynomials,
)
from quadsmc.inputs.waypoints import _solve_waypoints as _solve_waypoints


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

    def __post_init__(self) -> None:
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


def pack_reference(terms: Iterable[ReferenceTerm]) -> np.ndarray:
    """Float table (n_rows, 8) for `reference`; at least one (zero) row."""
    rows = [t.to_rows() for t in terms]
    if not rows:
        rows = [ReferenceTerm("roll", "constant", 0.0).to_rows()]
    return np.vstack(rows)


def evaluate_reference(
    terms_or_table: Iterable[ReferenceTerm] | np.ndarray, t: ArrayLike
) -> np.ndarray:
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


__all__ = [
    "MAX_WAYPOINTS",
    "N_REF",
    "N_REF_COLS",
    "REF_CHANNELS",
    "REF_CONSTANT",
    "REF_MIN_JERK",
    "REF_POLY",
    "REF_POLY_TAIL",
    "REF_SINUSOID",
    "REF_SMOOTH_STEP",
    "REF_STEP",
    "WAYPOINT_ORDER",
    "ReferenceTerm",
    "check_waypoints",
    "evaluate_reference",
    "min_jerk",
    "pack_reference",
    "reference",
    "smoothstep",
    "waypoint_polynomials",
]
