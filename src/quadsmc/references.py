"""Reference commands per channel with their first three time derivatives.

The controller needs the reference up to its third derivative (mu-double-dot, NOTES item 9),
so every primitive here is at least C^3 unless the user asks for a hard step. A channel's
reference is the sum of its primitives. Each primitive is one row of a float table so the
compiled kernel can evaluate it:

    [channel, kind, t_start, t_end, amplitude, angular_frequency, phase, duration]

Channels: 0 roll (rad), 1 pitch (rad), 2 yaw (rad), 3 altitude (m), 4 x (m), 5 y (m) (x and y
are used by the position loop, `quadsmc.position`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import jit

REF_CHANNELS = ("roll", "pitch", "yaw", "altitude", "x", "y")
#: Length of the reference vector: four derivatives (0..3) per channel.
N_REF = 4 * len(REF_CHANNELS)
N_REF_COLS = 8
K_CONSTANT, K_SMOOTH_STEP, K_SINUSOID, K_STEP, K_MIN_JERK = 0, 1, 2, 3, 4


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
    return (t4 * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t3),
            t3 * (140.0 - 420.0 * tau + 420.0 * t2 - 140.0 * t3),
            t2 * (420.0 - 1680.0 * tau + 2100.0 * t2 - 840.0 * t3),
            tau * (840.0 - 5040.0 * tau + 8400.0 * t2 - 4200.0 * t3))


@jit
def min_jerk(tau):
    """Quintic minimum-jerk step h(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1] and its
    first three derivatives (C^2; the jerk jumps at both ends, finite)."""
    if tau <= 0.0 or tau >= 1.0:
        return (0.0 if tau <= 0.0 else 1.0), 0.0, 0.0, 0.0
    t2 = tau * tau
    return (t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - tau) ** 2,
            60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2), 60.0 * (1.0 - 6.0 * tau + 6.0 * t2))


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
        if kind == K_CONSTANT:
            ref[base] += amp
        elif kind == K_STEP:
            if t >= t0:
                ref[base] += amp
        elif kind == K_SMOOTH_STEP or kind == K_MIN_JERK:
            dur = table[row, 7]
            if kind == K_SMOOTH_STEP:
                h0, h1, h2, h3 = smoothstep((t - t0) / dur)
            else:
                h0, h1, h2, h3 = min_jerk((t - t0) / dur)
            ref[base] += amp * h0
            ref[base + 1] += amp * h1 / dur
            ref[base + 2] += amp * h2 / (dur * dur)
            ref[base + 3] += amp * h3 / (dur * dur * dur)
        elif kind == K_SINUSOID:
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


@dataclass(frozen=True)
class ReferenceTerm:
    """One primitive of a channel's reference.

    Attributes
    ----------
    channel : str
        ``roll``, ``pitch``, ``yaw`` (rad) or ``altitude`` (m).
    kind : str
        ``constant`` (``amplitude`` at all times), ``smooth_step`` (C^3 septic transition of
        height ``amplitude`` from ``t_start`` over ``duration``), ``sinusoid``
        (``amplitude * sin(angular_frequency (t - t_start) + phase)`` on
        [``t_start``, ``t_end``), faded in and out over ``duration`` with the same septic
        window; ``duration = 0`` switches it hard) or ``step`` (a hard step at ``t_start``
        whose derivatives are taken as zero: not C^0, for users who want the literal step)
        or ``min_jerk_step`` (the quintic minimum-jerk rest-to-rest segment, C^2: its jerk
        jumps at the ends; ``smooth_step`` is the septic minimum-snap segment, C^3). A
        sequence of either on x, y and altitude flies through waypoints, stopping at each.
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
    """

    channel: str
    kind: str
    amplitude: float = 0.0
    t_start: float = 0.0
    t_end: float = math.inf
    angular_frequency: float = 0.0
    phase: float = 0.0
    duration: float = 0.0

    KINDS = {"constant": K_CONSTANT, "smooth_step": K_SMOOTH_STEP, "min_jerk_step": K_MIN_JERK,
             "sinusoid": K_SINUSOID,
             "step": K_STEP}

    def to_row(self) -> np.ndarray:
        return np.array(
            [REF_CHANNELS.index(self.channel), self.KINDS[self.kind], self.t_start, self.t_end,
             self.amplitude, self.angular_frequency, self.phase, self.duration],
            dtype=np.float64,
        )


def pack_reference(terms) -> np.ndarray:
    """Float table (n_terms, 8) for `reference`; at least one (zero) row."""
    rows = [t.to_row() for t in terms]
    if not rows:
        rows = [ReferenceTerm("roll", "constant", 0.0).to_row()]
    return np.vstack(rows)


def evaluate_reference(terms_or_table, t) -> np.ndarray:
    """Reference at times ``t``: array of shape (len(t), 6 channels, 4 derivative orders).

    Examples
    --------
    >>> from quadsmc.references import ReferenceTerm, evaluate_reference
    >>> r = evaluate_reference([ReferenceTerm("altitude", "smooth_step", 10.0, 0.0,
    ...                         duration=2.0)], [0.0, 1.0, 2.0])
    >>> r[:, 3, 0].round(3).tolist()
    [0.0, 5.0, 10.0]
    """
    table = (terms_or_table if isinstance(terms_or_table, np.ndarray)
             else pack_reference(terms_or_table))
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    out = np.empty((t.size, N_REF))
    for n in range(t.size):
        reference(t[n], table, out[n])
    return out.reshape(t.size, len(REF_CHANNELS), 4)
