"""Conversions between RotorPy's vehicle and quadsmc's controllers: parameters, state,
reference and inputs. Pure numpy; RotorPy itself is not imported here.

Frames. RotorPy's world frame has z up and gravity along -z; its state carries the position
``x`` and velocity ``v`` in that frame (m, m/s), the body-to-world rotation as a scalar-last
unit quaternion ``q = [i, j, k, w]`` and the body rates ``w`` (rad/s) in the body frame,
whose z axis is the rotors' thrust axis. That is the frame of quadsmc's own rigid body
(`quadsmc.vehicle.rigid_body`), so RotorPy's state is reordered into the rigid body's 13
entries (scalar first) and turned into the controllers' 12-entry Euler-form view by the
rigid body's own `quadsmc.vehicle.rigid_body.euler_view`: Z-Y-X Euler angles (roll phi about
body x, pitch theta, yaw psi), the altitude z_w, and the horizontal position in the
paper's axes, which point along -x_w and -y_w. The generalised input (tau_phi, tau_theta,
tau_psi, T) is a body-frame moment (N m) and a thrust along body z (N): RotorPy's
``cmd_moment`` and ``cmd_thrust``.
"""

from __future__ import annotations

import math

import numpy as np

from quadsmc.inputs.references import N_REF, REF_CHANNELS
from quadsmc.vehicle.params import PlantParams
from quadsmc.vehicle.rigid_body import euler_view, rigid_state_from_euler

#: RotorPy's gravity: its Multirotor hard-codes g = 9.81 m/s^2.
ROTORPY_GRAVITY = 9.81

#: quad_params entries the design model and the mixer are built from, with their units.
REQUIRED_PARAMS = {
    "mass": "vehicle mass, kg",
    "Ixx": "moment of inertia about body x, kg m^2",
    "Iyy": "moment of inertia about body y, kg m^2",
    "Izz": "moment of inertia about body z, kg m^2",
    "num_rotors": "number of rotors (quadsmc's controllers fly four)",
    "rotor_pos": "rotor hub positions in the body frame, m",
    "rotor_directions": "spin direction of each rotor, +1 or -1",
    "k_eta": "rotor thrust coefficient, N/(rad/s)^2",
    "k_m": "rotor yaw-moment coefficient, N m/(rad/s)^2",
    "rotor_speed_min": "lowest rotor speed, rad/s",
    "rotor_speed_max": "highest rotor speed, rad/s",
}

#: Flat-output entries the reference is built from (RotorPy's trajectory interface).
REQUIRED_FLAT = ("x", "x_dot", "x_ddot", "x_dddot", "yaw", "yaw_dot")

#: Where each channel's value (then its three derivatives) sits in the reference vector.
REF_OFFSET = {c: 4 * i for i, c in enumerate(REF_CHANNELS)}


def _param(quad_params, key):
    try:
        return quad_params[key]
    except (KeyError, TypeError):
        raise ValueError(
            f"quad_params is missing {key!r} ({REQUIRED_PARAMS[key]}); RotorPy's "
            "rotorpy.vehicles.hummingbird_params.quad_params shows every entry"
        ) from None


def check_quad_params(quad_params) -> None:
    """Raise ValueError naming the first entry of ``quad_params`` that is missing or unusable.

    Parameters
    ----------
    quad_params : dict
        RotorPy vehicle parameters (as ``rotorpy.vehicles.hummingbird_params.quad_params``).
    """
    for key in REQUIRED_PARAMS:
        _param(quad_params, key)
    if int(quad_params["num_rotors"]) != 4 or len(quad_params["rotor_pos"]) != 4:
        raise ValueError(
            f"quad_params['num_rotors'] = {quad_params['num_rotors']!r}: "
            "quadsmc's controllers fly a quadrotor (four rotors)"
        )
    for key in ("mass", "Ixx", "Iyy", "Izz", "k_eta", "k_m"):
        if not float(quad_params[key]) > 0.0:
            raise ValueError(
                f"quad_params[{key!r}] = {quad_params[key]!r} must be > 0 ({REQUIRED_PARAMS[key]})"
            )


def plant_params_from_rotorpy(quad_params, gravity: float = ROTORPY_GRAVITY) -> PlantParams:
    """The controller's design model (a `quadsmc.PlantParams`) of a RotorPy vehicle.

    Parameters
    ----------
    quad_params : dict
        RotorPy vehicle parameters: ``mass`` (kg), ``Ixx``, ``Iyy``, ``Izz`` (kg m^2),
        ``rotor_pos`` (dict of four body-frame hub positions, m), ``k_eta`` (thrust
        coefficient, N/(rad/s)^2), ``k_m`` (yaw-moment coefficient, N m/(rad/s)^2), and the
        other entries of `REQUIRED_PARAMS`.
    gravity : float
        m/s^2; RotorPy's vehicle uses 9.81.

    Returns
    -------
    PlantParams
        mass, inertias, ``arm_length`` = mean distance of the hubs from the body z axis (m),
        ``thrust_factor`` = k_eta, ``drag_factor`` = k_m, and ``rotor_inertia`` = 0:
        RotorPy's vehicle has no rotor gyroscopic torque, so the design model has none
        either. Products of inertia (``Ixy``, ...) and RotorPy's aerodynamic terms (drag,
        rotor drag, induced inflow, translational lift) are not in the design model: they
        are model error the controller must reject.

    Examples
    --------
    >>> import numpy as np
    >>> d = 0.17 / np.sqrt(2)
    >>> qp = {"mass": 0.5, "Ixx": 3.65e-3, "Iyy": 3.68e-3, "Izz": 7.03e-3, "num_rotors": 4,
    ...       "rotor_pos": {f"r{i}": np.array([sx * d, sy * d, 0.0]) for i, (sx, sy) in
    ...                     enumerate([(1, 1), (1, -1), (-1, -1), (-1, 1)], 1)},
    ...       "rotor_directions": np.array([1, -1, 1, -1]), "k_eta": 5.57e-6,
    ...       "k_m": 1.36e-7, "rotor_speed_min": 0.0, "rotor_speed_max": 1500.0}
    >>> p = plant_params_from_rotorpy(qp)
    >>> p.mass, round(p.arm_length, 3), p.rotor_inertia
    (0.5, 0.17, 0.0)
    """
    check_quad_params(quad_params)
    hubs = np.array([np.asarray(r, float) for r in quad_params["rotor_pos"].values()])
    return PlantParams(
        mass=float(quad_params["mass"]),
        arm_length=float(np.mean(np.hypot(hubs[:, 0], hubs[:, 1]))),
        gravity=float(gravity),
        inertia_x=float(quad_params["Ixx"]),
        inertia_y=float(quad_params["Iyy"]),
        inertia_z=float(quad_params["Izz"]),
        rotor_inertia=0.0,
        thrust_factor=float(quad_params["k_eta"]),
        drag_factor=float(quad_params["k_m"]),
    )


def wrench_matrix(quad_params) -> np.ndarray:
    """RotorPy's map from rotor thrusts to the collective thrust and body moments.

    Built as RotorPy's Multirotor builds its ``f_to_TM``: thrust along body z at each hub r
    gives the moment r x (0, 0, f) = (r_y f, -r_x f, 0), and each rotor's reaction moment
    is ``rotor_directions`` * (k_m / k_eta) f about body z.

    Parameters
    ----------
    quad_params : dict
        RotorPy vehicle parameters (``rotor_pos`` in m, ``rotor_directions``, ``k_eta``,
        ``k_m``).

    Returns
    -------
    ndarray, shape (4, 4)
        Rows (T in N, M_x, M_y, M_z in N m) per column of rotor thrust (N).
    """
    check_quad_params(quad_params)
    hubs = np.array([np.asarray(r, float) for r in quad_params["rotor_pos"].values()])
    ratio = float(quad_params["k_m"]) / float(quad_params["k_eta"])
    return np.vstack(
        [
            np.ones(4),
            hubs[:, 1],
            -hubs[:, 0],
            ratio * np.asarray(quad_params["rotor_directions"], float),
        ]
    )


def motor_speeds(u, quad_params, allocation=None) -> tuple:
    """Rotor thrusts (N) and speeds (rad/s) that produce the generalised input ``u``.

    Parameters
    ----------
    u : array_like of 4 float
        (tau_phi, tau_theta, tau_psi) body moments, N m, and the thrust T, N.
    quad_params : dict
        RotorPy vehicle parameters (for the geometry and k_eta).
    allocation : ndarray, optional
        The inverse of `wrench_matrix`, if already computed.

    Returns
    -------
    (thrusts, speeds) : tuple of two ndarray of 4 float
        Speeds are signed, sign(f) sqrt(|f| / k_eta), as RotorPy's own controller returns
        them: a negative thrust asks for a reversed rotor, which RotorPy's vehicle clips to
        ``rotor_speed_min``.
    """
    if allocation is None:
        allocation = np.linalg.inv(wrench_matrix(quad_params))
    u = np.asarray(u, float)
    thrusts = allocation @ np.array([u[3], u[0], u[1], u[2]])
    speeds = np.sign(thrusts) * np.sqrt(np.abs(thrusts) / float(quad_params["k_eta"]))
    return thrusts, speeds


def rigid_state(state) -> np.ndarray:
    """quadsmc's rigid-body state (`quadsmc.vehicle.rigid_body.RB_STATE_NAMES`) of a RotorPy
    state.

    Parameters
    ----------
    state : dict
        ``x`` (m), ``v`` (m/s) in RotorPy's world frame, ``q`` = [i, j, k, w] (body to
        world), ``w`` (rad/s, body frame).

    Returns
    -------
    ndarray of 13 float
        Position, velocity, scalar-first quaternion, body rates.
    """
    q = np.asarray(state["q"], float)
    return np.concatenate(
        [
            np.asarray(state["x"], float),
            np.asarray(state["v"], float),
            [q[3], q[0], q[1], q[2]],
            np.asarray(state["w"], float),
        ]
    )


def euler_state(state) -> np.ndarray:
    """The controllers' 12-entry view (`quadsmc.vehicle.paper_model.STATE_NAMES`) of a RotorPy
    state.

    Parameters
    ----------
    state : dict
        As for `rigid_state`.

    Returns
    -------
    ndarray of 12 float
        roll, pitch, yaw (rad; Z-Y-X Euler angles of the body-to-world rotation), altitude
        (m), x, y (m, the paper's axes: -x_w, -y_w), then their rates (rad/s, m/s).

    Examples
    --------
    >>> import numpy as np
    >>> s = {"x": [1.0, 2.0, 3.0], "v": [0.0, 0.0, 0.0], "w": [0.0, 0.0, 0.0],
    ...      "q": [np.sin(0.05), 0.0, 0.0, np.cos(0.05)]}  # 0.1 rad about x
    >>> euler_state(s)[:6].round(6).tolist()
    [0.1, 0.0, 0.0, 3.0, -1.0, -2.0]
    """
    v = np.zeros(12)
    euler_view(rigid_state(state), 0, v)
    return v


def rotorpy_state(x12, rotor_speeds) -> dict:
    """A RotorPy state dict whose view is ``x12`` (the inverse of `euler_state`).

    Parameters
    ----------
    x12 : array_like of 12 float
        The view: roll, pitch, yaw (rad), altitude, x, y (m, paper axes), their rates.
    rotor_speeds : float or array_like of 4 float
        rad/s.

    Returns
    -------
    dict
        ``x``, ``v``, ``q`` ([i, j, k, w]), ``w``, ``wind`` (zero), ``rotor_speeds``.
    """
    xs = rigid_state_from_euler(x12)
    return {
        "x": xs[0:3],
        "v": xs[3:6],
        "q": np.array([xs[7], xs[8], xs[9], xs[6]]),
        "w": xs[10:13],
        "wind": np.zeros(3),
        "rotor_speeds": np.broadcast_to(np.asarray(rotor_speeds, float), (4,)).copy(),
    }


def hover_state(
    quad_params,
    position=(0.0, 0.0, 0.0),
    roll=0.0,
    pitch=0.0,
    yaw=0.0,
    gravity: float = ROTORPY_GRAVITY,
) -> dict:
    """A RotorPy initial state at rest, every rotor at the speed that holds hover.

    Parameters
    ----------
    quad_params : dict
        RotorPy vehicle parameters (``mass`` in kg, ``k_eta`` in N/(rad/s)^2).
    position : array_like of 3 float
        m, RotorPy's world frame.
    roll, pitch, yaw : float
        Z-Y-X Euler angles, rad.
    gravity : float
        m/s^2.

    Returns
    -------
    dict
        A RotorPy state with rotor speeds sqrt(m g / (4 k_eta)) rad/s (RotorPy's default
        initial speeds are a Crazyflie's, far too fast for a hummingbird).
    """
    check_quad_params(quad_params)
    x12 = np.zeros(12)
    x12[0:3] = roll, pitch, yaw
    x12[3] = position[2]
    x12[4] = -position[0]
    x12[5] = -position[1]
    w = math.sqrt(float(quad_params["mass"]) * gravity / (4.0 * float(quad_params["k_eta"])))
    return rotorpy_state(x12, w)


def reference_vector(flat_output) -> np.ndarray:
    """quadsmc's reference vector of a RotorPy flat output.

    Parameters
    ----------
    flat_output : dict
        ``x``, ``x_dot``, ``x_ddot``, ``x_dddot`` (m, m/s, m/s^2, m/s^3, RotorPy's world
        frame), ``yaw`` (rad), ``yaw_dot`` (rad/s), optional ``yaw_ddot`` (rad/s^2).

    Returns
    -------
    ndarray of `quadsmc.inputs.references.N_REF` float
        Value and three derivatives per channel (layout `REF_OFFSET`). Altitude is
        ``x[2]``; the paper's x and y are ``-x[0]`` and ``-x[1]``; yaw is ``yaw`` with its
        rate, acceleration (0 where the trajectory gives none) and a zero jerk. Roll and
        pitch are left 0: the position loop writes them.
    """
    missing = [k for k in REQUIRED_FLAT if k not in flat_output]
    if missing:
        raise ValueError(
            f"flat_output is missing {missing[0]!r}: a RotorPy trajectory's "
            f"update(t) gives {', '.join(REQUIRED_FLAT)}"
        )
    ref = np.zeros(N_REF)
    derivs = [np.asarray(flat_output[k], float) for k in ("x", "x_dot", "x_ddot", "x_dddot")]
    for k, d in enumerate(derivs):
        ref[REF_OFFSET["altitude"] + k] = d[2]
        ref[REF_OFFSET["x"] + k] = -d[0]
        ref[REF_OFFSET["y"] + k] = -d[1]
    yaw = REF_OFFSET["yaw"]
    ref[yaw] = float(flat_output["yaw"])
    ref[yaw + 1] = float(flat_output["yaw_dot"])
    ref[yaw + 2] = float(flat_output.get("yaw_ddot", 0.0))
    return ref


def attitude_quaternion(roll, pitch, yaw) -> np.ndarray:
    """RotorPy's scalar-last quaternion [i, j, k, w] of Z-Y-X Euler angles.

    Parameters
    ----------
    roll, pitch, yaw : float
        rad.

    Returns
    -------
    ndarray of 4 float
    """
    x12 = np.zeros(12)
    x12[0:3] = roll, pitch, yaw
    q = rigid_state_from_euler(x12)[6:10]
    return np.array([q[1], q[2], q[3], q[0]])


def wrap_angle(a: float) -> float:
    """The angle ``a`` (rad) wrapped into [-pi, pi), rad."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


__all__ = [
    "REF_OFFSET",
    "REQUIRED_PARAMS",
    "ROTORPY_GRAVITY",
    "attitude_quaternion",
    "check_quad_params",
    "euler_state",
    "hover_state",
    "motor_speeds",
    "plant_params_from_rotorpy",
    "reference_vector",
    "rigid_state",
    "rotorpy_state",
    "wrap_angle",
    "wrench_matrix",
]
