"""The reference table and its compiled evaluation: a channel's reference and its first
three time derivatives at a time (`reference`), from the primitives' rows.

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

from quadsmc.core.jit import jit

REF_CHANNELS = ("roll", "pitch", "yaw", "altitude", "x", "y")
#: Length of the reference vector: four derivatives (0..3) per channel.
N_REF = 4 * len(REF_CHANNELS)
N_REF_COLS = 8
REF_CONSTANT, REF_SMOOTH_STEP, REF_SINUSOID, REF_STEP, REF_MIN_JERK = 0, 1, 2, 3, 4
#: Head and tail rows of one polynomial segment of a waypoint trajectory (module docstring).
REF_POLY, REF_POLY_TAIL = 5, 6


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
