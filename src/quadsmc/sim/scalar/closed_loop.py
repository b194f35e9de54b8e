"""The compiled closed loop: dy/dt of [plant | controller | position loop] at one instant
(`closed_loop_rhs`), through the ideal paper plant or the realistic vehicle's sensors,
actuators and dynamics (`_general_rhs`), with the values passed between those stages
declared once (`STAGE`); `rhs_single`, its allocating form for scipy's solvers."""

from __future__ import annotations

import math

import numpy as np

from quadsmc.controllers._dispatch import (
    MAX_CSTATE,
    MAX_DIAG,
    controller_derivative,
    controller_output,
)
from quadsmc.controllers.position import N_POSITION_STATE, PQ, position_loop
from quadsmc.core.jit import alloc_jit, jit
from quadsmc.core.layout import Layout
from quadsmc.inputs.disturbances import disturbance
from quadsmc.inputs.references import N_REF, reference
from quadsmc.vehicle.assembly import E, add_wind_drag, vehicle_rhs, view, wind_now
from quadsmc.vehicle.paper_model import P_G, attitude_trig, plant_rhs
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
#: derivatives, the wind velocity. Nothing here carries over from one evaluation to the next.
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
        ("wind_velocity", 3),
    ),
    module=__name__,
)


W = STAGE.offsets


N_GENERAL = STAGE.size


# the offsets' former names, for scripts written against 0.x
WK_CV, WK_CDV, WK_F, WK_W, WK_TV, WK_TDV, WK_CTRIG, WK_DPOS = W[:8]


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
    wind = gw[W.wind_velocity : W.wind_velocity + 3]
    ctrig = gw[W.measured_trig : W.measured_trig + 4]
    n_plant = int(pp[E.nplant])
    positioned = pp[PQ.enabled] != 0.0
    n_pos = N_POSITION_STATE if positioned else 0
    n_ctrl = y.shape[0] - n_plant - n_pos
    noisy = pp[E.noisy] != 0.0
    seed = int(pp[E.seed])
    view(y, pp, tv, trig)
    disturbance(t, tv, dtab, dist)
    wx = wy = wz = 0.0
    if pp[E.windy] != 0.0:
        wx, wy, wz = wind_now(t, pp)
        add_wind_drag(pp, tv, dist, wx, wy, wz)
    # the rotors' drag sees the same wind (`quadsmc.vehicle.aerodynamics`)
    wind[0] = wx
    wind[1] = wy
    wind[2] = wz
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
        vehicle_rhs(y, y[held : held + 4], dist, pp, trig, f, w, tv, tdv, wind, dy)
        for j in range(4):
            dy[held + j] = 0.0
    else:
        vehicle_rhs(y, u, dist, pp, trig, f, w, tv, tdv, wind, dy)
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
def between_samples_rhs(t, y, pp, dtab, trig, dist, gw, dy):
    """dy/dt of the closed loop between the samples of sampled control: the vehicle under
    its held input, the controller's and the position loop's states constant (their dy 0).
    The plant's part of `_general_rhs`, bit for bit, without the rest: between samples
    nothing the controller would compute (its noisy view, law, derivative, the position
    loop) reaches the plant, and `quadsmc.sim.scalar.integrate`'s ``_sample`` evaluates the
    whole loop at each sample itself. Leaves the rotor thrusts and speeds, the true view
    and its derivative and the wind in ``gw`` as `_general_rhs` does."""
    f = gw[W.rotor_thrust : W.rotor_thrust + 4]
    w = gw[W.rotor_speed : W.rotor_speed + 4]
    tv = gw[W.true_view : W.true_view + 12]
    tdv = gw[W.true_view_dot : W.true_view_dot + 12]
    wind = gw[W.wind_velocity : W.wind_velocity + 3]
    view(y, pp, tv, trig)
    disturbance(t, tv, dtab, dist)
    wx = wy = wz = 0.0
    if pp[E.windy] != 0.0:
        wx, wy, wz = wind_now(t, pp)
        add_wind_drag(pp, tv, dist, wx, wy, wz)
    wind[0] = wx
    wind[1] = wy
    wind[2] = wz
    held = int(pp[E.held])
    vehicle_rhs(y, y[held : held + 4], dist, pp, trig, f, w, tv, tdv, wind, dy)
    for j in range(4):
        dy[held + j] = 0.0
    for j in range(int(pp[E.nplant]), y.shape[0]):
        dy[j] = 0.0  # the controller's states, then the position loop's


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
