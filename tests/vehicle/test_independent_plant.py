"""An independent plant: quadsmc's rigid body (`quadsmc.vehicle.rigid_body.rigid_body_rhs`) against
RotorPy's `Multirotor`, with RotorPy's extra aerodynamic terms off, given the same rotor
speeds and the same initial state.

**What is compared.** Both right-hand sides are integrated by the same fixed-step RK4 in
this file (``DT`` = 1 ms over ``HORIZON`` = 2 s, the quaternion renormalised after every
step on both sides, as RotorPy's own ``Multirotor.step`` does), so the comparison measures
the models, not the integrators. RotorPy's side is ``Multirotor._s_dot_fn``, the very
function its ``step`` hands to ``scipy.integrate.solve_ivp``; quadsmc's side is
``rigid_body_rhs``. The rotor speeds are prescribed, time-varying, the same on both sides:
the hover speed times 1.003 plus sinusoidal roll, pitch, yaw and thrust patterns of a few
parts in a thousand (``PATTERNS``), from a state that is tilted, moving and rotating
(``X0``, ``V0``, ``YPR0``, ``W0``), so the vehicle turns by about 0.9 rad and travels 3.4
(crazyflie) and 5.4 m (hummingbird) in the 2 s.

**What is switched off in RotorPy, and how.**

* ``aero=False``: `Multirotor.compute_body_wrench` then drops the parasitic frame drag
  (``c_Dx``, ``c_Dy``, ``c_Dz``), the rotor drag / H force (``k_d``, and ``k_z`` of the
  induced inflow), the flapping moment (``k_flap``) and the translational lift (``k_h``).
  quadsmc's rigid body has linear drag only, which is passed as 0 here.
* Motor dynamics: RotorPy's rotor speeds are states with a first-order lag
  ``(cmd - speed) / tau_m``. At every RK4 stage the rotor-speed entries of RotorPy's state
  (the speeds ``compute_body_wrench`` reads) are set to the prescribed speeds and the command
  to the same speeds, so the lag's derivative is 0 and the speed is exactly the input: the
  limit tau_m -> 0, without touching ``tau_m``.
* ``enable_ground=False`` (RotorPy's default): no ground contact force. Wind state 0.
  ``step``'s motor noise and speed clipping are not used (the RK4 calls ``_s_dot_fn``); the
  speeds stay inside [``rotor_speed_min``, ``rotor_speed_max``], which is asserted.
* Products of inertia ``Ixy``, ``Ixz``, ``Iyz`` are 0 in both stock parameter sets
  (asserted), so nothing is changed there.

quadsmc's side: ``rotor_inertia`` J_p = 0 (RotorPy has no rotor gyroscopic torque), no
disturbance, no drag, gravity 9.81 m/s^2 (RotorPy hard-codes ``g = 9.81``), mass and
``Ixx``, ``Iyy``, ``Izz`` as RotorPy's, ``thrust_factor`` k = ``k_eta`` (rotor thrust
f_i = k_eta w_i^2 is what quadsmc is fed), ``drag_factor`` = ``k_m`` (so the moment factor
c = k_m / k_eta), ``arm_length`` = the hubs' distance from the body z axis.

**The mapping (the heart of the comparison).** Both worlds are the same frame: z up,
gravity along -z; position and velocity map one to one. Both quaternions rotate body to
world; RotorPy's is scalar last ``[x, y, z, w]``, quadsmc's scalar first. RotorPy's stock
vehicles are "X" quadrotors: hub i at d (cos b_i, sin b_i, 0) with b = (45, -45, -135, 135)
degrees for r1..r4, spin directions (+1, -1, +1, -1), rotor i's reaction moment
``dir_i k_m w_i^2`` about body z. quadsmc's rigid body is a "+" quadrotor: rotor 1 at
(0, -l, 0), 2 at (-l, 0, 0), 3 at (0, l, 0), 4 at (l, 0, 0), reaction moments
c (f1 - f2 + f3 - f4), i.e. spin signs (+1, -1, +1, -1). They are one rigid body described
in two body frames: quadsmc's body frame Q is RotorPy's body frame B turned about body z by
an angle alpha, vectors mapping as v_B = Rz(alpha) v_Q. A hub that sits in quadsmc's slot
must also spin the way that slot spins. Of the four rotations that put the hubs on Q's
axes, two also match the spins:

* alpha = +135 deg (x_Q through r4's hub, y_Q through r3's): quadsmc's rotors 1, 2, 3, 4
  are RotorPy's r1, r2, r3, r4, spins equal. This is the mapping used.
* alpha = -45 deg (the layout's 180 deg symmetry): quadsmc's 1, 2, 3, 4 are r3, r4, r1, r2.
  Also asserted to agree.
* alpha = +45 deg or -135 deg puts every hub in the right place with the wrong spin (yaw
  moment reversed); alpha = 0 ignores the X/+ difference. These, and rotors 1 and 3
  swapped, are the wrong mappings of `test_wrong_mapping_disagrees`.

With alpha: R_Q = R_B Rz(alpha), q_Q = q_B (x) (cos alpha/2, 0, 0, sin alpha/2), body
rates w_Q = Rz(alpha)^T w_B, body moments M_Q = Rz(alpha)^T M_B. The inertia in Q is
Rz(alpha)^T diag(Ixx, Iyy, Izz) Rz(alpha), diagonal only when Ixx = Iyy: true of RotorPy's
crazyflie (1.43e-5 kg m^2 both), which is therefore compared with its stock geometry. The
stock hummingbird has Ixx = 3.65e-3 != Iyy = 3.68e-3, which would put a product of
inertia of (Iyy - Ixx)/2 = 1.5e-5 kg m^2 into frame Q that quadsmc's diagonal inertia
cannot hold; so the hummingbird is compared with its hubs rebuilt on quadsmc's "+"
layout (``rotor_pos`` replaced by r1 = (0, -d, 0), r2 = (-d, 0, 0), r3 = (0, d, 0),
r4 = (d, 0, 0), d = 0.17 m, everything else stock), alpha = 0, identity numbering. That case
exercises the Ixx != Iyy gyroscopic coupling, which vanishes for the crazyflie.

**Measured agreement** (rotorpy 3.0.0, numpy 2.4.6, scipy 1.17.1, numba 0.68.1, x86-64),
largest absolute difference over the 2001 samples of the 2 s run, quadsmc's quantities
mapped back into RotorPy's frames:

=====================  ==========  ==========  ==========  ===========
case                   position m  vel. m/s    R entries   rates rad/s
=====================  ==========  ==========  ==========  ===========
crazyflie, +135 deg    5.0e-14     5.1e-14     2.0e-14     2.4e-15
crazyflie, -45 deg     4.8e-14     5.0e-14     2.0e-14     2.3e-15
hummingbird "+"        2.9e-14     4.0e-14     8.3e-16     5.8e-16
=====================  ==========  ==========  ==========  ===========

That is float round-off (the two sides order the same sums differently, RotorPy inverts
its inertia matrix, quadsmc multiplies by packed reciprocals). Asserted: ``TOL_POS`` 1e-9 m,
``TOL_VEL`` 1e-9 m/s, ``TOL_ATT`` 1e-10 (rotation-matrix entries), ``TOL_RATE`` 1e-10
rad/s: over three orders of magnitude above the measured figures and over eight below the
smallest difference a wrong mapping gives (0.61 m, 0.86, 1.1 rad/s). They are tight enough
to see a parameter off by one part in a million: scaling quadsmc's mass, Ix, Iz, k_m or
arm length by 1 + 1e-6 in the hummingbird case gave differences of 1e-8 to 2e-5 m in
position and 3e-7 to 6e-7 in attitude and rates (measured once, not a test).
"""

from __future__ import annotations

import copy
import math
from functools import cache

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from rotorpy.vehicles.crazyflie_params import quad_params as CRAZYFLIE  # noqa: E402
from rotorpy.vehicles.hummingbird_params import quad_params as HUMMINGBIRD  # noqa: E402
from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from quadsmc.vehicle.paper_model import mixer  # noqa: E402
from quadsmc.vehicle.params import PlantParams  # noqa: E402
from quadsmc.vehicle.rigid_body import rigid_body_rhs  # noqa: E402

HORIZON = 2.0  # s
DT = 1e-3  # s, the RK4 step on both sides
GRAVITY = 9.81  # RotorPy's hard-coded g

TOL_POS = 1e-9  # m
TOL_VEL = 1e-9  # m/s
TOL_ATT = 1e-10  # rotation-matrix entries
TOL_RATE = 1e-10  # rad/s

#: quadsmc's layout: hub of rotor i (body frame Q) and its reaction-moment sign.
QUADSMC_HUBS = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
QUADSMC_SPINS = np.array([1.0, -1.0, 1.0, -1.0])

#: The prescribed rotor speeds of RotorPy's r1..r4, hover * (1 + MEAN + sum_j g_j(t) P_j)
#: with g_j(t) = a_j (OFFSETS_j + sin(2 pi FREQS_j t + PHASES_j)): patterns P_j of quadsmc's
#: roll (f3 - f1), pitch (f2 - f4), yaw (reaction moments; a constant part and a sinusoid)
#: and thrust, per-vehicle amplitudes a_j (`CASES`). RotorPy's r_i is quadsmc's rotor i in
#: the mapping used for both vehicles.
MEAN = 0.003
PATTERNS = np.array(
    [
        [-1.0, 0.0, 1.0, 0.0],  # roll: f3 - f1
        [0.0, 1.0, 0.0, -1.0],  # pitch: f2 - f4
        [1.0, -1.0, 1.0, -1.0],  # yaw: the reaction moments
        [1.0, 1.0, 1.0, 1.0],
    ]
)  # thrust
FREQS = np.array([0.7, 1.1, 0.9, 1.3])  # Hz
PHASES = np.array([0.0, 1.0, 2.0, 3.0])  # rad
OFFSETS = np.array([0.0, 0.0, 0.5, 0.0])

#: The initial state, in RotorPy's frames: position, velocity (world), Z-Y-X angles (yaw,
#: pitch, roll; rad), body rates (RotorPy's body frame).
X0 = np.array([0.1, -0.2, 1.0])
V0 = np.array([0.3, -0.2, 0.1])
YPR0 = (0.4, -0.15, 0.2)
W0 = np.array([0.2, -0.1, 0.15])


def _crazyflie():
    """RotorPy's stock crazyflie parameters (X layout)."""
    qp = copy.deepcopy(CRAZYFLIE)
    assert qp["Ixx"] == qp["Iyy"], "the 135 deg frame turn keeps the inertia diagonal"
    return qp


def _hummingbird_plus():
    """RotorPy's hummingbird with its hubs rebuilt on quadsmc's '+' layout."""
    qp = copy.deepcopy(HUMMINGBIRD)
    d = 0.17
    qp["rotor_pos"] = {f"r{i + 1}": d * QUADSMC_HUBS[i] for i in range(4)}
    return qp


#: name -> (RotorPy parameters, alpha (rad), perm, amplitudes (roll, pitch, yaw, thrust) of
#: the speed patterns); quadsmc's rotor i is RotorPy's rotor perm[i]. Per relative speed
#: change the crazyflie gains ~4x (roll, pitch) and ~20x (yaw) the hummingbird's angular
#: acceleration, so its amplitudes are smaller.
CF_AMPS = (0.002, 0.002, 0.001, 0.003)
HB_AMPS = (-0.004, 0.004, 0.02, 0.003)
CASES = {
    "crazyflie_alpha135": (_crazyflie, 3 * math.pi / 4, (0, 1, 2, 3), CF_AMPS),
    "crazyflie_alpha-45": (_crazyflie, -math.pi / 4, (2, 3, 0, 1), CF_AMPS),
    "hummingbird_plus": (_hummingbird_plus, 0.0, (0, 1, 2, 3), HB_AMPS),
}

#: Deliberately wrong mappings of the crazyflie (alpha, perm).
WRONG = {
    "x_layout_ignored": (0.0, (0, 1, 2, 3)),  # no frame turn
    "spins_reversed": (math.pi / 4, (1, 2, 3, 0)),  # hubs in place, every spin wrong
    "rotors_1_3_swapped": (3 * math.pi / 4, (2, 1, 0, 3)),  # roll moment reversed
}


def _rz(alpha):
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _plant_params(qp):
    """quadsmc's parameters of RotorPy vehicle ``qp``, built here from RotorPy's entries."""
    for key in ("Ixy", "Ixz", "Iyz"):
        assert qp[key] == 0.0, f"RotorPy's {key} is not 0; quadsmc has no products of inertia"
    hubs = np.array([np.asarray(r, float) for r in qp["rotor_pos"].values()])
    radii = np.hypot(hubs[:, 0], hubs[:, 1])
    np.testing.assert_allclose(radii, radii[0], rtol=1e-15)
    assert np.all(hubs[:, 2] == 0.0)
    return PlantParams(
        mass=qp["mass"],
        arm_length=float(radii.mean()),
        gravity=GRAVITY,
        inertia_x=qp["Ixx"],
        inertia_y=qp["Iyy"],
        inertia_z=qp["Izz"],
        rotor_inertia=0.0,
        thrust_factor=qp["k_eta"],
        drag_factor=qp["k_m"],
    )


def _hover_speed(qp):
    return math.sqrt(qp["mass"] * GRAVITY / (4.0 * qp["k_eta"]))


def _speeds(t, hover, amps):
    """RotorPy's rotor speeds r1..r4 at time t, rad/s."""
    g = np.asarray(amps) * (OFFSETS + np.sin(2.0 * math.pi * FREQS * t + PHASES))
    return hover * (1.0 + MEAN + g @ PATTERNS)


def _rk4(f, y, t, h):
    k1 = f(t, y)
    k2 = f(t + h / 2, y + h / 2 * k1)
    k3 = f(t + h / 2, y + h / 2 * k2)
    k4 = f(t + h, y + h * k3)
    y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def _steps():
    return round(HORIZON / DT)


@cache
def _rotorpy_run(vehicle_name):
    """RotorPy's trajectory (steps + 1, 20: its packed state) for a vehicle of `CASES`."""
    make, _, _, amps = CASES[vehicle_name]
    qp = make()
    vehicle = Multirotor(qp, aero=False)
    assert vehicle.aero is False and vehicle._enable_ground is False
    hover = _hover_speed(qp)

    def rhs(t, s):
        s = s.copy()
        s[16:20] = _speeds(t, hover, amps)  # the rotor-speed state is the input
        return vehicle._s_dot_fn(t, s, s[16:20].copy())  # command = speed: no motor lag

    s = np.zeros(20)
    s[0:3], s[3:6], s[10:13] = X0, V0, W0
    s[6:10] = Rotation.from_euler("ZYX", YPR0).as_quat()  # [x, y, z, w]
    s[16:20] = _speeds(0.0, hover, amps)
    out = [s.copy()]
    for k in range(_steps()):
        s = _rk4(rhs, s, k * DT, DT)
        s[6:10] /= np.linalg.norm(s[6:10])
        s[16:20] = _speeds((k + 1) * DT, hover, amps)
        out.append(s.copy())
    out = np.array(out)
    assert np.all(out[:, 16:20] > qp["rotor_speed_min"])
    assert np.all(out[:, 16:20] < qp["rotor_speed_max"])
    return out


def _quadsmc_run(vehicle_name, alpha, perm):
    """quadsmc's trajectory (steps + 1, 13) from the same initial state, mapped by alpha
    and perm, fed RotorPy's rotor speeds (quadsmc's rotor i gets RotorPy's rotor perm[i])."""
    make, _, _, amps = CASES[vehicle_name]
    qp = make()
    p = _plant_params(qp).pack()
    hover = _hover_speed(qp)
    perm = list(perm)
    dist = np.zeros(6)
    dx = np.zeros(13)

    def rhs(t, x):
        w = _speeds(t, hover, amps)[perm]
        f = qp["k_eta"] * w * w
        omega = w[1] + w[3] - w[0] - w[2]  # unused: J_p = 0
        rigid_body_rhs(x, 0, f[0], f[1], f[2], f[3], omega, dist, p, 0.0, 0.0, 0.0, dx)
        return dx.copy()

    q_b = Rotation.from_euler("ZYX", YPR0) * Rotation.from_rotvec([0.0, 0.0, alpha])
    qxyzw = q_b.as_quat()
    x = np.concatenate([X0, V0, [qxyzw[3], *qxyzw[:3]], _rz(alpha).T @ W0])
    out = [x.copy()]
    for k in range(_steps()):
        x = _rk4(rhs, x, k * DT, DT)
        x[6:10] /= np.linalg.norm(x[6:10])
        out.append(x.copy())
    return np.array(out)


def _differences(rp, qs, alpha):
    """Largest absolute differences (position, velocity, R entries, body rates), each
    quadsmc quantity mapped back into RotorPy's frames."""
    r_rp = Rotation.from_quat(rp[:, 6:10]).as_matrix()
    r_qs = Rotation.from_quat(qs[:, [7, 8, 9, 6]]).as_matrix() @ _rz(alpha).T
    w_qs = qs[:, 10:13] @ _rz(alpha).T  # w_B = Rz(alpha) w_Q, row-wise
    return {
        "position": np.abs(rp[:, 0:3] - qs[:, 0:3]).max(),
        "velocity": np.abs(rp[:, 3:6] - qs[:, 3:6]).max(),
        "attitude": np.abs(r_rp - r_qs).max(),
        "rates": np.abs(rp[:, 10:13] - w_qs).max(),
    }


@pytest.mark.parametrize("name", list(CASES))
def test_rotor_mapping_gives_rotorpys_wrench(name):
    """The mapping itself: quadsmc's rotor i sits where RotorPy's rotor perm[i] sits (hubs
    turned into frame Q by Rz(alpha)^T) and spins the same way; for random rotor speeds,
    RotorPy's body wrench (`compute_body_wrench` at rest) turned into frame Q equals
    quadsmc's thrust and moments, both from the rigid body's own right-hand side and from
    the mixer of eq. (10), to 1e-12 relative."""
    make, alpha, perm, _ = CASES[name]
    qp = make()
    perm = list(perm)
    vehicle = Multirotor(qp, aero=False)
    pp = _plant_params(qp)
    p = pp.pack()
    hubs_b = np.array([np.asarray(r, float) for r in qp["rotor_pos"].values()])
    hubs_q = hubs_b[perm] @ _rz(alpha)  # Rz(alpha)^T r, row-wise
    np.testing.assert_allclose(hubs_q, pp.arm_length * QUADSMC_HUBS, atol=1e-15)
    np.testing.assert_array_equal(np.asarray(qp["rotor_directions"], float)[perm], QUADSMC_SPINS)

    rng = np.random.default_rng(7)
    inertia = np.array([pp.inertia_x, pp.inertia_y, pp.inertia_z])
    x = np.zeros(13)
    x[6] = 1.0  # level, at rest
    dx = np.zeros(13)
    for _ in range(5):
        w = _hover_speed(qp) * rng.uniform(0.7, 1.3, 4)
        force_b, moment_b = vehicle.compute_body_wrench(np.zeros(3), w, np.zeros(3))
        moment_q = _rz(alpha).T @ moment_b
        f = qp["k_eta"] * w[perm] ** 2
        rigid_body_rhs(x, 0, f[0], f[1], f[2], f[3], 0.0, np.zeros(6), p, 0.0, 0.0, 0.0, dx)
        scale = np.abs(moment_b).max()
        np.testing.assert_allclose(dx[10:13] * inertia, moment_q, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(force_b[0:2], 0.0, atol=0)
        np.testing.assert_allclose((dx[5] + GRAVITY) * pp.mass, force_b[2], rtol=1e-12)
        u = np.zeros(4)
        mixer(f, p, u)
        np.testing.assert_allclose(u[0:3], moment_q, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(u[3], force_b[2], rtol=1e-12)


def test_stock_hummingbird_cannot_be_turned_into_quadsmcs_frame():
    """Why the hummingbird is compared with its hubs on the '+' layout: its stock X layout
    needs the 135 deg frame turn, under which its inertia gains a product of inertia
    (Iyy - Ixx)/2 = 1.5e-5 kg m^2 that quadsmc's diagonal inertia cannot represent."""
    inertia_b = np.diag([HUMMINGBIRD["Ixx"], HUMMINGBIRD["Iyy"], HUMMINGBIRD["Izz"]])
    inertia_q = _rz(3 * math.pi / 4).T @ inertia_b @ _rz(3 * math.pi / 4)
    assert abs(inertia_q[0, 1]) == pytest.approx(1.5e-5, rel=1e-9)
    inertia_cf = np.diag([CRAZYFLIE["Ixx"], CRAZYFLIE["Iyy"], CRAZYFLIE["Izz"]])
    turned = _rz(3 * math.pi / 4).T @ inertia_cf @ _rz(3 * math.pi / 4)
    np.testing.assert_allclose(turned, inertia_cf, rtol=0, atol=1e-20)


@pytest.mark.parametrize("name", list(CASES))
def test_rigid_body_agrees_with_rotorpy(name):
    """Over 2 s under the same time-varying rotor speeds, from the same non-trivial state,
    position, velocity, attitude (rotation matrices) and body rates agree to TOL_* (see the
    module docstring for the measured figures); the motion is large enough that a model
    error would show: the vehicle moves more than 2 m, turns more than 0.5 rad away from
    its initial attitude, and each body rate ranges over more than 0.2 rad/s (measured:
    crazyflie 3.4 m, 0.94 rad, rates over 0.74, 0.92, 0.55 rad/s; hummingbird 5.4 m,
    0.89 rad, 0.43, 0.28, 0.54 rad/s)."""
    _, alpha, perm, _ = CASES[name]
    vehicle_name = "crazyflie_alpha135" if name.startswith("crazyflie") else name
    rp = _rotorpy_run(vehicle_name)
    qs = _quadsmc_run(name, alpha, perm)
    diff = _differences(rp, qs, alpha)
    print(name, {k: f"{v:.1e}" for k, v in diff.items()})
    assert diff["position"] < TOL_POS
    assert diff["velocity"] < TOL_VEL
    assert diff["attitude"] < TOL_ATT
    assert diff["rates"] < TOL_RATE

    rot = Rotation.from_quat(rp[:, 6:10])
    turned = (rot * rot[0].inv()).magnitude().max()
    moved = np.linalg.norm(rp[:, 0:3] - rp[0, 0:3], axis=1).max()
    rate_ranges = np.ptp(rp[:, 10:13], axis=0)
    print(
        name,
        f"moved {moved:.2f} m, turned {turned:.2f} rad, rates ranged over "
        f"{np.round(rate_ranges, 2)} rad/s",
    )
    assert moved > 2.0
    assert turned > 0.5
    assert rate_ranges.min() > 0.2  # yaw too: the reaction moments act


@pytest.mark.parametrize("wrong", list(WRONG))
def test_wrong_mapping_disagrees(wrong):
    """The comparison discriminates: the crazyflie mapped with the X/+ turn left out, with
    every spin reversed, or with rotors 1 and 3 swapped disagrees with RotorPy by more than
    0.5 m in position, 0.5 in the rotation matrix and 0.5 rad/s in the body rates
    (measured, in that order: 6.5 m, 0.94, 1.3 rad/s; 0.61 m, 0.86, 1.1 rad/s; 8.2 m,
    0.93, 1.2 rad/s)."""
    alpha, perm = WRONG[wrong]
    rp = _rotorpy_run("crazyflie_alpha135")
    qs = _quadsmc_run("crazyflie_alpha135", alpha, perm)
    diff = _differences(rp, qs, alpha)
    print(wrong, {k: f"{v:.2g}" for k, v in diff.items()})
    assert diff["position"] > 0.5
    assert diff["attitude"] > 0.5
    assert diff["rates"] > 0.5
