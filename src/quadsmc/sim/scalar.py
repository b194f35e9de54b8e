"""The compiled closed loop and its fixed-step RK4 integrator over a batch of runs.

Closed-loop state y = [plant x (12), controller z (n_z)]. A single run is a batch of one:
every entry point takes arrays with a leading run axis. Parameters arrive packed into flat
float arrays (one row per run) so no Python object enters the hot loop.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from quadsmc.controllers._dispatch import (
    MAX_CSTATE,
    MAX_DIAG,
    controller_derivative,
    controller_output,
)
from quadsmc.controllers.base import HOLD_FRESH, HOLD_READ, HOLD_STORE
from quadsmc.controllers.position import N_POSITION_STATE, PQ, position_loop
from quadsmc.core.jit import alloc_jit, jit
from quadsmc.core.layout import Layout
from quadsmc.inputs.disturbances import disturbance
from quadsmc.inputs.references import N_REF, reference
from quadsmc.sim.status import STATUS_LIMIT, STATUS_NONFINITE, STATUS_OK
from quadsmc.vehicle.assembly import E, add_wind, vehicle_rhs, view
from quadsmc.vehicle.paper_model import (
    P_G,
    P_INV_K,
    attitude_trig,
    plant_rhs,
    signed_rotor_speed,
    thrusts_of,
)
from quadsmc.vehicle.sensors import (
    N_ACCEL,
    S_ACCEL_ON,
    accelerometer,
    corrupt_accelerations,
    corrupt_view,
)

N_X = 12


#: Length of the controller's view: the 12-entry plant view, then the controller states.
N_VIEW = 12 + MAX_CSTATE

#: The values one right-hand-side evaluation of the general (non-ideal) plant path passes
#: between its stages (sensors -> controller -> actuators -> dynamics) and leaves for the
#: integrator and `observe` to read: the controller's (measured) view and its derivative
#: (the controller's state derivative from entry 12 on), the rotor thrusts and speeds, the
#: true view and its derivative, the measured attitude's trig, the position loop's filter
#: derivatives. Nothing here carries over from one evaluation to the next.
STAGE = Layout(
    "StageWork",
    (
        ("controller_view", N_VIEW),
        ("controller_view_dot", N_VIEW),
        ("rotor_thrust", 4),
        ("rotor_speed", 4),
        ("true_view", 12),
        ("true_view_dot", 12),
        ("measured_trig", 4),
        ("position_filter_dot", N_POSITION_STATE),
    ),
    module=__name__,
)
W = STAGE.offsets
N_GENERAL = STAGE.size
# the offsets' former names, for scripts written against 0.x
WK_CV, WK_CDV, WK_F, WK_W, WK_TV, WK_TDV, WK_CTRIG, WK_DPOS = W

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
def closed_loop_rhs(
    t, ts, y, cid, pp, cp, rtab, dtab, hold, ref, trig, u, dist, accel, cw, sbuf, diag, gw, dy
):
    """dy/dt of the closed loop at time t; ``ts`` is the instant of the sensors' sample
    (the step's start: every RK4 stage of a step sees the same noise). Leaves the
    reference, attitude trig, commanded input, disturbance, accelerometer reading and
    controller diagnostics in the work arrays ``ref`` (16), ``trig`` (4), ``u`` (4),
    ``dist`` (6), ``accel`` (N_ACCEL, written only where an accelerometer is modelled),
    ``diag``, and the general path's stage values in ``gw`` (`STAGE`); ``cw`` (16) and
    ``sbuf`` (8) are the controller's scratch and held signs. ``hold`` selects how sgn()
    is evaluated (`quadsmc.controllers.base.HOLD_FRESH` and its siblings).

    With the paper's ideal plant the controller reads the closed-loop state itself (its
    states start at y[12]); otherwise (rigid body, real rotors) the general path of
    `_general_rhs` builds the controller's view in ``gw``."""
    reference(t, rtab, ref)
    if pp[E.ideal] != 1.0:
        _general_rhs(
            t, ts, y, cid, pp, cp, dtab, hold, ref, trig, u, dist, accel, cw, sbuf, diag, gw, dy
        )
        return
    attitude_trig(y, trig)
    controller_output(cid, t, y, ref, trig, cp, u, hold, sbuf)
    disturbance(t, y, dtab, dist)
    plant_rhs(y, u, dist, pp, trig, dy)
    # The controller sees the plant's true channel accelerations dy[6:10] at this instant.
    controller_derivative(cid, t, y, ref, trig, cp, dy, accel, cw, hold, sbuf, diag)


@jit
def _general_rhs(
    t, ts, y, cid, pp, cp, dtab, hold, ref, trig, u, dist, accel, cw, sbuf, diag, gw, dy
):
    """The closed loop through the vehicle's sensors, actuators and dynamics. The controller
    sees ``cv`` = [12-entry measured view of the plant | its own states] and writes its
    derivative into ``cdv``, whose entries 6..9 hold the measured channel accelerations,
    and reads the accelerometer's ``accel`` (when modelled); disturbances and the plant see
    the true view ``tv``. Sensors sample at ``ts``."""
    cv = gw[W.controller_view : W.controller_view + N_VIEW]
    cdv = gw[W.controller_view_dot : W.controller_view_dot + N_VIEW]
    f = gw[W.rotor_thrust : W.rotor_thrust + 4]
    w = gw[W.rotor_speed : W.rotor_speed + 4]
    tv = gw[W.true_view : W.true_view + 12]
    tdv = gw[W.true_view_dot : W.true_view_dot + 12]
    ctrig = gw[W.measured_trig : W.measured_trig + 4]
    n_plant = int(pp[E.nplant])
    positioned = pp[PQ.enabled] != 0.0
    n_pos = N_POSITION_STATE if positioned else 0
    n_ctrl = y.shape[0] - n_plant - n_pos
    noisy = pp[E.noisy] != 0.0
    seed = int(pp[E.seed])
    view(y, pp, tv, trig)
    disturbance(t, tv, dtab, dist)
    if pp[E.windy] != 0.0:
        add_wind(t, pp, tv, dist)
    for j in range(12):
        cv[j] = tv[j]
    for j in range(4):
        ctrig[j] = trig[j]
    if noisy:
        # noise of the step's sample: every RK4 stage of a step sees the same one
        corrupt_view(ts, pp[E.t0], pp, E.sensors, seed, cv)
        ctrig[0] = math.sin(cv[0])
        ctrig[1] = math.cos(cv[0])
        ctrig[2] = math.sin(cv[1])
        ctrig[3] = math.cos(cv[1])
    for j in range(n_ctrl):
        cv[12 + j] = y[n_plant + j]
    sampled = pp[E.ctrl_every] > 0.0
    if positioned:
        # the outer loop's filter states sit after the controller's
        po = n_plant + n_ctrl
        dpos = gw[W.position_filter_dot : W.position_filter_dot + N_POSITION_STATE]
        position_loop(cv, ref, y, po, pp, PQ.enabled, pp[P_G], pp[E.kind] != 0.0, dpos)
        for j in range(N_POSITION_STATE):
            dy[po + j] = 0.0 if sampled else dpos[j]
    controller_output(cid, t, cv, ref, ctrig, cp, u, hold, sbuf)
    if sampled:
        # The plant gets the held input (a state); the output u is what the controller
        # would command now, used only at a sample (see _integrate_sampled).
        held = int(pp[E.held])
        vehicle_rhs(y, y[held : held + 4], dist, pp, trig, f, w, tv, tdv, dy)
        for j in range(4):
            dy[held + j] = 0.0
    else:
        vehicle_rhs(y, u, dist, pp, trig, f, w, tv, tdv, dy)
    for j in range(12):
        cdv[j] = tdv[j]
    if noisy:
        corrupt_accelerations(ts, pp[E.t0], pp, E.sensors, seed, cdv)
    if pp[E.sensors + S_ACCEL_ON] != 0.0:
        accelerometer(ts, pp[E.t0], pp, E.sensors, seed, tv, tdv, pp[P_G], accel, 0)
    controller_derivative(cid, t, cv, ref, ctrig, cp, cdv, accel, cw, hold, sbuf, diag)
    for j in range(n_ctrl):
        dy[n_plant + j] = 0.0 if sampled else cdv[12 + j]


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
        closed_loop_rhs(
            t, t, y, cid, pp, cp, rtab, dtab, h1, ref, trig, u, dist, accel, cw, sbuf, diag, gw, k1
        )
        _accumulate(sacc, first, 1.0, general, sampled, held_at, y, u, gw, count == 0)
        for j in range(ny):
            ytmp[j] = y[j] + half * k1[j]
        closed_loop_rhs(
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
        closed_loop_rhs(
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
        closed_loop_rhs(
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
            info[0] = STATUS_NONFINITE if not np.isfinite(y[bad]) else STATUS_LIMIT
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


#: Columns of the input-side record (`integrate_one`'s ``means``, completed by `observe`):
#: the input applied (4: the generalised input the plant, or on the realistic vehicle the
#: actuators, received) and the rotor thrusts (4, N), each averaged over the interval it
#: stands for, then the rotor speeds (4, rad/s) at the sample (on the realistic vehicle
#: the rotors' own; on the paper's plant those that produce the recorded thrusts).
M_INPUT, M_THRUST, M_SPEED = 0, 4, 8
N_MEANS = 12


@jit
def _stage_signals(general, sampled, held_at, y, u, gw, out):
    """The input-side signals of one right-hand-side evaluation (``closed_loop_rhs`` just
    ran on ``y``), in the layout of `N_MEANS`."""
    for j in range(4):
        out[M_INPUT + j] = y[held_at + j] if sampled else u[j]
        out[M_THRUST + j] = gw[W.rotor_thrust + j] if general else 0.0
        out[M_SPEED + j] = gw[W.rotor_speed + j] if general else 0.0


@jit
def rotor_signals(means, pp):
    """On the paper's ideal plant the rotors are the mixer of the input (eq. 10): each
    row's rotor thrusts are those of its averaged input (so they are the average of the
    stage thrusts too, the mixer being linear) and its rotor speeds those that produce
    them (signed, as `quadsmc.vehicle.paper_model.signed_rotor_speed`)."""
    for n in range(means.shape[0]):
        f1, f2, f3, f4 = thrusts_of(
            means[n, M_INPUT],
            means[n, M_INPUT + 1],
            means[n, M_INPUT + 2],
            means[n, M_INPUT + 3],
            pp,
            0,
        )
        means[n, M_THRUST] = f1
        means[n, M_THRUST + 1] = f2
        means[n, M_THRUST + 2] = f3
        means[n, M_THRUST + 3] = f4
        for j in range(4):
            means[n, M_SPEED + j] = signed_rotor_speed(means[n, M_THRUST + j], pp[P_INV_K])


@alloc_jit
def observe(ts, ys, cid, pp, cp, rtab, dtab, dys, refs, dists, diags, views, dviews, accels, means):
    """Re-evaluate the closed loop at saved points (t_n, y_n): derivative, reference,
    disturbance and controller diagnostics at that instant (sgn evaluated there, as the
    first RK4 stage of the step from y_n evaluates it, held or not), the plant's 12-entry
    view with its derivative and the accelerometer's reading (left as it is when there is
    no accelerometer).

    Rows of ``means`` whose input the kernel left NaN (`integrate_one` averages every saved
    interval; the last sample has none after it, and scipy's results have no kernel
    averages) get the input-side signals at the instant; the rotor speed columns get them
    for every row."""
    trig = np.zeros(4)
    u = np.zeros(4)
    cw = np.zeros(16)
    sbuf = np.zeros(8)
    gw = np.zeros(N_GENERAL)
    accel = np.zeros(N_ACCEL)
    sig = np.zeros(N_MEANS)
    general = pp[E.ideal] != 1.0
    sampled = pp[E.ctrl_every] > 0.0
    held_at = int(pp[E.held])
    for n in range(ts.shape[0]):
        if not np.isfinite(ys[n, 0]):
            continue
        closed_loop_rhs(
            ts[n],
            ts[n],
            ys[n],
            cid,
            pp,
            cp,
            rtab,
            dtab,
            0,
            refs[n],
            trig,
            u,
            dists[n],
            accel,
            cw,
            sbuf,
            diags[n],
            gw,
            dys[n],
        )
        if general:
            for j in range(12):
                views[n, j] = gw[W.true_view + j]
                dviews[n, j] = gw[W.true_view_dot + j]
            if pp[E.sensors + S_ACCEL_ON] != 0.0:
                for j in range(N_ACCEL):
                    accels[n, j] = accel[j]
        else:
            for j in range(12):
                views[n, j] = ys[n, j]
                dviews[n, j] = dys[n, j]
        _stage_signals(general, sampled, held_at, ys[n], u, gw, sig)
        kept = np.isfinite(means[n, M_INPUT])
        for j in range(N_MEANS):
            if j >= M_SPEED or not kept:
                means[n, j] = sig[j]


@alloc_jit
def rhs_single(t, y, cid, pp, cp, rtab, dtab):
    """Allocating dy/dt for scipy's integrators (the same closed loop, sgn per call)."""
    dy = np.empty(y.shape[0])
    gw = np.zeros(N_GENERAL)
    closed_loop_rhs(
        t,
        t,
        y,
        cid,
        pp,
        cp,
        rtab,
        dtab,
        0,
        np.zeros(N_REF),
        np.zeros(4),
        np.zeros(4),
        np.zeros(6),
        np.zeros(N_ACCEL),
        np.zeros(16),
        np.zeros(8),
        np.zeros(MAX_DIAG),
        gw,
        dy,
    )
    return dy
