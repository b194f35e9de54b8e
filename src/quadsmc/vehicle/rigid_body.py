"""A full 6-DOF Newton-Euler quadrotor: the plant that replaces the paper's model of eqs.
(16)-(20) when ``[dynamics] model = "rigid_body"``; the controllers keep their design model.

State (13): world position (x_w, y_w, z_w) m, world velocity m/s, unit quaternion
(q_w, q_x, q_y, q_z) of the body-to-world rotation R, body rates (p, q, r) rad/s. World z
points up; gravity is -g z_w. Rotor i at r_i in the body frame pushes f_i along body z,
with the layout that gives the paper's mixer of eq. (10): rotor 1 at (0, -l, 0), 2 at
(-l, 0, 0), 3 at (0, l, 0), 4 at (l, 0, 0), so tau_x = l (f3 - f1), tau_y = l (f2 - f4),
and reaction torques tau_z = c (f1 - f2 + f3 - f4).

Newton-Euler equations::

    p' = v
    v' = R e_z T / m - g e_z - (D / m) v + a_dist          (D: linear drag, N s/m per axis)
    q' = 1/2 q (x) (0, w)
    I w' = tau - w x (I w) - w x (0, 0, J_p Omega) + I alpha_dist

with Omega = w2 + w4 - w1 - w3 the residual rotor speed of eq. (18), so the gyroscopic
torque is (-J_p q Omega, J_p p Omega, 0): the paper's terms of eq. (18) (erratum E3).

**The Euler-form view.** Controllers, references, disturbances and metrics see the
12-entry state of the paper's model (`quadsmc.vehicle.paper_model.STATE_NAMES`): Z-Y-X Euler angles
(roll phi about body x, pitch theta, yaw psi) of R, the altitude z_w, and the horizontal
position in the paper's axes, which point along -x_w and -y_w: the paper's thrust
direction (-s theta, c theta s phi, c theta c phi) of eq. (16) (erratum E1) is then the
rigid body's to first order in the angles, so for small angles and rates both models agree
in all twelve entries. Disturbances on the roll/pitch/yaw channels are body angular
accelerations, on altitude/x/y accelerations along z_w and the paper's x and y.
"""

from __future__ import annotations

import math

import numpy as np

from quadsmc.core.jit import jit
from quadsmc.vehicle.paper_model import (
    P_ARM,
    P_C,
    P_G,
    P_INV_IX,
    P_INV_IY,
    P_INV_IZ,
    P_INV_MASS,
    P_IX,
    P_IY,
    P_IZ,
    P_JP,
)

RB_STATE_NAMES = (
    "world_x",
    "world_y",
    "world_z",
    "world_vx",
    "world_vy",
    "world_vz",
    "quat_w",
    "quat_x",
    "quat_y",
    "quat_z",
    "body_p",
    "body_q",
    "body_r",
)
N_RB = 13


@jit
def rigid_body_rhs(xs, o, f1, f2, f3, f4, omega, dist, p, drag_x, drag_y, drag_z, dx):
    """dx/dt of the rigid body whose state is ``xs[o:o+13]``, written to ``dx[o:o+13]``,
    for rotor thrusts f1..f4 (N), residual rotor speed ``omega`` (rad/s), disturbance
    accelerations ``dist`` (6, see the module docstring) and linear drag (N s/m)."""
    qw = xs[o + 6]
    qx = xs[o + 7]
    qy = xs[o + 8]
    qz = xs[o + 9]
    wp = xs[o + 10]
    wq = xs[o + 11]
    wr = xs[o + 12]
    thrust = f1 + f2 + f3 + f4
    inv_m = p[P_INV_MASS]
    # third column of R: body z in the world frame
    bx = 2.0 * (qx * qz + qw * qy)
    by = 2.0 * (qy * qz - qw * qx)
    bz = 1.0 - 2.0 * (qx * qx + qy * qy)
    dx[o] = xs[o + 3]
    dx[o + 1] = xs[o + 4]
    dx[o + 2] = xs[o + 5]
    # dist[4], dist[5] act along the paper's x and y, i.e. -x_w and -y_w
    dx[o + 3] = bx * thrust * inv_m - drag_x * inv_m * xs[o + 3] - dist[4]
    dx[o + 4] = by * thrust * inv_m - drag_y * inv_m * xs[o + 4] - dist[5]
    dx[o + 5] = bz * thrust * inv_m - p[P_G] - drag_z * inv_m * xs[o + 5] + dist[3]
    dx[o + 6] = 0.5 * (-qx * wp - qy * wq - qz * wr)
    dx[o + 7] = 0.5 * (qw * wp + qy * wr - qz * wq)
    dx[o + 8] = 0.5 * (qw * wq + qz * wp - qx * wr)
    dx[o + 9] = 0.5 * (qw * wr + qx * wq - qy * wp)
    arm = p[P_ARM]
    ix = p[P_IX]
    iy = p[P_IY]
    iz = p[P_IZ]
    hz = p[P_JP] * omega
    tx = arm * (f3 - f1) - (wq * wr * (iz - iy)) - wq * hz
    ty = arm * (f2 - f4) - (wr * wp * (ix - iz)) + wp * hz
    tz = p[P_C] * (f1 - f2 + f3 - f4) - (wp * wq * (iy - ix))
    dx[o + 10] = tx * p[P_INV_IX] + dist[0]
    dx[o + 11] = ty * p[P_INV_IY] + dist[1]
    dx[o + 12] = tz * p[P_INV_IZ] + dist[2]


@jit
def euler_view(xs, o, v):
    """The paper's 12-entry state (angles, z, x, y, their rates) of the rigid body, in
    ``v[0:12]``; returns (s phi, c phi, s theta, c theta)."""
    qw = xs[o + 6]
    qx = xs[o + 7]
    qy = xs[o + 8]
    qz = xs[o + 9]
    n2 = qw * qw + qx * qx + qy * qy + qz * qz  # RK4 keeps |q| = 1 to ~1e-12; divide anyway
    phi = math.atan2(2.0 * (qw * qx + qy * qz), n2 - 2.0 * (qx * qx + qy * qy))
    st = min(1.0, max(-1.0, 2.0 * (qw * qy - qz * qx) / n2))
    theta = math.asin(st)
    psi = math.atan2(2.0 * (qw * qz + qx * qy), n2 - 2.0 * (qy * qy + qz * qz))
    sphi = math.sin(phi)
    cphi = math.cos(phi)
    ctheta = math.cos(theta)
    wp = xs[o + 10]
    wq = xs[o + 11]
    wr = xs[o + 12]
    a = wq * sphi + wr * cphi
    v[0] = phi
    v[1] = theta
    v[2] = psi
    v[3] = xs[o + 2]
    v[4] = -xs[o]
    v[5] = -xs[o + 1]
    v[6] = wp + a * st / ctheta
    v[7] = wq * cphi - wr * sphi
    v[8] = a / ctheta
    v[9] = xs[o + 5]
    v[10] = -xs[o + 3]
    v[11] = -xs[o + 4]
    return sphi, cphi, st, ctheta


@jit
def euler_accelerations(xs, o, dx, v, dv):
    """Second derivatives of the view (phi'', theta'', psi'', z'', x'', y'') into
    ``dv[6:12]`` (and the first derivatives into ``dv[0:6]``), from the rigid body's state
    ``xs[o:]``, its derivative ``dx[o:]`` and its view ``v``: the accelerations an ideal
    sensor of the paper's state would measure (the controller's ``measured`` source)."""
    phi = v[0]
    theta = v[1]
    sphi = math.sin(phi)
    cphi = math.cos(phi)
    stheta = math.sin(theta)
    ctheta = math.cos(theta)
    wq = xs[o + 11]
    wr = xs[o + 12]
    dp = dx[o + 10]
    dq = dx[o + 11]
    dr = dx[o + 12]
    dphi = v[6]
    dtheta = v[7]
    a = wq * sphi + wr * cphi
    b = wq * cphi - wr * sphi
    da = dq * sphi + dr * cphi + b * dphi
    tt = stheta / ctheta
    for j in range(6):
        dv[j] = v[6 + j]
    dv[6] = dp + da * tt + a * dtheta / (ctheta * ctheta)
    dv[7] = dq * cphi - dr * sphi - a * dphi
    dv[8] = da / ctheta + a * stheta * dtheta / (ctheta * ctheta)
    dv[9] = dx[o + 5]
    dv[10] = -dx[o + 3]
    dv[11] = -dx[o + 4]


def rigid_state_from_euler(x12) -> np.ndarray:
    """Rigid-body state (13) whose Euler-form view is the paper-form state ``x12``."""
    phi, theta, psi, z, x, y, dphi, dtheta, dpsi, dz, dxp, dyp = (float(v) for v in x12)
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    q = (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )
    # body rates from Euler rates: w = W^-1 eta'
    sphi, cphi, stheta, ctheta = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    wp = dphi - stheta * dpsi
    wq = cphi * dtheta + sphi * ctheta * dpsi
    wr = -sphi * dtheta + cphi * ctheta * dpsi
    return np.array([-x, -y, z, -dxp, -dyp, dz, *q, wp, wq, wr])


__all__ = [
    "N_RB",
    "RB_STATE_NAMES",
    "euler_accelerations",
    "euler_view",
    "rigid_body_rhs",
    "rigid_state_from_euler",
]
