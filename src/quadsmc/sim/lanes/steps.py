"""What each step does around the lane loop, in scalar code: the time inputs (reference,
time-only disturbances, their tables), the RK4 update and the interval means, the start,
the divergence check, the record and the saved states."""

from __future__ import annotations

import math

import numpy as np

from quadsmc.core.jit import jit
from quadsmc.inputs.disturbances import DIST_PULSE, DIST_RATE_SINE, DIST_SINUSOID, DR
from quadsmc.inputs.references import reference
from quadsmc.sim.lanes.rows import (
    LP_TMAX,
    LP_TMIN,
    LS_U,
    N_REC,
    N_ROWS,
    NY,
    R_A,
    R_C,
    R_DT,
    R_K,
    R_LIM,
    R_LIVE,
    R_REF,
    R_RS,
    R_SIG,
    R_UB,
    R_UM,
    R_Y,
    REC_BUF,
    REC_SIGMA,
    REC_U,
    REC_Y,
    L,
)
from quadsmc.sim.status import STATUS_LIMIT, STATUS_NONFINITE, STATUS_OK


# ---- scalar per-lane pieces (time only) -----------------------------------------------
@jit
def _time_inputs(W, t, rtab, dtab, r0, n_runs, rshared, dshared, tmp):
    """Reference and time-only disturbance rows of every lane at time t: exactly the
    scalar kernel's values (the same functions, the same order of summation).

    ``rshared``: every run has the same reference table (evaluated once per block);
    ``dshared``: the disturbance tables differ only in their amplitudes (each term's time
    factor is evaluated once per block)."""
    last = n_runs - 1
    if rshared:
        reference(t, rtab[r0], tmp)  # read from tmp by the caller
    else:
        for b in range(L):
            reference(t, rtab[min(r0 + b, last)], tmp)
            for k in range(16):
                W[(R_REF + k) * L + b] = tmp[k]
    for k in range(12 * L):
        W[R_DT * L + k] = 0.0  # R_DT and R_RS
    if dshared:
        tab = dtab[r0]
        for row in range(tab.shape[0]):
            f = _time_factor(tab[row], t)
            if f != 0.0:  # (x 1.0 is exact: the scalar kernel's sums, term by term)
                ch = int(tab[row, DR.channel])
                o = ((R_RS if int(tab[row, DR.kind]) == DIST_RATE_SINE else R_DT) + ch) * L
                for b in range(L):
                    W[o + b] += dtab[min(r0 + b, last), row, DR.amplitude] * f
        return
    for b in range(L):
        tab = dtab[min(r0 + b, last)]
        for row in range(tab.shape[0]):
            f = _time_factor(tab[row], t)
            if f != 0.0:
                ch = int(tab[row, DR.channel])
                o = ((R_RS if int(tab[row, DR.kind]) == DIST_RATE_SINE else R_DT) + ch) * L
                W[o + b] += tab[row, DR.amplitude] * f


@jit
def _time_factor(term, t):
    """What multiplies a disturbance term's amplitude at time t (one row of the table,
    `quadsmc.inputs.disturbances.disturbance`): its sine for a sinusoid, 1 while a step, rate_sine
    (whose sin(rate) the lane loop applies) or pulse is on, 0 outside its window."""
    t0 = term[DR.t_start]
    if t < t0 or t >= term[DR.t_end]:
        return 0.0
    kind = int(term[DR.kind])
    if kind == DIST_SINUSOID:
        return math.sin(term[DR.angular_frequency] * t + term[DR.phase])
    if kind == DIST_PULSE and not (t - t0) % term[DR.period] < term[DR.width]:
        return 0.0
    return 1.0


@jit
def _weigh(W, b, j, v, st):
    """Add stage st's value v of input j to the step's RK4-weighted sum (row R_UB + j,
    which `_interval` empties): weight 1 at the first and last stage, 2 at the middle two
    (one unconditional store, as `_put`)."""
    o = (R_UB + j) * L + b
    W[o] = W[o] + (2.0 if st == 1 or st == 2 else 1.0) * v


@jit
def _interval(W, n):
    """Add the step's input sums (R_UB, then emptied for the next step) to the saved
    interval's (R_UM), which the step that starts an interval (``n`` = its steps so far,
    0) replaces."""
    for k in range(4 * L):
        W[R_UM * L + k] = (0.0 if n == 0 else W[R_UM * L + k]) + W[R_UB * L + k]
        W[R_UB * L + k] = 0.0


@jit
def _save_means(W, r0, row, scale, means):
    """Each live lane's average input over the interval that starts at saved ``row``."""
    for b in range(L):
        if W[R_LIVE * L + b] != 0.0:
            for j in range(4):
                means[r0 + b, row, j] = W[(R_UM + j) * L + b] * scale


@jit
def _put(W, b, j, k, st, dt6):
    """Row j's stage derivative k: kept for the next stage's input and added to the RK4
    sum k1 + 2 k2 + 2 k3 + k4 (row R_A + j, which `_update` empties). Both stores are
    unconditional and the weight a loop-invariant select, so the stage number may be a
    run-time value: a store that depends on the stage (k1 replacing the sum, the last
    stage leaving it) is one that LLVM predicates on it, and it vectorised those as masked
    stores (vmaskmovpd, slow on AMD's cores: measured 17 % of the lane kernel's time on a
    Zen AVX2 machine, 2026-12-18)."""
    ok = (R_K + j) * L + b
    oa = (R_A + j) * L + b
    W[ok] = k
    W[oa] = W[oa] + (2.0 if st == 1 or st == 2 else 1.0) * k


@jit
def _time_table(tab, rtab, dtab, t0, dt, n0, n1, tmp):
    """The time inputs of steps n0 .. n1 - 1 shared by every run: at each step's three
    stage times (t, t + dt/2, t + dt, computed as the block computes them), the 16
    reference values, then each disturbance row's time factor (its sine, or 1 while a
    step, rate_sine or pulse is on, 0 while off), as `_time_inputs` would multiply them by
    each run's amplitude."""
    half = 0.5 * dt
    for n in range(n0, n1):
        t = t0 + n * dt
        for k in range(3):
            tk = t if k == 0 else (t + half if k == 1 else t + dt)
            reference(tk, rtab, tmp)
            row_out = tab[n - n0, k]
            for j in range(16):
                row_out[j] = tmp[j]
            for row in range(dtab.shape[0]):
                row_out[16 + row] = _time_factor(dtab[row], tk)


@jit
def _table_inputs(W, tab, i, k, damp, dofs, r0):
    """The disturbance rows of every lane from `_time_table`'s factors (step i of the
    table, stage time k), each lane's amplitudes ``damp[row, run]`` and each term's row
    of W ``dofs[row]``: `_time_inputs`' sums, term by term in the same order."""
    for j in range(12 * L):
        W[R_DT * L + j] = 0.0  # R_DT and R_RS
    for row in range(damp.shape[0]):
        f = tab[i, k, 16 + row]
        if f != 0.0:
            o = dofs[row]
            for b in range(L):
                W[o + b] += damp[row, r0 + b] * f


@jit
def _update(W, na, ny, dt6):
    """y += dt/6 (k1 + 2 k2 + 2 k3 + k4) (the sum `_put` adds up, emptied here for the next
    step) for the first na states of every lane, and how
    many of its first ny states (NY, or a baseline's fewer) are then outside their limits
    or not finite (one vectorised pass; which lane and state only when there are any)."""
    nb = 0
    for k in range(na * L):
        y = W[R_Y * L + k] + dt6 * W[R_A * L + k]
        W[R_Y * L + k] = y
        W[R_A * L + k] = 0.0
        nb += 0 if abs(y) <= W[R_LIM * L + k] else 1
    for k in range(na * L, ny * L):
        nb += 0 if abs(W[R_Y * L + k]) <= W[R_LIM * L + k] else 1
    return nb


@jit
def _ref16(tmp):
    """The 16 reference values of roll, pitch, yaw and altitude in ``tmp`` as a tuple."""
    return (
        tmp[0],
        tmp[1],
        tmp[2],
        tmp[3],
        tmp[4],
        tmp[5],
        tmp[6],
        tmp[7],
        tmp[8],
        tmp[9],
        tmp[10],
        tmp[11],
        tmp[12],
        tmp[13],
        tmp[14],
        tmp[15],
    )


@jit
def _start(W, b, r, saved, info):
    info[r, 0] = STATUS_OK
    info[r, 1] = -1.0
    info[r, 2] = np.nan
    info[r, 3] = 0.0
    for j in range(saved.shape[2]):  # NY, or a baseline's fewer states (the rest unused)
        saved[r, 0, j] = W[(R_Y + j) * L + b]


@jit
def _diverged(W, r0, n, t, info, n_live, row, scale, means):
    """Report the live lanes whose state left its limits after step n (ending at t), as
    `quadsmc.sim.scalar.integrate_one` does, with their average input over the saved interval
    ``row`` before this step (``scale`` 0: none; not written when ``means`` is empty);
    every lane that left them (reported now, earlier, or padding) becomes a copy of a live
    lane, so the block's next steps stay finite and the fast check stays clean. Returns
    the number of live lanes."""
    for b in range(L):
        for j in range(NY):
            v = W[(R_Y + j) * L + b]
            if not (abs(v) <= W[(R_LIM + j) * L + b]):
                if W[R_LIVE * L + b] != 0.0:
                    r = r0 + b
                    info[r, 0] = STATUS_NONFINITE if not np.isfinite(v) else STATUS_LIMIT
                    info[r, 1] = j
                    info[r, 2] = t
                    info[r, 3] = n + 1
                    if scale > 0.0 and means.shape[1] > row:
                        for c in range(4):
                            means[r, row, c] = W[(R_UM + c) * L + b] * scale
                    W[R_LIVE * L + b] = 0.0
                    n_live -= 1
                W[R_LIVE * L + b] = -1.0  # to be replaced
                break
    src = -1
    for b in range(L):
        if W[R_LIVE * L + b] == 1.0:
            src = b
            break
    if src < 0:
        return 0
    for b in range(L):
        if W[R_LIVE * L + b] == -1.0:
            # (its input sums too: a later record of this lane is never read)
            for k in range(N_ROWS):
                W[k * L + b] = W[k * L + src]
            W[R_LIVE * L + b] = 0.0
    return n_live


@jit
def _record(W, row, buf):
    """The sample's outputs and sigma of every lane, after the step's first stage (its
    derivative is f(t_n, y_n)), and the input applied at that instant (replaced by the
    interval's average by `_record_input`, where the sample has an interval), into the
    block's buffer; lanes that are not live are recorded too (never read)."""
    out = buf[row % REC_BUF]
    c = R_C * L
    for j in range(4 * L):
        out[REC_Y * L + j] = W[R_Y * L + j]
        out[REC_U * L + j] = W[(R_Y + LS_U) * L + j]
        out[REC_SIGMA * L + j] = W[R_SIG * L + j]
    for b in range(L):
        out[(REC_U + 3) * L + b] = min(
            max(W[(R_Y + LS_U + 3) * L + b], W[c + LP_TMIN * L + b]), W[c + LP_TMAX * L + b]
        )


@jit
def _record_input(W, rec, row, scale, buf):
    """Saved ``row``'s input averaged over its interval (the interval's sums R_UM times
    ``scale``) into the block's buffer, which goes to the record once full."""
    out = buf[row % REC_BUF]
    for j in range(4 * L):
        out[REC_U * L + j] = W[R_UM * L + j] * scale
    if row % REC_BUF == REC_BUF - 1:
        _flush(rec, row + 1, buf)


@jit
def _flush(rec, end, buf):
    """Write the buffered samples before ``end`` (those since the last full buffer)."""
    start = ((end - 1) // REC_BUF) * REC_BUF
    for j in range(N_REC * L):
        for k in range(start, end):
            rec[j, k] = buf[k - start, j]


@jit
def _save(W, r0, row, saved):
    for b in range(L):
        if W[R_LIVE * L + b] != 0.0:
            r = r0 + b
            for j in range(saved.shape[2]):
                saved[r, row, j] = W[(R_Y + j) * L + b]
