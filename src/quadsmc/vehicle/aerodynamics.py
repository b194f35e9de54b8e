"""The rotor aerodynamics of the realistic vehicle beyond thrust = k w^2, each an option of
``[dynamics]`` (`quadsmc.vehicle.assembly.Dynamics`), all off by default; the controller's
design model (eqs. 16-20) knows none of them.

- **Ground effect** (Cheeseman & Bennett 1955): near the ground each rotor gives
  1 / (1 - (R / 4h)^2) times its thrust (`ground_effect_gain`).
- **Rotor drag** (the "H-force" of a rotor in translation, proportional to its speed:
  Mahony, Kumar & Corke 2012, IEEE RAM 19(3), "induced drag"; Martin & Salaun 2010, ICRA;
  the form RotorPy uses with its ``k_d`` and ``k_z``): rotor j, turning at w_j, with the
  vehicle's velocity relative to the air v = (v_x, v_y, v_z) in the body frame, gets the
  in-plane force -k_d w_j (v_x, v_y) and its thrust changes by -k_z w_j v_z (a climbing
  rotor's inflow grows and its thrust falls).
- **Blade flapping** (Hoffmann, Huang, Waslander & Tomlin 2007, AIAA GNC; Mahony et al.
  2012): the advancing blade lifts more than the retreating one, and the rotor disc tilts
  away from the in-plane airspeed by a_1s = A_flap |(v_x, v_y)|: the thrust f_j gets the
  in-plane component -f_j A_flap (v_x, v_y) (small tilt).

The in-plane forces act at the rotor hubs, ``hub_height`` above the centre of mass at the
arm's ends of the mixer of eq. (10) (rotor 1 at (0, -l), 2 at (-l, 0), 3 at (0, l), 4 at
(l, 0) in the body's x, y), so they also turn the vehicle: a lateral airspeed gives the
moment -h F that pitches the vehicle away from the motion (Hoffmann et al.'s
M_b,lon = T h sin a_1s), and rotors at different speeds a small yaw moment. The velocity is
the centre of mass's (the hubs' extra velocity from the body rates, w x r, is left out:
below 0.1 m/s at the manoeuvre's rates). For the paper's model the body frame is that of
its Z-Y-X Euler angles, the frame of eq. (16) to first order in the angles.
"""

from __future__ import annotations

import math

from quadsmc.core.jit import jit


@jit
def ground_effect_gain(altitude, radius, rotor_height):
    """Cheeseman & Bennett's thrust factor 1 / (1 - (R / 4h)^2) at the rotors' height
    h = ``rotor_height`` + ``altitude`` above the ground at z = 0, h floored at R / 2 (the
    factor 4/3 there; the formula is not valid closer)."""
    h = max(altitude + rotor_height, 0.5 * radius)
    q = radius / (4.0 * h)
    return 1.0 / (1.0 - q * q)


@jit
def body_rotation(v):
    """The body-to-world rotation of the view ``v``'s Z-Y-X Euler angles, row by row (world
    x, y point along minus the paper's x, y; z up)."""
    sphi = math.sin(v[0])
    cphi = math.cos(v[0])
    sth = math.sin(v[1])
    cth = math.cos(v[1])
    spsi = math.sin(v[2])
    cpsi = math.cos(v[2])
    return (
        cpsi * cth,
        cpsi * sth * sphi - spsi * cphi,
        cpsi * sth * cphi + spsi * sphi,
        spsi * cth,
        spsi * sth * sphi + cpsi * cphi,
        spsi * sth * cphi - cpsi * sphi,
        -sth,
        cth * sphi,
        cth * cphi,
    )


@jit
def body_airspeed(v, wind, rot):
    """The vehicle's velocity relative to the air in the body frame (m/s), from the
    12-entry view ``v`` (paper-axis rates), the wind velocity ``wind`` (paper axes: x, y,
    up) and the body-to-world rotation ``rot`` (`body_rotation`): R^T (v_w - wind_w)."""
    ax = -(v[10] - wind[0])
    ay = -(v[11] - wind[1])
    az = v[9] - wind[2]
    return (
        rot[0] * ax + rot[3] * ay + rot[6] * az,
        rot[1] * ax + rot[4] * ay + rot[7] * az,
        rot[2] * ax + rot[5] * ay + rot[8] * az,
    )


@jit
def rotor_drag_wrench(f, w, air, arm, k_d, k_z, a_flap, hub):
    """Rotor drag and blade flapping for the body airspeed ``air`` (see the module
    docstring): changes the thrusts ``f`` (N) by the axial inflow term -k_z w_j v_z, then
    returns the in-plane force in the body frame (F_x, F_y, N) and its moment about the
    centre of mass (M_x, M_y, M_z, N m, body axes); ``w`` the rotor speeds (rad/s), ``arm``
    the arm length l (m)."""
    rx = (0.0, -arm, 0.0, arm)
    ry = (-arm, 0.0, arm, 0.0)
    force_x = 0.0
    force_y = 0.0
    moment_z = 0.0
    for j in range(4):
        f[j] -= k_z * w[j] * air[2]
        c = k_d * w[j] + a_flap * f[j]
        fx = -c * air[0]
        fy = -c * air[1]
        force_x += fx
        force_y += fy
        moment_z += rx[j] * fy - ry[j] * fx
    # sum of r_j x F_j with r_j = (rx_j, ry_j, hub) and F_j = (fx, fy, 0) (the axial
    # change is part of f, whose moments the mixer already gives)
    return force_x, force_y, -hub * force_y, hub * force_x, moment_z


__all__ = ["body_airspeed", "body_rotation", "ground_effect_gain", "rotor_drag_wrench"]
