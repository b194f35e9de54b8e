"""What a saved sample shows besides its state: the closed loop re-evaluated at the saved
instants (`observe`: derivative, reference, disturbance, diagnostics, the vehicle's view,
the accelerometer) and the input-side signals (``M_*``: input, rotor thrusts and speeds)."""

from __future__ import annotations

import numpy as np

from quadsmc.core.jit import alloc_jit, jit
from quadsmc.sim.scalar.closed_loop import N_GENERAL, W, closed_loop_rhs
from quadsmc.vehicle.assembly import E
from quadsmc.vehicle.paper_model import P_INV_K, signed_rotor_speed, thrusts_of
from quadsmc.vehicle.sensors import N_ACCEL, S_ACCEL_ON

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
