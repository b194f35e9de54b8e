"""The scalar kernel's fixed-step RK4 (`integrate_one`, `integrate_batch` over the cores):
the saved states, the input the plant integrated over each saved interval, the
divergence check, and sampled control's discrete updates (`_sample`, its waiting input
declared in `SAMPLED`)."""

from __future__ import annotations

import math

import numba
import numpy as np

from quadsmc.controllers._dispatch import MAX_DIAG
from quadsmc.controllers.base import HOLD_FRESH, HOLD_READ, HOLD_STORE
from quadsmc.controllers.position import N_POSITION_STATE, PQ
from quadsmc.core.jit import jit
from quadsmc.core.layout import Layout
from quadsmc.inputs.references import N_REF
from quadsmc.sim.scalar.closed_loop import N_GENERAL, W, between_samples_rhs, closed_loop_rhs
from quadsmc.sim.status import STATUS_LIMIT, STATUS_NONFINITE, STATUS_OK
from quadsmc.vehicle.assembly import E
from quadsmc.vehicle.sensors import N_ACCEL

#: The discrete state of sampled control with a delay (`_sample`), besides the held input
#: (a state of y): the input computed at a sample and waiting for its delay, whether one is
#: waiting (0 or 1), and the step at which it is applied.
SAMPLED = Layout(
    "SampledControl",
    (("pending_input", 4), ("waiting", 1), ("due_step", 1)),
    module=__name__,
)


SD = SAMPLED.offsets


N_SAMPLED = SAMPLED.size


@jit
def _check(y, limits):
    """Index of the first state outside its limit (or not finite), -1 if none."""
    for j in range(y.shape[0]):
        if not (abs(y[j]) <= limits[j]):
            return j
    return -1


#: Entries the kernel averages over each saved interval (the input applied, then on the
#: realistic vehicle the rotor thrusts it produced): the first 8 of `N_MEANS`.
N_KERNEL_MEANS = 8


#: Work space of one run besides its states: ref, trig, u, dist, accel, cw, sbuf, diag,
#: gw (`STAGE`), the sampled control's discrete state (`SAMPLED`), and the interval's and
#: the step's sums of the averaged signals and their first values.
N_SCRATCH = (
    N_REF + 4 + 4 + 6 + N_ACCEL + 16 + 8 + MAX_DIAG + N_GENERAL + N_SAMPLED + 3 * N_KERNEL_MEANS
)


@jit
def _accumulate(acc, first, w, general, sampled, held_at, y, u, gw, start):
    """Add ``w`` times one stage's applied input (and, on the general path, the rotor
    thrusts it produced) to ``acc``, as differences from the interval's first stage values
    ``first`` (set when ``start``), so that an input held constant averages to itself
    exactly. On the ideal plant the thrusts are the mixer of the input and are derived
    from its average instead (`rotor_signals`)."""
    for j in range(4):
        # the actuators get the held input (a state) when the control is sampled
        v = y[held_at + j] if sampled else u[j]
        if start:
            first[j] = v
        acc[j] += w * (v - first[j])
    if general:
        for j in range(4):
            v = gw[W.rotor_thrust + j]
            if start:
                first[4 + j] = v
            acc[4 + j] += w * (v - first[4 + j])


@jit
def _write_means(means, row, acc, first, scale, n):
    for j in range(n):
        means[row, j] = first[j] + acc[j] * scale
        acc[j] = 0.0


@jit
def integrate_one(
    y0, cid, pp, cp, rtab, dtab, t0, dt, n_steps, save_every, held, limits, saved, means, info, work
):
    """Classical RK4 over ``n_steps`` of ``dt``; saves every ``save_every``-th state.

    ``means`` (rows as ``saved``, the first `N_KERNEL_MEANS` columns of `N_MEANS`) gets,
    at each saved row k, the average of the input the plant integrated over the saved
    interval that starts there, [t_k, t_(k+1)): each step's four stage inputs weighted
    (1, 2, 2, 1)/6 as RK4 weights them, averaged over the interval's steps (and on the
    realistic vehicle the rotor thrusts produced, likewise). A sample of the input at t_k alone
    would alias
    an input that switches from one step to the next. Rows without a complete interval
    (the last one; the one in which a run fails, which gets the steps before the failure)
    are averaged over the steps they have; a row with none is left as it is.

    ``info`` returns (status, failing state index, failing time, steps taken). ``work`` is
    scratch of at least ``6 * len(y0) + N_SCRATCH`` floats (this function cannot allocate).
    """
    ny = y0.shape[0]
    y = work[0:ny]
    ytmp = work[ny : 2 * ny]
    k1 = work[2 * ny : 3 * ny]
    k2 = work[3 * ny : 4 * ny]
    k3 = work[4 * ny : 5 * ny]
    k4 = work[5 * ny : 6 * ny]
    o = 6 * ny
    ref = work[o : o + N_REF]
    o += N_REF
    trig = work[o : o + 4]
    u = work[o + 4 : o + 8]
    dist = work[o + 8 : o + 14]
    o += 14
    accel = work[o : o + N_ACCEL]
    o += N_ACCEL
    cw = work[o : o + 16]
    sbuf = work[o + 16 : o + 24]
    diag = work[o + 24 : o + 24 + MAX_DIAG]
    o += 24 + MAX_DIAG
    gw = work[o : o + N_GENERAL]
    o += N_GENERAL
    sd = work[o : o + N_SAMPLED]
    o += N_SAMPLED
    acc = work[o : o + N_KERNEL_MEANS]
    sacc = work[o + N_KERNEL_MEANS : o + 2 * N_KERNEL_MEANS]
    first = work[o + 2 * N_KERNEL_MEANS : o + 3 * N_KERNEL_MEANS]
    for j in range(8):
        sbuf[j] = 0.0  # a held sign is always written before it is read; zero it anyway
    for j in range(N_KERNEL_MEANS):
        acc[j] = 0.0
        sacc[j] = 0.0
        first[j] = 0.0
    for j in range(N_ACCEL):
        accel[j] = 0.0
    sd[SD.waiting] = 0.0
    every = int(pp[E.ctrl_every])
    delay = int(pp[E.delay])
    general = pp[E.ideal] != 1.0
    n_avg = N_KERNEL_MEANS if general else 4  # the ideal plant's thrusts: rotor_signals
    sampled = every > 0
    held_at = int(pp[E.held])
    # between samples only the vehicle moves: the stages skip the controller (its noisy
    # view, law and derivative), which `_sample` evaluates at each sample
    plant_only = sampled and general
    for j in range(ny):
        y[j] = y0[j]
    # A sample's discrete update happens at its instant, before that instant is saved, so
    # the saved record shows the input held from then on.
    if every > 0:
        _sample(
            0,
            t0,
            y,
            cid,
            pp,
            cp,
            rtab,
            dtab,
            ref,
            trig,
            u,
            dist,
            accel,
            cw,
            sbuf,
            diag,
            gw,
            sd,
            k1,
            every,
            delay,
            dt,
        )
    for j in range(ny):
        saved[0, j] = y[j]
    info[0] = STATUS_OK
    info[1] = -1.0
    info[2] = np.nan
    info[3] = 0.0
    h1 = HOLD_STORE if held else HOLD_FRESH
    h2 = HOLD_READ if held else HOLD_FRESH
    half = 0.5 * dt
    count = 0  # steps summed in acc
    for n in range(n_steps):
        t = t0 + n * dt
        _stage_rhs(
            plant_only,
            t,
            t,
            y,
            cid,
            pp,
            cp,
            rtab,
            dtab,
            h1,
            ref,
            trig,
            u,
            dist,
            accel,
            cw,
            sbuf,
            diag,
            gw,
            k1,
        )
        _accumulate(sacc, first, 1.0, general, sampled, held_at, y, u, gw, count == 0)
        for j in range(ny):
            ytmp[j] = y[j] + half * k1[j]
        _stage_rhs(
            plant_only,
            t + half,
            t,
            ytmp,
            cid,
            pp,
            cp,
            rtab,
            dtab,
            h2,
            ref,
            trig,
            u,
            dist,
            accel,
            cw,
            sbuf,
            diag,
            gw,
            k2,
        )
        _accumulate(sacc, first, 2.0, general, sampled, held_at, ytmp, u, gw, False)
        for j in range(ny):
            ytmp[j] = y[j] + half * k2[j]
        _stage_rhs(
            plant_only,
            t + half,
            t,
            ytmp,
            cid,
            pp,
            cp,
            rtab,
            dtab,
            h2,
            ref,
            trig,
            u,
            dist,
            accel,
            cw,
            sbuf,
            diag,
            gw,
            k3,
        )
        _accumulate(sacc, first, 2.0, general, sampled, held_at, ytmp, u, gw, False)
        for j in range(ny):
            ytmp[j] = y[j] + dt * k3[j]
        _stage_rhs(
            plant_only,
            t + dt,
            t,
            ytmp,
            cid,
            pp,
            cp,
            rtab,
            dtab,
            h2,
            ref,
            trig,
            u,
            dist,
            accel,
            cw,
            sbuf,
            diag,
            gw,
            k4,
        )
        _accumulate(sacc, first, 1.0, general, sampled, held_at, ytmp, u, gw, False)
        for j in range(ny):
            y[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if every > 0:
            _sample(
                n + 1,
                t + dt,
                y,
                cid,
                pp,
                cp,
                rtab,
                dtab,
                ref,
                trig,
                u,
                dist,
                accel,
                cw,
                sbuf,
                diag,
                gw,
                sd,
                k1,
                every,
                delay,
                dt,
            )
        bad = _check(y, limits)
        if bad >= 0:
            info[0] = STATUS_NONFINITE if not math.isfinite(y[bad]) else STATUS_LIMIT
            info[1] = bad
            info[2] = t + dt
            info[3] = n + 1
            if count > 0:  # the failing step's inputs are left out (they may be inf)
                _write_means(means, n // save_every, acc, first, 1.0 / (6.0 * count), n_avg)
            return
        for j in range(n_avg):
            acc[j] += sacc[j]
            sacc[j] = 0.0
        count += 1
        if (n + 1) % save_every == 0:
            row = (n + 1) // save_every
            _write_means(means, row - 1, acc, first, 1.0 / (6.0 * count), n_avg)
            count = 0
            for j in range(ny):
                saved[row, j] = y[j]
    if count > 0:
        _write_means(means, n_steps // save_every, acc, first, 1.0 / (6.0 * count), n_avg)
    info[3] = n_steps


@jit
def _stage_rhs(
    plant_only, t, ts, y, cid, pp, cp, rtab, dtab, hold, ref, trig, u, dist, accel, cw, sbuf,
    diag, gw, dy,
):  # fmt: skip
    """One RK4 stage's dy/dt: `closed_loop_rhs`, or between the samples of sampled control
    (``plant_only``) `between_samples_rhs`, the same dy (the controller's states and the
    held input constant) for a fraction of the cost (docs/performance.md)."""
    if plant_only:
        between_samples_rhs(t, y, pp, dtab, trig, dist, gw, dy)
    else:
        closed_loop_rhs(
            t, ts, y, cid, pp, cp, rtab, dtab, hold, ref, trig, u, dist, accel, cw, sbuf, diag,
            gw, dy,
        )  # fmt: skip


@jit
def _sample(
    n,
    t,
    y,
    cid,
    pp,
    cp,
    rtab,
    dtab,
    ref,
    trig,
    u,
    dist,
    accel,
    cw,
    sbuf,
    diag,
    gw,
    sd,
    scratch,
    every,
    delay,
    dt,
):
    """Sampled control at step n (see `quadsmc.vehicle.Control`): apply an input
    whose delay has elapsed; at a sample, read the sensors, evaluate the control law, take
    one forward-Euler step of the controller's states over the sample period, and hold the
    new input (now, or after the delay). These are discrete updates of discrete states (the
    held input in y, the waiting one in ``sd``, `SAMPLED`); the RK4 steps between samples
    leave them unchanged."""
    held = int(pp[E.held])
    n_plant = int(pp[E.nplant])
    if sd[SD.waiting] != 0.0 and n >= sd[SD.due_step]:
        for j in range(4):
            y[held + j] = sd[SD.pending_input + j]
        sd[SD.waiting] = 0.0
    if n % every != 0:
        return
    closed_loop_rhs(
        t,
        t,
        y,
        cid,
        pp,
        cp,
        rtab,
        dtab,
        HOLD_FRESH,
        ref,
        trig,
        u,
        dist,
        accel,
        cw,
        sbuf,
        diag,
        gw,
        scratch,
    )
    period = every * dt
    n_pos = N_POSITION_STATE if pp[PQ.enabled] != 0.0 else 0
    n_ctrl = y.shape[0] - n_plant - n_pos
    for j in range(n_ctrl):
        y[n_plant + j] += period * gw[W.controller_view_dot + 12 + j]
    for j in range(n_pos):
        y[n_plant + n_ctrl + j] += period * gw[W.position_filter_dot + j]
    if delay == 0 or n == 0:
        for j in range(4):
            y[held + j] = u[j]
    else:
        for j in range(4):
            sd[SD.pending_input + j] = u[j]
        sd[SD.waiting] = 1.0
        sd[SD.due_step] = float(n + delay)


@numba.njit(cache=True, parallel=True, error_model="numpy")
def integrate_batch(
    y0, cid, pp, cp, rtab, dtab, t0, dt, n_steps, save_every, held, limits, saved, means, info
):
    """`integrate_one` for every run of the batch, runs spread over the cores."""
    work = np.zeros((y0.shape[0], 6 * y0.shape[1] + N_SCRATCH))
    for r in numba.prange(y0.shape[0]):
        integrate_one(
            y0[r],
            cid,
            pp[r],
            cp[r],
            rtab[r],
            dtab[r],
            t0,
            dt,
            n_steps,
            save_every,
            held,
            limits,
            saved[r],
            means[r],
            info[r],
            work[r],
        )
