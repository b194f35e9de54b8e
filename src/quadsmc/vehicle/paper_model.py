"""The paper's quadrotor model (eqs. 10, 16-20): pure functions of state, input and parameters.

State layout (12 entries), positions then rates::

    0 roll phi   1 pitch theta   2 yaw psi   3 altitude z   4 x   5 y        (rad, m)
    6..11 their time derivatives                                           (rad/s, m/s)

Generalised input ``u`` (4 entries), in the controller's channel order (erratum E4)::

    0 roll torque tau_phi (N m)  1 pitch torque tau_theta (N m)
    2 yaw torque tau_psi (N m)   3 total thrust T (N)

so that the input gains of eq. (20) are ``g = (1/I_x, 1/I_y, 1/I_z, cos(theta) cos(phi)/m)``.
Disturbances enter as accelerations on (roll, pitch, yaw, altitude, x, y), eq. (20)'s
``Delta f_i + d_i``.

Packed parameter layout: `quadsmc.vehicle.params.PLANT_LAYOUT`.
"""

from __future__ import annotations

import math

import numpy as np

from quadsmc.core.jit import jit

STATE_NAMES = (
    "roll",
    "pitch",
    "yaw",
    "altitude",
    "x",
    "y",
    "roll_rate",
    "pitch_rate",
    "yaw_rate",
    "altitude_rate",
    "x_rate",
    "y_rate",
)
INPUT_NAMES = ("roll_torque", "pitch_torque", "yaw_torque", "thrust")
CHANNELS = ("roll", "pitch", "yaw", "altitude")
#: SI unit of each channel's own quantity (an Euler angle, a position); its rate has it per
#: second. Every signal's unit derives from these and `INPUT_UNITS`
#: (`quadsmc.sim.signals.signal_unit`); the figures and the reports take theirs from here.
CHANNEL_UNITS = {"roll": "rad", "pitch": "rad", "yaw": "rad", "altitude": "m", "x": "m", "y": "m"}
#: SI unit of each generalised input (`INPUT_NAMES`).
INPUT_UNITS = {"roll_torque": "N m", "pitch_torque": "N m", "yaw_torque": "N m", "thrust": "N"}
N_STATE = 12
N_INPUT = 4

# Packed-parameter indices (params.PLANT_LAYOUT); the last twelve are derived in
# PlantParams.pack so the hot loop multiplies instead of dividing.
(
    P_MASS,
    P_ARM,
    P_G,
    P_IX,
    P_IY,
    P_IZ,
    P_JP,
    P_K,
    P_C,
    P_INV_IX,
    P_INV_IY,
    P_INV_IZ,
    P_INV_MASS,
    P_RATIO_X,
    P_RATIO_Y,
    P_RATIO_Z,
    P_GYRO_X,
    P_GYRO_Y,
    P_INV_ARM,
    P_INV_C,
    P_INV_K,
) = range(21)
N_PLANT_PARAM = 21


@jit
def mixer_inverse(u, p, f):
    """Rotor thrusts f_1..f_4 (N) from the generalised input (inverse of eq. 10)."""
    f[0], f[1], f[2], f[3] = thrusts_of(u[0], u[1], u[2], u[3], p, 0)


@jit
def mixer(f, p, u):
    """Generalised input from rotor thrusts, eq. (10) (erratum E2)."""
    arm = p[P_ARM]
    c = p[P_C]
    u[0] = arm * (f[2] - f[0])
    u[1] = arm * (f[1] - f[3])
    u[2] = c * (f[0] - f[1] + f[2] - f[3])
    u[3] = f[0] + f[1] + f[2] + f[3]


@jit
def signed_rotor_speed(thrust, inv_k):
    """Rotor speed (rad/s) from f = k w^2 (``inv_k`` = 1/k), signed so a negative thrust
    spins it backwards.

    The paper's model leaves the inputs unsaturated, so thrusts can be negative (erratum
    E17); a signed speed keeps Omega defined there.
    """
    w = math.sqrt(abs(thrust) * inv_k)
    return w if thrust >= 0.0 else -w


@jit
def thrusts_of(u0, u1, u2, u3, p, po):
    """Rotor thrusts (f1, f2, f3, f4) from scalar generalised inputs (inverse of eq. 10)."""
    a = 0.5 * (u3 + u2 * p[po + P_INV_C])  # f1 + f3
    b = 0.5 * (u3 - u2 * p[po + P_INV_C])  # f2 + f4
    inv_arm = p[po + P_INV_ARM]
    return (
        0.5 * (a - u0 * inv_arm),
        0.5 * (b + u1 * inv_arm),
        0.5 * (a + u0 * inv_arm),
        0.5 * (b - u1 * inv_arm),
    )


@jit
def residual_of(f1, f2, f3, f4, inv_k):
    """Omega = w2 + w4 - w1 - w3 (rad/s) of eq. (18) from the rotor thrusts."""
    return (
        signed_rotor_speed(f2, inv_k)
        + signed_rotor_speed(f4, inv_k)
        - signed_rotor_speed(f1, inv_k)
        - signed_rotor_speed(f3, inv_k)
    )


@jit
def residual_rotor_speed(u0, u1, u2, u3, p, po):
    """Omega of eq. (18) from the generalised input."""
    f1, f2, f3, f4 = thrusts_of(u0, u1, u2, u3, p, po)
    return residual_of(f1, f2, f3, f4, p[po + P_INV_K])


@jit
def drift_and_gain(x, omega, cphi, ctheta, p, po):
    """Drift f_i(x) and input gain g_i(x) of eq. (20): (f_1..f_4, g_1..g_4).

    ``p[po:]`` holds the packed plant parameters (an offset rather than a slice, since
    slicing costs a reference count in the hot loop). The gyroscopic terms carry opposite
    signs in roll and pitch (erratum E3), so they do no work.
    """
    dphi = x[6]
    dtheta = x[7]
    dpsi = x[8]
    return (
        dtheta * dpsi * p[po + P_RATIO_X] - p[po + P_GYRO_X] * dtheta * omega,
        dphi * dpsi * p[po + P_RATIO_Y] + p[po + P_GYRO_Y] * dphi * omega,
        dphi * dtheta * p[po + P_RATIO_Z],
        -p[po + P_G],
        p[po + P_INV_IX],
        p[po + P_INV_IY],
        p[po + P_INV_IZ],
        ctheta * cphi * p[po + P_INV_MASS],
    )


@jit
def plant_rhs(x, u, dist, p, trig, dx):
    """dx/dt of the 12-state model (eqs. 16-20) for input ``u`` and disturbance ``dist``.

    Writes ``dx[0:12]`` and reads ``x[0:12]`` (longer arrays are fine: the closed loop
    passes its whole state). ``dist`` holds accelerations on (roll, pitch, yaw, altitude,
    x, y); ``trig`` is (sin phi, cos phi, sin theta, cos theta), computed once per stage by
    the caller because sin/cos dominate the cost of a step.
    """
    omega = residual_rotor_speed(u[0], u[1], u[2], u[3], p, 0)
    _model_rhs(x, u[0], u[1], u[2], u[3], omega, dist, p, trig, dx)


@jit
def plant_rhs_with_residual(x, f, omega, dist, p, trig, dx):
    """`plant_rhs` driven by rotor thrusts ``f`` (4, N) through eq. (10), with the
    residual rotor speed ``omega`` given (the rotors' actual speeds, e.g. lagging)."""
    arm = p[P_ARM]
    c = p[P_C]
    _model_rhs(
        x,
        arm * (f[2] - f[0]),
        arm * (f[1] - f[3]),
        c * (f[0] - f[1] + f[2] - f[3]),
        f[0] + f[1] + f[2] + f[3],
        omega,
        dist,
        p,
        trig,
        dx,
    )


@jit
def _model_rhs(x, u0, u1, u2, u3, omega, dist, p, trig, dx):
    sphi = trig[0]
    cphi = trig[1]
    stheta = trig[2]
    ctheta = trig[3]
    f0, f1, f2, f3, g0, g1, g2, g3 = drift_and_gain(x, omega, cphi, ctheta, p, 0)
    for i in range(6):
        dx[i] = x[6 + i]
    dx[6] = f0 + g0 * u0 + dist[0]
    dx[7] = f1 + g1 * u1 + dist[1]
    dx[8] = f2 + g2 * u2 + dist[2]
    dx[9] = f3 + g3 * u3 + dist[3]
    # Eq. (16) for x and y: thrust direction (-s theta, c theta s phi) (erratum E1).
    thrust_acc = u3 * p[P_INV_MASS]
    dx[10] = -stheta * thrust_acc + dist[4]
    dx[11] = ctheta * sphi * thrust_acc + dist[5]


@jit
def attitude_trig(x, trig):
    """(sin phi, cos phi, sin theta, cos theta) of the state ``x``."""
    trig[0] = math.sin(x[0])
    trig[1] = math.cos(x[0])
    trig[2] = math.sin(x[1])
    trig[3] = math.cos(x[1])


@jit
def _rows(fn_id, a, p, out):
    for n in range(a.shape[0]):
        if fn_id == 0:
            mixer_inverse(a[n], p, out[n])
        else:
            mixer(a[n], p, out[n])


def _apply_rows(fn_id, a, params):
    p = params.pack() if hasattr(params, "pack") else np.asarray(params, float)
    a = np.asarray(a, float)
    flat = np.ascontiguousarray(a.reshape(-1, 4))
    out = np.empty_like(flat)
    _rows(fn_id, flat, p, out)
    return out.reshape(a.shape)


def rotor_thrusts(u: np.ndarray, params) -> np.ndarray:
    """Per-rotor thrusts (N) for generalised inputs ``u`` of shape (..., 4)."""
    return _apply_rows(0, u, params)


def generalised_input(f: np.ndarray, params) -> np.ndarray:
    """Generalised input (tau_phi, tau_theta, tau_psi, T) from rotor thrusts of shape (..., 4)."""
    return _apply_rows(1, f, params)
