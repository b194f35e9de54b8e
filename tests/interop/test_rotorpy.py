"""The RotorPy adapter: conversions against RotorPy's own conventions, the discrete update
rule, bad input, and flights in RotorPy's own Environment (hummingbird, RotorPy's default
100 Hz simulation rate)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from rotorpy.trajectories.circular_traj import ThreeDCircularTraj  # noqa: E402
from rotorpy.trajectories.hover_traj import HoverTraj  # noqa: E402
from rotorpy.vehicles.hummingbird_params import quad_params as HUMMINGBIRD  # noqa: E402
from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from quadsmc import ConfigError  # noqa: E402
from quadsmc.inputs.disturbances import pack_disturbances  # noqa: E402
from quadsmc.interop.python_control import controller_rates, plant_derivative  # noqa: E402
from quadsmc.interop.rotorpy_adapter import (  # noqa: E402
    RotorPyController,
    fly,
    require_rotorpy,
    rotorpy_quad_params,
)
from quadsmc.interop.rotorpy_frames import (
    euler_state,
    hover_state,
    motor_speeds,  # noqa: E402
    plant_params_from_rotorpy,
    reference_vector,
)
from quadsmc.vehicle.paper_model import CHANNELS  # noqa: E402

SIM_RATE = 100  # RotorPy's default


# ---- conversions ------------------------------------------------------------------------
def test_quaternion_to_euler_angles_and_rates():
    """A rotation built by scipy from Z-Y-X angles (yaw 0.7, pitch -0.3, roll 0.4 rad) comes
    back as those angles; the Euler rates equal the finite difference of the angles along
    the body-rate motion R' = R [w]x; position and velocity map to the paper's axes."""
    roll, pitch, yaw = 0.4, -0.3, 0.7
    rot = Rotation.from_euler("ZYX", [yaw, pitch, roll])
    w = np.array([0.5, -0.2, 0.3])
    state = {
        "x": np.array([1.0, 2.0, 3.0]),
        "v": np.array([0.1, -0.2, 0.3]),
        "q": rot.as_quat(),
        "w": w,
    }
    x = euler_state(state)
    np.testing.assert_allclose(x[0:3], [roll, pitch, yaw], atol=1e-12)
    np.testing.assert_allclose(x[3:6], [3.0, -1.0, -2.0])
    np.testing.assert_allclose(x[9:12], [0.3, -0.1, 0.2])
    h = 1e-6
    later = rot * Rotation.from_rotvec(w * h)  # body rates act in the body frame
    angles = lambda r: r.as_euler("ZYX")[::-1]  # noqa: E731
    np.testing.assert_allclose(x[6:9], (angles(later) - angles(rot)) / h, rtol=1e-5)


def test_input_round_trip_through_rotorpys_forward_map():
    """Thrust and moments -> motor speeds -> RotorPy's own body wrench (its Multirotor at
    rest) gives back the thrust and moments."""
    vehicle = Multirotor(HUMMINGBIRD, aero=False)
    rng = np.random.default_rng(1)
    for _ in range(5):
        u = np.concatenate([rng.uniform(-0.05, 0.05, 3), [rng.uniform(3.0, 8.0)]])
        thrusts, speeds = motor_speeds(u, HUMMINGBIRD)
        assert np.all(thrusts > 0.0)
        force, moment = vehicle.compute_body_wrench(np.zeros(3), speeds, np.zeros(3))
        np.testing.assert_allclose(force, [0.0, 0.0, u[3]], atol=1e-12)
        np.testing.assert_allclose(moment, u[0:3], atol=1e-12)


def test_design_model_and_reference_from_rotorpy():
    p = plant_params_from_rotorpy(HUMMINGBIRD)
    assert (p.mass, p.inertia_x, p.inertia_z) == (0.5, 3.65e-3, 7.03e-3)
    assert p.thrust_factor == 5.57e-6 and p.drag_factor == 1.36e-7
    assert p.arm_length == pytest.approx(0.17) and p.rotor_inertia == 0.0
    ref = reference_vector(ThreeDCircularTraj().update(0.3))
    flat = ThreeDCircularTraj().update(0.3)
    np.testing.assert_allclose(
        ref[12:16], [flat[k][2] for k in ("x", "x_dot", "x_ddot", "x_dddot")]
    )
    np.testing.assert_allclose(
        ref[16:20], [-flat[k][0] for k in ("x", "x_dot", "x_ddot", "x_dddot")]
    )


# ---- the discrete rule ------------------------------------------------------------------
def test_states_advance_by_forward_euler_over_the_elapsed_time():
    """z(t0 + h) = z(t0) + h f(t0): the derivative of the first call, scaled by the time
    the second call says has passed; a repeated time changes nothing; an earlier time
    starts a new flight."""
    state = hover_state(HUMMINGBIRD, position=(0.2, -0.1, 0.0), roll=0.05)
    flat = HoverTraj().update(0.0)
    increments = []
    for h in (0.01, 0.02):
        ctrl = RotorPyController(HUMMINGBIRD)
        first = ctrl.update(0.0, state, flat)
        z0 = np.array(list(ctrl.states.values()))
        again = ctrl.update(0.0, state, flat)
        assert np.array_equal(np.array(list(ctrl.states.values())), z0)
        assert np.array_equal(first["cmd_motor_speeds"], again["cmd_motor_speeds"])
        ctrl.update(h, state, flat)
        increments.append(np.array(list(ctrl.states.values())) - z0)
        restarted = ctrl.update(0.0, state, flat)
        assert np.array_equal(restarted["cmd_motor_speeds"], first["cmd_motor_speeds"])
    assert np.max(np.abs(increments[0])) > 0.0
    np.testing.assert_allclose(increments[1], 2.0 * increments[0], rtol=1e-12, atol=1e-15)


def test_first_step_is_the_compiled_derivative_at_the_first_call():
    """The controller's states after the second call are z0 + h dz0, with dz0 the compiled
    derivative (quadsmc.interop.controller_rates) at the first call's view, reference and
    design-model acceleration (the ``difference`` source has no difference yet)."""
    state = hover_state(HUMMINGBIRD, position=(0.2, -0.1, 0.0), roll=0.05)
    flat = HoverTraj().update(0.0)
    ctrl = RotorPyController(HUMMINGBIRD)
    ctrl.update(0.0, state, flat)
    n = len(ctrl.controller.state_labels)
    z0 = np.array(list(ctrl.states.values()))[:n]
    x = euler_state(state)
    ref = reference_vector(flat)  # the command filters start at 0, as ref[0:8]
    u = np.array([ctrl.states[f"u_{c}"] for c in CHANNELS])  # the integrated control
    acc = plant_derivative(0.0, x, u, ctrl.model.pack(), pack_disturbances([]))[6:10]
    dz = controller_rates(
        ctrl.controller.kernel_id, 0.0, x, z0, ref, ctrl.controller.pack(ctrl.model), acc
    )
    ctrl.update(0.01, state, flat)
    np.testing.assert_allclose(
        np.array(list(ctrl.states.values()))[:n], z0 + 0.01 * dz, rtol=1e-12, atol=1e-15
    )


def test_yaw_error_is_taken_on_the_references_branch():
    """Reference yaw pi - 0.01 and measured yaw -pi + 0.01 are 0.02 rad apart, as reference
    0 and measured 0.02 are: the same yaw moment after one step."""
    moments = []
    for ref_yaw, yaw in ((np.pi - 0.01, -np.pi + 0.01), (0.0, 0.02)):
        ctrl = RotorPyController(HUMMINGBIRD)
        state = hover_state(HUMMINGBIRD, yaw=yaw)
        flat = HoverTraj().update(0.0) | {"yaw": ref_yaw}
        ctrl.update(0.0, state, flat)
        moments.append(ctrl.update(0.01, state, flat)["cmd_moment"][2])
    assert moments[0] != 0.0
    assert moments[0] == pytest.approx(moments[1], rel=1e-6)


# ---- bad input --------------------------------------------------------------------------
def test_bad_input_names_the_field():
    with pytest.raises(ConfigError, match="unknown controller 'nope'.*asotbsmc"):
        RotorPyController(HUMMINGBIRD, controller="nope")
    qp = {k: v for k, v in HUMMINGBIRD.items() if k != "k_eta"}
    with pytest.raises(ValueError, match="quad_params is missing 'k_eta'"):
        RotorPyController(qp)
    with pytest.raises(ConfigError, match="controller.alpha"):
        RotorPyController(HUMMINGBIRD, gains={"alpha": [1.0, 2.0]})
    with pytest.raises(ConfigError, match="tuning = 'fast'"):
        RotorPyController(HUMMINGBIRD, tuning="fast")
    with pytest.raises(ValueError, match="flat_output is missing 'x_dddot'"):
        RotorPyController(HUMMINGBIRD).update(
            0.0,
            hover_state(HUMMINGBIRD),
            {
                "x": np.zeros(3),
                "x_dot": np.zeros(3),
                "x_ddot": np.zeros(3),
                "yaw": 0.0,
                "yaw_dot": 0.0,
            },
        )


def test_missing_rotorpy_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "rotorpy", None)
    with pytest.raises(ImportError, match="pip install rotorpy"):
        require_rotorpy()


# ---- flights in RotorPy -------------------------------------------------------------------
#: the `rotorpy` tuning's critically damped 5 rad/s error dynamics; the paper's kappa = 1
#: left 0.041 m after 5 s (a -0.1 rad/s pole in roll)
HOVER_SETTLE_S, HOVER_BOUND_M = 5.0, 0.025
CIRCLE_SKIP_S, CIRCLE_RMSE_M = 2.0, 0.06


def test_hover_from_an_offset_position_and_the_papers_initial_attitude():
    """From rest 0.1 m off in x and y, 0.05 m in z, at the paper's initial attitude
    (roll = pitch = yaw = 0.1 rad): after 5 s the position error stays below 0.025 m and the
    attitude within 0.01 rad; the tilt never exceeds its start."""
    start = hover_state(HUMMINGBIRD, position=(0.1, -0.1, 0.05), roll=0.1, pitch=0.1, yaw=0.1)
    r = fly(HoverTraj(), start, 6.0, HUMMINGBIRD, SIM_RATE)
    assert r["exit"].name == "TIMEOUT"
    t = r["time"]
    err = np.linalg.norm(r["state"]["x"] - r["flat"]["x"], axis=1)
    angles = np.abs(Rotation.from_quat(r["state"]["q"]).as_euler("ZYX"))
    late = t >= HOVER_SETTLE_S
    assert err[late].max() < HOVER_BOUND_M, err[late].max()
    assert angles[late].max() < 0.01, angles[late].max()
    assert angles[:, 1:].max() <= 0.1 + 1e-3


@pytest.mark.slow
def test_follows_rotorpys_circular_trajectory():
    """RotorPy's ThreeDCircularTraj as it comes (1 m radius, 0.2 Hz in x, y and z), from
    rest at its start: position RMSE after the first 2 s below 0.06 m."""
    r = fly(ThreeDCircularTraj(), None, 6.0, HUMMINGBIRD, SIM_RATE)
    assert r["exit"].name == "TIMEOUT"
    late = r["time"] >= CIRCLE_SKIP_S
    err = r["state"]["x"][late] - r["flat"]["x"][late]
    rmse = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    assert rmse < CIRCLE_RMSE_M, rmse
    # the path is really flown, not approached from the centre
    assert np.ptp(r["state"]["x"][late, 2]) > 1.5


@pytest.mark.slow
def test_the_crazyflie_tuning_hovers_rotorpys_crazyflie():
    """RotorPy's Crazyflie (72 ms motors) at 500 Hz with ``tuning="crazyflie"`` (docs/gains.md's
    procedure): after 5 s of the hover flight the position error is below 0.05 m and the
    attitude within 0.03 rad (docs/rotorpy.md: 0.027 m, 0.016 rad)."""
    qp = rotorpy_quad_params("crazyflie")
    start = hover_state(qp, position=(0.1, -0.1, 0.05), roll=0.1, pitch=0.1, yaw=0.1)
    r = fly(HoverTraj(), start, 6.0, qp, 500.0, tuning="crazyflie")
    assert r["exit"].name == "TIMEOUT"
    late = r["time"] >= HOVER_SETTLE_S
    err = np.linalg.norm(r["state"]["x"] - r["flat"]["x"], axis=1)[late]
    angles = np.abs(Rotation.from_quat(r["state"]["q"][late]).as_euler("ZYX"))
    assert err.max() < 0.05, err.max()
    assert angles.max() < 0.03, angles.max()
