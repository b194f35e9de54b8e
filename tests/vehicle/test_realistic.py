"""Realistic flight, part 1: the rigid-body plant and the actuators (issue "Realistic
flight"). Each option is off in `paper`; each is exercised here by a test that could fail."""

from __future__ import annotations

import math

import numpy as np
import pytest

import quadsmc
from conftest import OFF_BALANCE_MASS
from quadsmc.sim import engine
from quadsmc.vehicle.actuators import allocate
from quadsmc.vehicle.assembly import E
from quadsmc.vehicle.paper_model import STATE_NAMES
from quadsmc.vehicle.rigid_body import (
    euler_accelerations,
    euler_view,
    rigid_body_rhs,
    rigid_state_from_euler,
)

CALM = [f"disturbance.{i}.amplitude=0" for i in range(4)]

#: The realistic features are exercised at the 1 kHz plant step of paper-realistic (the
#: paper scenario itself runs at 0.25 ms).
KHZ = ["solver.dt=1e-3", "solver.save_every=2"]


def _rk4(f, x, dt, n):
    out = [x.copy()]
    for _ in range(n):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x.copy())
    return np.array(out)


def _free_body(p, omega_rotor=0.0):
    dist = np.zeros(6)

    def f(x):
        dx = np.zeros(13)
        rigid_body_rhs(x, 0, 0.0, 0.0, 0.0, 0.0, omega_rotor, dist, p, 0.0, 0.0, 0.0, dx)
        return dx

    return f


def _rotation(q):
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_free_rigid_body_conserves_energy_and_angular_momentum():
    """Without thrust and gravity, a tumbling body (all three axes, unequal inertias) keeps
    its rotational energy and its angular momentum in the world frame, and its quaternion
    stays a unit one: over 10 s of RK4 at 1 ms, all three to 1e-9 relative."""
    plant = quadsmc.PlantParams(gravity=0.0, rotor_inertia=0.0)
    p = plant.pack()
    x0 = rigid_state_from_euler([0.3, -0.2, 0.5, 1.0, 2.0, 3.0, 0, 0, 0, 0, 0, 0])
    x0[10:13] = (2.0, -1.5, 3.0)
    xs = _rk4(_free_body(p), x0, 1e-3, 10_000)
    inertia = np.array([plant.inertia_x, plant.inertia_y, plant.inertia_z])
    w = xs[:, 10:13]
    energy = 0.5 * np.sum(inertia * w**2, axis=1)
    h = np.array([_rotation(q) @ (inertia * wi) for q, wi in zip(xs[:, 6:10], w)])
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
    np.testing.assert_allclose(h, np.broadcast_to(h[0], h.shape), atol=1e-9 * np.linalg.norm(h[0]))
    np.testing.assert_allclose(np.linalg.norm(xs[:, 6:10], axis=1), 1.0, atol=1e-9)
    assert np.ptp(w[:, 0]) > 0.1  # the body really tumbles (the test is not trivial)


def test_rotor_gyroscopic_torque_does_no_work():
    """With a spinning rotor residual Omega the body precesses but its energy is unchanged
    (the gyroscopic torque of eq. 18 is perpendicular to the body rates)."""
    plant = quadsmc.PlantParams(gravity=0.0)
    x0 = rigid_state_from_euler([0.1, 0.2, 0.0] + [0.0] * 9)
    x0[10:13] = (1.0, -2.0, 0.5)
    free = _rk4(_free_body(plant.pack()), x0, 1e-3, 3000)
    spun = _rk4(_free_body(plant.pack(), omega_rotor=400.0), x0, 1e-3, 3000)
    inertia = np.array([plant.inertia_x, plant.inertia_y, plant.inertia_z])
    e = 0.5 * np.sum(inertia * spun[:, 10:13] ** 2, axis=1)
    np.testing.assert_allclose(e, e[0], rtol=1e-9)
    assert np.max(np.abs(spun[:, 10] - free[:, 10])) > 1e-2  # Omega changes the motion


def test_euler_view_and_its_derivatives_match_finite_differences():
    """The view's rates (v[6:12]) and accelerations (dv[6:12], what the controller's
    `measured` source reads) against central differences of the view along a tumbling,
    thrusting, drag-affected motion, to 1e-6 (differencing error at 1e-4 s)."""
    p = quadsmc.PAPER_2015.pack()
    dist = np.array([0.3, -0.2, 0.1, 0.5, 0.2, -0.1])

    def f(x):
        dx = np.zeros(13)
        rigid_body_rhs(x, 0, 1.2, 1.9, 1.5, 1.7, 30.0, dist, p, 0.1, 0.2, 0.3, dx)
        return dx

    x0 = rigid_state_from_euler([0.3, -0.4, 0.7, 2.0, 1.0, -1.0, 0.5, -0.3, 0.8, 0.4, 0.2, -0.6])
    h = 1e-4
    xs = _rk4(f, x0, h, 200)

    def view(x):
        v = np.zeros(12)
        euler_view(x, 0, v)
        return v

    views = np.array([view(x) for x in xs])
    k = 100
    v, dv = np.zeros(12), np.zeros(12)
    euler_view(xs[k], 0, v)
    euler_accelerations(xs[k], 0, f(xs[k]), v, dv)
    fd = (views[k + 1] - views[k - 1]) / (2 * h)
    np.testing.assert_allclose(v[6:12], fd[0:6], atol=1e-6)
    np.testing.assert_allclose(dv[6:12], fd[6:12], atol=1e-5)
    np.testing.assert_allclose(dv[0:6], v[6:12])


def test_euler_round_trip():
    x12 = np.array([0.3, -0.4, 0.7, 2.0, 1.0, -1.0, 0.5, -0.3, 0.8, 0.4, 0.2, -0.6])
    v = np.zeros(12)
    euler_view(rigid_state_from_euler(x12), 0, v)
    np.testing.assert_allclose(v, x12, atol=1e-12)


@pytest.fixture(scope="module")
def small_angle_pair():
    """The paper scenario's manoeuvre scaled down (0.02 rad start, 0.02 rad roll command,
    1 m climb, no disturbance), 20 s, on both plants."""
    ov = CALM + [
        "initial.roll=0.02",
        "initial.pitch=0.02",
        "initial.yaw=0.02",
        "reference.2.amplitude=0.02",
        "reference.0.amplitude=1",
        "reference.1.amplitude=-1",
        "solver.t_final=20",
    ]
    s = quadsmc.load_scenario("paper", [*KHZ, *ov])
    return (quadsmc.simulate(s), quadsmc.simulate(s.with_overrides(["dynamics.model=rigid_body"])))


def test_rigid_body_agrees_with_the_paper_model_at_small_angles(small_angle_pair):
    """Stated tolerance: for angles below 0.04 rad both models give the same twelve signals
    within 1e-4 rad on the angles (the Euler-rate coupling the paper's model drops is of
    second order: 0.04^2 = 1.6e-3 of the rates) and 1e-6 m on altitude over 20 s; x and y,
    double integrals of a thrust direction that differs at second order (the paper's drops
    the yaw: at 0.02 rad of yaw and roll, 2 % of the pitch term), within 5 % of their
    excursion over the first 5 s."""
    paper, rigid = small_angle_pair
    assert paper.ok and rigid.ok
    assert np.max(np.abs(paper["roll"])) < 0.04
    for c in ("roll", "pitch", "yaw"):
        assert np.max(np.abs(paper[c] - rigid[c])) < 1e-4, c
    assert np.max(np.abs(paper["altitude"] - rigid["altitude"])) < 1e-6
    early = paper.t <= 5.0
    for c in ("x", "y"):
        excursion = np.max(np.abs(paper[c][early]))
        assert excursion > 0.05, c  # they move: the check is not vacuous
        assert np.max(np.abs(paper[c] - rigid[c])[early]) < 0.05 * excursion, c


def test_rigid_body_run_keeps_a_valid_rotation_and_names_both_states():
    r = quadsmc.simulate(quadsmc.load_scenario("paper", [*KHZ, "dynamics.model=rigid_body"]))
    assert r.ok, r.message
    q = np.column_stack([r[f"quat_{k}"] for k in "wxyz"])
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
    assert set(STATE_NAMES) <= set(r.names) and "world_x" in r.names
    np.testing.assert_allclose(r["x"], -r["world_x"])  # the paper's x points along -x_w
    # the paper's claims survive the rigid body at these angles
    m = quadsmc.channel_metrics(r, (20.0, 30.0))
    assert m["altitude"]["rmse"] <= 0.05


def test_the_general_path_reproduces_the_ideal_paper_plant():
    """The vehicle path (actuators + model) with every actuator option off is the paper's
    plant: forcing it on the paper scenario (`OFF_BALANCE_MASS`) reproduces the fast path to
    1e-9."""
    s = quadsmc.load_scenario("paper", [*KHZ, "solver.t_final=25", OFF_BALANCE_MASS])
    fast = engine.pack(s)
    general = engine.pack(s)
    general.pp[E.ideal] = 0.0
    a, _, _ = engine.run_kernel([fast], s.solver)
    b, _, _ = engine.run_kernel([general], s.solver)
    np.testing.assert_allclose(b[0], a[0], rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------ actuators
def _alloc(u, limited=1.0, f_min=0.0, f_max=3.0, alloc=0):
    f = np.zeros(4)
    allocate(*u, quadsmc.PAPER_2015.pack(), limited, f_min, f_max, float(alloc), f)
    return f


def _torques(f):
    p = quadsmc.PAPER_2015
    return np.array(
        [
            p.arm_length * (f[2] - f[0]),
            p.arm_length * (f[1] - f[3]),
            p.moment_factor * (f[0] - f[1] + f[2] - f[3]),
            f.sum(),
        ]
    )


def test_attitude_first_allocation_keeps_torques_and_gives_up_thrust():
    p = quadsmc.PAPER_2015
    # a thrust demand above the limits with a modest roll torque: torques kept exactly,
    # thrust reduced so the largest rotor sits at its limit
    u = np.array([0.1, 0.0, 0.0, 14.0])
    f = _alloc(u)
    assert np.all(f <= 3.0 + 1e-12) and np.all(f >= -1e-12)
    np.testing.assert_allclose(_torques(f)[:3], u[:3], atol=1e-12)
    assert f.max() == pytest.approx(3.0)
    # clip does not keep the torque
    assert abs(_torques(_alloc(u, alloc=1))[0] - u[0]) > 1e-3
    # a torque too large for the range: scaled down, direction kept, range used fully
    u = np.array([2.0, 0.0, 0.0, 6.0])
    f = _alloc(u)
    assert f.min() == pytest.approx(0.0, abs=1e-12) and f.max() == pytest.approx(3.0)
    assert _torques(f)[0] == pytest.approx(p.arm_length * 3.0)
    # without limits: the mixer's inverse
    u = np.array([0.3, -0.2, 0.01, 2.0])
    np.testing.assert_allclose(_torques(_alloc(u, limited=0.0)), u, atol=1e-12)


@pytest.fixture(scope="module")
def limited_run():
    s = quadsmc.load_scenario(
        "paper",
        [
            *KHZ,
            "actuators.max_rotor_speed=600",
            "actuators.min_rotor_speed=100",
            "actuators.motor_time_constant=0.03",
            "disturbance.3.amplitude=0",
        ],
    )
    return quadsmc.simulate(s)


def test_rotor_limits_and_motor_lag(limited_run):
    """Thrust stays within [k w_min^2, k w_max^2] (never negative), and each rotor speed
    follows its command through the first-order lag: w' = (w_cmd - w)/tau, checked against
    the finite difference of the saved speeds."""
    r = limited_run
    assert r.ok, r.message
    k = quadsmc.PAPER_2015.thrust_factor
    for j in range(1, 5):
        f = r[f"thrust_{j}"]
        assert f.min() >= k * 100.0**2 - 1e-9 and f.max() <= k * 600.0**2 + 1e-9
        w = r[f"motor_speed_{j}"]
        np.testing.assert_allclose(r[f"rotor_speed_{j}"], w)
        # a first-order lag cannot move faster than the whole speed range per tau
        rate = np.abs(np.diff(w)) / np.diff(r.t)
        assert rate.max() <= (600.0 - 100.0) / 0.03 + 1e-6
    assert r["motor_speed_1"][0] == pytest.approx(
        math.sqrt(r.scenario.plant.hover_thrust / (4 * k))
    )
    m = quadsmc.channel_metrics(r, (0.0, 40.0))
    assert m["altitude"]["rmse"] < 0.05 and m["roll"]["rmse"] < 0.05


def test_a_lagging_motor_changes_the_response():
    base = quadsmc.load_scenario("paper", [*KHZ, "solver.t_final=12"])
    ideal = quadsmc.simulate(base)
    lag = quadsmc.simulate(base.with_overrides(["actuators.motor_time_constant=0.05"]))
    assert lag.ok
    assert np.max(np.abs(lag["roll"] - ideal["roll"])) > 1e-4


def test_speed_quantisation():
    s = quadsmc.load_scenario("paper", [*KHZ, "actuators.speed_quantum=2.0", "solver.t_final=5"])
    r = quadsmc.simulate(s)
    assert r.ok
    w = r["rotor_speed_1"]
    np.testing.assert_allclose(w / 2.0, np.round(w / 2.0), atol=1e-9)
    assert np.unique(np.round(w / 2.0)).size > 3


def test_paper_up_disturbance_with_non_negative_thrust_winds_up_the_integrated_control():
    """What d_z = 20 sin t does when thrust cannot go negative (rotor limits): the upward
    half of the disturbance cannot be rejected, the altitude error grows, and the paper's
    integrated control (no anti-windup) runs away: the run stops with a clear status."""
    r = quadsmc.simulate(quadsmc.load_scenario("paper", [*KHZ, "actuators.max_rotor_speed=600"]))
    assert r.status == "diverged" and "u_altitude" in r.message
    assert min(r[f"thrust_{j}"].min() for j in range(1, 5)) >= 0.0


@pytest.mark.parametrize(
    "override, expected",
    [
        ("actuators.max_rotor_speed=200", "hover thrust"),
        ("actuators.min_rotor_speed=700", "must be below actuators.max_rotor_speed"),
        ("actuators.allocation=greedy", "actuators.allocation"),
        ("dynamics.model=quaternion", "dynamics.model"),
        ("dynamics.linear_drag=[0.1, 0.1]", "three numbers"),
        ("actuators.motor_time_constant=-1", "actuators.motor_time_constant"),
    ],
)
def test_impossible_actuators_are_rejected(override, expected):
    ov = [override] if "min_rotor" not in override else [override, "actuators.max_rotor_speed=600"]
    with pytest.raises(quadsmc.ConfigError, match=expected):
        quadsmc.load_scenario("paper", [*KHZ, *ov])


# ------------------------------------------------------------------ sensors
def test_gaussian_is_standard_and_independent():
    from quadsmc.vehicle.sensors import gaussian

    a = np.array([gaussian(7, k, 0) for k in range(40_000)])
    b = np.array([gaussian(7, k, 1) for k in range(40_000)])
    c = np.array([gaussian(8, k, 0) for k in range(40_000)])
    for x in (a, b, c):
        assert abs(x.mean()) < 0.02 and abs(x.std() - 1.0) < 0.02
        assert abs(np.mean(x**4) - 3.0) < 0.15  # Gaussian kurtosis, not uniform
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.02 and abs(np.corrcoef(a, c)[0, 1]) < 0.02
    assert abs(np.corrcoef(a[1:], a[:-1])[0, 1]) < 0.02
    assert gaussian(7, 123, 0) == gaussian(7, 123, 0)


def test_noise_is_held_over_its_sample_period():
    from quadsmc.vehicle.sensors import corrupt_view

    s = quadsmc.load_scenario(
        "paper", [*KHZ, "sensors.position_noise=[0.1, 0.1, 0.1, 0.1]", "sensors.rate=100"]
    )
    pp = engine.pack(s).pp
    from quadsmc.vehicle.assembly import E

    def meas(t):
        v = np.zeros(12)
        corrupt_view(t, 0.0, pp, E.sensors, 0, v)
        return v[0]

    assert meas(0.0101) == meas(0.0199) != meas(0.0201)


@pytest.fixture(scope="module")
def biased_and_noisy():
    base = quadsmc.load_scenario("paper", [*KHZ, "solver.t_final=20"])
    bias = quadsmc.simulate(base.with_overrides(["sensors.position_bias=[0.01, 0, 0, 0.1]"]))
    noisy = [
        quadsmc.simulate(
            base.with_overrides(
                [
                    f"seed={k}",
                    "sensors.position_noise=[1e-3, 1e-3, 1e-3, 1e-2]",
                    "sensors.rate_noise=[1e-2, 1e-2, 1e-2, 1e-2]",
                ]
            )
        )
        for k in (0, 0, 1)
    ]
    return base, bias, noisy


def test_a_sensor_bias_moves_the_true_state_by_minus_the_bias(biased_and_noisy):
    """The controller tracks what it measures: a roll bias of 0.01 rad and an altitude bias
    of 0.1 m leave the true roll and altitude 0.01 rad and 0.1 m off their references once
    settled (15-20 s), to 10 %."""
    _, r, _ = biased_and_noisy
    late = r.t > 15.0
    assert np.mean(r["roll"][late] - r["ref_roll"][late]) == pytest.approx(-0.01, rel=0.1)
    assert np.mean(r["altitude"][late] - r["ref_altitude"][late]) == pytest.approx(-0.1, rel=0.1)


def test_noise_is_seeded_and_changes_the_run(biased_and_noisy):
    base, _, (a, b, c) = biased_and_noisy
    np.testing.assert_array_equal(a["roll"], b["roll"])  # same seed: the same run
    assert np.max(np.abs(a["roll"] - c["roll"])) > 1e-6  # another seed: another one
    clean = quadsmc.simulate(base)
    assert np.max(np.abs(a["roll_torque"] - clean["roll_torque"])) > 1e-6
    assert a.ok and quadsmc.channel_metrics(a, (10.0, 20.0))["roll"]["rmse"] < 5e-3


def test_sensor_rate_above_plant_rate_is_rejected():
    with pytest.raises(quadsmc.ConfigError, match="sensors.rate = 2000 Hz is above"):
        quadsmc.load_scenario("paper", [*KHZ, "sensors.rate=2000"])


# ------------------------------------------------------------------ sampled control
def _sampled(*ov, kind=None, t_final=6.0):
    s = quadsmc.load_scenario(
        "paper", [*KHZ, f"solver.t_final={t_final}", "solver.save_every=1", *ov]
    )
    if kind:
        s = s.with_controller({"kind": kind})
    r = quadsmc.simulate(s)
    assert r.ok, r.message
    return r


def test_sampled_input_is_held_between_samples():
    """At 200 Hz on a 1 kHz plant the applied input changes only at the samples (every
    5th step), and it does change there."""
    r = _sampled("control.rate=200")
    u = r["thrust"]
    changes = np.flatnonzero(np.diff(u) != 0.0) + 1
    assert changes.size > 100
    assert np.all(changes % 5 == 0)
    np.testing.assert_array_equal(r["thrust"], r["held_thrust"])


def test_sampled_controller_states_follow_the_discrete_law():
    """PID at 100 Hz: its integrator is updated by forward Euler over the sample period,
    zeta_{k+1} = zeta_k + T e_k, with e_k the error measured at sample k; the record at a
    sample instant shows the state after that sample's update."""
    r = _sampled("control.rate=100", kind="pid")
    k = np.arange(0, r.t.size - 10, 10)  # samples at every 10th step
    z = r["zeta_roll"][k]
    e = r["roll"][k] - r["ref_roll"][k]
    assert z[0] == pytest.approx(0.01 * e[0])  # zeta_0 = 0, updated at t = 0
    np.testing.assert_allclose(np.diff(z), 0.01 * e[1:], rtol=1e-9, atol=1e-15)
    # between samples the state does not move: it changes only at every 10th step
    changes = np.flatnonzero(np.diff(r["zeta_roll"]) != 0.0) + 1
    assert changes.size > 50 and np.all(changes % 10 == 0)


def test_a_computation_delay_postpones_the_input():
    """With a 2 ms delay at 500 Hz the first new input after the initial one is applied at
    T + delay = 4 ms, not at T = 2 ms."""
    r0 = _sampled("control.rate=500", t_final=0.05)
    rd = _sampled("control.rate=500", "control.delay=0.002", t_final=0.05)
    first = lambda r: r.t[np.flatnonzero(np.diff(r["roll_torque"]) != 0.0)[0] + 1]  # noqa
    assert first(r0) == pytest.approx(0.002)
    assert first(rd) == pytest.approx(0.004)


def test_fast_sampling_approaches_the_continuous_controller():
    """At the plant rate (1 kHz) the sampled proposed controller tracks like the continuous
    one: roll RMSE (10-30 s) within 10 % and altitude RMSE under d_z within a factor 2; at
    100 Hz its thrust varies more (the held sgn switching of eq. 40 at the sample rate)."""
    base = quadsmc.load_scenario("paper", KHZ)
    cont = quadsmc.simulate(base)
    fast = quadsmc.simulate(base.with_overrides(["control.rate=1000"]))
    slow = quadsmc.simulate(base.with_overrides(["control.rate=100"]))
    m = {
        k: quadsmc.channel_metrics(r, (10.0, 30.0))
        for k, r in (("c", cont), ("f", fast), ("s", slow))
    }
    assert m["f"]["roll"]["rmse"] == pytest.approx(m["c"]["roll"]["rmse"], rel=0.1)
    assert m["f"]["altitude"]["rmse"] < 2 * m["c"]["altitude"]["rmse"]
    assert m["s"]["altitude"]["control_tv"] > 3 * m["f"]["altitude"]["control_tv"]


@pytest.mark.parametrize(
    "ov, expected",
    [
        (["control.rate=300"], "must divide the plant's step rate"),
        (["control.rate=2000"], "must divide the plant's step rate"),
        (["control.rate=500", "control.delay=0.0015"], "multiple of solver.dt"),
        (["control.rate=500", "control.delay=0.003"], "at most one sample period"),
        (["control.delay=0.001"], "needs a sampled controller"),
        (["control.rate=500", "sensors.rate=250"], "at least control.rate"),
    ],
)
def test_bad_sampling_is_rejected(ov, expected):
    with pytest.raises(quadsmc.ConfigError, match=expected):
        quadsmc.load_scenario("paper", [*KHZ, *ov])


# ------------------------------------------------------------------ wind
def _wind_series(wind, seed=0, t=np.linspace(0.0, 2000.0, 200_001)):
    from quadsmc.vehicle.wind import wind_velocity

    pw = wind.pack(seed)
    return np.array([[wind_velocity(tk, pw, 0, a) for a in range(3)] for tk in t])


def test_dryden_turbulence_has_the_stated_intensity():
    """The sinusoids carry the Dryden spectrum's variance: sum a_k^2 / 2 equals sigma^2 to
    3 % on each axis (what the band 0.002-60 rad/s leaves out), and a 2000 s realisation's
    standard deviation is sigma to 15 %."""
    from quadsmc.vehicle.wind import Wind, dryden_components

    for axis in range(3):
        amp, _ = dryden_components(1.5, 50.0, 5.0, axis)
        assert np.sum(amp**2) / 2 == pytest.approx(1.5**2, rel=0.03)
    w = _wind_series(Wind(turbulence_intensity=(1.5, 1.0, 0.5)))
    np.testing.assert_allclose(w.std(axis=0), (1.5, 1.0, 0.5), rtol=0.15)
    assert np.abs(w.mean(axis=0)).max() < 0.5
    other = _wind_series(
        Wind(turbulence_intensity=(1.5, 1.0, 0.5)), seed=1, t=np.linspace(0, 10, 11)
    )
    assert np.max(np.abs(other - w[:11])) > 1e-3  # the seed draws the phases


def test_one_cosine_gust_shape():
    from quadsmc.vehicle.wind import Wind

    t = np.array([0.0, 4.999, 5.0, 5.5, 6.0, 6.5, 7.0, 7.001])
    w = _wind_series(Wind(gust_amplitude=(0.0, 4.0, -2.0), gust_start=5.0, gust_length=2.0), t=t)
    np.testing.assert_allclose(w[:, 1], [0, 0, 0, 2, 4, 2, 0, 0], atol=1e-12)
    np.testing.assert_allclose(w[:, 2], -0.5 * w[:, 1], atol=1e-12)


def test_constant_wind_acts_through_drag():
    """A 3 m/s wind along x on a vehicle with drag D = 0.25 N s/m: the disturbance on x is
    D w / m, and with nothing holding position the vehicle drifts at the wind's speed
    (time constant m / D = 2.6 s)."""
    s = quadsmc.load_scenario(
        "paper",
        KHZ
        + CALM
        + ["dynamics.linear_drag=[0.25, 0.25, 0.25]", "wind.mean=[3, 0, 0]", "solver.t_final=20"],
    )
    r = quadsmc.simulate(s)
    assert r.ok
    np.testing.assert_allclose(r["dist_x"], 0.25 * 3.0 / s.plant.mass)
    assert r["x_rate"][-1] == pytest.approx(3.0, abs=0.02)


def test_wind_without_drag_is_rejected():
    with pytest.raises(quadsmc.ConfigError, match="acts through drag"):
        quadsmc.load_scenario("paper", [*KHZ, "wind.mean=[3, 0, 0]"])


# ------------------------------------------------------------------ anti-windup, scenario
#: paper-realistic with the paper's law where the scenario has flight-ready defaults.
PAPER_LAW = [
    "controller.acceleration_source=measured",
    "controller.adaptation_saturation=integrate",
]


def test_anti_windup_lets_the_paper_controller_survive_non_negative_thrust():
    """With the rotors' limits as thrust bounds (idle 50 rad/s, full 450 rad/s) the paper's
    d_z still lifts the vehicle (tens of metres: the upward half cannot be rejected) but
    nothing winds up: the thrust output stays within its bounds and the altitude is back
    on its reference (|e| < 0.1 m) over the last 4 s; without anti-windup the same run
    diverges (test above). The paper's law throughout: true accelerations (A1) and eq.
    (42) integrating at the bounds (paper-realistic's own defaults are tested in
    tests/vehicle/test_realistic_flight.py)."""
    r = quadsmc.simulate(quadsmc.load_scenario("paper-realistic", PAPER_LAW))
    assert r.ok, r.message
    ctrl = r.scenario.controller
    assert r["thrust"].min() >= ctrl.thrust_min - 1e-12
    assert r["thrust"].max() <= ctrl.thrust_max + 1e-12
    m = quadsmc.channel_metrics(r, (20.0, 30.0))
    assert m["altitude"]["max_abs_error"] > 5.0  # the limitation is real
    late = r.t > 36.0
    assert np.max(np.abs(r["altitude"][late] - r["ref_altitude"][late])) < 0.1
    assert quadsmc.channel_metrics(r, (10.0, 30.0))["roll"]["rmse"] < 5e-3


def test_gust_scenario_shows_the_gust_and_holds_hover():
    """Against the same run without the gust (same seed, same turbulence): identical until
    the gust starts at 8 s; then the lateral gust pushes the vehicle sideways (y rate
    changes by the drag impulse, ~1 m/s) and, through the centre-of-pressure lever, moves
    roll; the attitude loop rejects it (the change stays below 5e-3 rad with the
    observer's accelerations, below 1e-3 with the true ones of A1: the observer's lag is
    what the gust gets through) and altitude holds within 5 cm of its reference from 4 s
    on."""
    r = quadsmc.simulate(quadsmc.load_scenario("gust"))
    calm = quadsmc.simulate(quadsmc.load_scenario("gust", ["wind.gust_amplitude=[0, 0, 0]"]))
    assert r.ok and calm.ok
    before = r.t < 8.0
    np.testing.assert_array_equal(r["roll"][before], calm["roll"][before])
    d_roll = np.abs(r["roll"] - calm["roll"])[(r.t > 8.0) & (r.t < 11.0)]
    assert 1e-6 < np.max(d_roll) < 5e-3
    a1 = ["controller.acceleration_source=measured"]
    r1 = quadsmc.simulate(quadsmc.load_scenario("gust", a1))
    calm1 = quadsmc.simulate(quadsmc.load_scenario("gust", [*a1, "wind.gust_amplitude=[0, 0, 0]"]))
    assert np.max(np.abs(r1["roll"] - calm1["roll"])[(r.t > 8.0) & (r.t < 11.0)]) < 1e-3
    d_vy = (r["y_rate"] - calm["y_rate"])[np.searchsorted(r.t, 10.5)]
    assert 0.5 < abs(d_vy) < 3.0
    late = r.t > 4.0
    assert np.max(np.abs(r["altitude"][late] - r["ref_altitude"][late])) < 0.05


# ------------------------------------------------------------------ position control
@pytest.fixture(scope="module")
def figure_eight():
    r = quadsmc.simulate(quadsmc.load_scenario("figure-eight"))
    assert r.ok, r.message
    return r


def test_figure_eight_is_tracked(figure_eight):
    """The realistic figure-eight (rigid body, rotor limits, noise, 500 Hz): horizontal
    position RMSE below 0.3 m and never more than 1 m off the path (the path spans 4 m x 2
    m); the inner loop tracks the outer loop's commands within 0.01 rad RMSE on roll and
    pitch and holds altitude within 0.01 m RMSE."""
    from quadsmc.metrics.formulas import position_metrics

    r = figure_eight
    p = position_metrics(r, (5.0, 50.0))
    assert p["rmse"] < 0.3 and p["max_abs_error"] < 1.0
    assert np.ptp(r["x"]) > 3.5 and np.ptp(r["y"]) > 1.7  # it really flies the eight
    m = quadsmc.channel_metrics(r, (5.0, 50.0))
    assert m["roll"]["rmse"] < 0.01 and m["pitch"]["rmse"] < 0.01
    assert m["altitude"]["rmse"] < 0.01


def test_command_filter_gives_consistent_derivatives(figure_eight):
    """The outer loop's roll and pitch references come from the fourth-order command filter
    with their derivatives: each derivative equals the finite difference of the one below
    (central differences at 2 ms), so the inner controller's mu'' (eq. 28) is exact."""
    r = figure_eight
    h = r.t[1] - r.t[0]
    for c in ("roll", "pitch"):
        for lo, hi in (("", "_d1"), ("_d1", "_d2"), ("_d2", "_d3")):
            fd = np.gradient(r[f"ref_{c}{lo}"], h)
            ref = r[f"ref_{c}{hi}"]
            scale = np.max(np.abs(ref))
            assert scale > 0
            np.testing.assert_allclose(fd[5:-5], ref[5:-5], atol=0.02 * scale)


def test_tilt_commands_are_limited():
    s = quadsmc.load_scenario("figure-eight", ["reference.1.amplitude=20", "position.max_tilt=0.2"])
    r = quadsmc.simulate(s)
    assert r.ok, r.message
    assert np.max(np.abs(r["ref_pitch"])) <= 0.2 + 1e-9
    assert np.max(np.abs(r["ref_pitch"])) > 0.19  # the limit is reached


def test_position_loop_takes_over_roll_and_pitch_references():
    with pytest.raises(quadsmc.ConfigError, match="come from the position loop"):
        quadsmc.load_scenario("paper", [*KHZ, "position.enabled=true"])


@pytest.mark.slow
def test_run_of_a_sampled_noisy_scenario_writes_its_report(tmp_path):
    """`quadsmc run` on a sampled, noisy scenario: the step study leaves out the steps its
    rates cannot carry, the scipy cross-check is skipped (scipy cannot take the discrete
    updates), and the report states the horizontal tracking."""
    from conftest import run_cli

    rc, _, err = run_cli(
        [
            "run",
            "figure-eight",
            "--out",
            str(tmp_path),
            "--set",
            "solver.t_final=12",
            "--set",
            "report.metrics_window=[5.0, 12.0]",
        ]
    )
    assert rc == 0, err
    text = (tmp_path / "report.md").read_text()
    assert "Horizontal position (x, y against their references): RMSE" in text
    assert "## Step-size study" in text and "Cross-check against scipy" not in text
    with pytest.raises(ValueError, match="only the compiled rk4 engine"):
        quadsmc.simulate(quadsmc.load_scenario("figure-eight"), method="RK45")


# ------------------------------------------------------------------ animation
@pytest.mark.slow
def test_animate_writes_a_playable_file_and_a_frame(tmp_path):
    """`quadsmc animate` on a saved run: a GIF (or MP4 with ffmpeg) with the requested
    number of frames that are not all alike, and a single non-blank PNG frame."""
    from PIL import Image

    from conftest import run_cli

    run = tmp_path / "run"
    rc, _, err = run_cli(
        ["run", "figure-eight", "--out", str(run), "--quick", "--set", "solver.t_final=8"]
    )
    assert rc == 0, err
    rc, _, err = run_cli(
        ["animate", str(run), "--out", str(tmp_path / "a.gif"), "--max-frames", "12"]
    )
    assert rc == 0, err
    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames >= 10
        im.seek(0)
        first = np.asarray(im.convert("L"), dtype=float)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("L"), dtype=float)
    assert np.abs(first - last).mean() > 0.01  # the vehicle moves between frames
    rc, _, err = run_cli(["animate", str(run), "--frame", "6", "--out", str(tmp_path / "f.png")])
    assert rc == 0, err
    with Image.open(tmp_path / "f.png") as im:
        px = np.asarray(im.convert("L"), dtype=float)
    assert px.std() > 5.0  # not blank
    rc, _, err = run_cli(["animate", str(run), "--out", str(tmp_path / "a.avi")])
    assert rc == 2 and ".mp4 or .gif" in err


# ------------------------------------------------------------------ review follow-ups
def test_every_rk4_stage_of_a_step_sees_the_same_noise_sample():
    """With a new draw every step (the default), the stages at t_n, t_n + dt/2 and
    t_n + dt of one step all measure with step n's sample (the step start is what the
    kernel keys the noise on), not the last stage with step n+1's."""
    from quadsmc.sim import scalar as kernel
    from quadsmc.sim.scalar import N_GENERAL, W

    s = quadsmc.load_scenario("paper", [*KHZ, "sensors.position_noise=[0.1, 0.1, 0.1, 0.1]"])
    p = engine.pack(s)
    seen = []
    for t in (0.005, 0.0055, 0.006):
        gw = np.zeros(N_GENERAL)
        kernel.closed_loop_rhs(
            t,
            0.005,  # the step's start: the sensors' sample instant
            p.y0.copy(),
            p.cid,
            p.pp,
            p.cp,
            p.rtab,
            p.dtab,
            0,
            np.zeros(24),
            np.zeros(4),
            np.zeros(4),
            np.zeros(6),
            np.zeros(3),
            np.zeros(16),
            np.zeros(8),
            np.zeros(kernel.MAX_DIAG),
            gw,
            np.zeros(p.y0.size),
        )
        seen.append(gw[W.controller_view])
    assert seen[0] == seen[1] == seen[2] != p.y0[0]


def test_wind_torque_sign_and_air_relative_velocity():
    """A lateral wind +w_y (paper axes) on drag acting h above the centre of mass: the force
    pushes along +y, and the torque h e_z x F, with body x along -x of the paper's axes,
    is a positive roll acceleration h D_y w_y / I_x; it vanishes once the vehicle moves with
    the air. On the rigid body the wind pushes the vehicle along +y too."""
    from quadsmc.vehicle.assembly import add_wind

    s = quadsmc.load_scenario(
        "paper",
        [
            *KHZ,
            "dynamics.linear_drag=[0.2, 0.3, 0.4]",
            "wind.mean=[0, 4, 0]",
            "wind.pressure_height=0.05",
        ],
    )
    pp = engine.pack(s).pp
    p = s.plant
    for vy, roll in ((0.0, 0.05 * 0.3 * 4.0 / p.inertia_x), (4.0, 0.0)):
        v = np.zeros(12)
        v[11] = vy
        dist = np.zeros(6)
        add_wind(1.0, pp, v, dist)
        assert dist[5] == pytest.approx(0.3 * 4.0 / p.mass)
        assert dist[0] == pytest.approx(roll, abs=1e-12)
        assert dist[1] == 0.0
    rb = quadsmc.simulate(
        s.with_overrides(["dynamics.model=rigid_body", "solver.t_final=3"] + CALM)
    )
    assert rb.ok and rb["y_rate"][-1] > 1.0


def test_dryden_intensity_holds_across_scales_and_airspeeds():
    from quadsmc.vehicle.wind import dryden_components

    for scale, speed in ((1.0, 20.0), (50.0, 5.0), (200.0, 1.0), (530.0, 0.5)):
        for axis in range(3):
            amp, _ = dryden_components(2.0, scale, speed, axis)
            assert np.sum(amp**2) / 2 == pytest.approx(4.0, rel=0.03), (scale, speed, axis)


def _yaw_step_scenario(model):
    raw = dict(
        quadsmc.load_scenario(
            "figure-eight", [f"dynamics.model={model}", "solver.t_final=25"]
        ).source
    )
    raw["reference"] = [
        {
            "channel": "altitude",
            "kind": "smooth_step",
            "amplitude": 5.0,
            "t_start": 1.0,
            "duration": 3.0,
        },
        {"channel": "x", "kind": "smooth_step", "amplitude": 2.0, "t_start": 5.0, "duration": 3.0},
        {
            "channel": "yaw",
            "kind": "smooth_step",
            "amplitude": 1.2,
            "t_start": 1.0,
            "duration": 2.0,
        },
    ]
    return quadsmc.Scenario.from_dict(raw)


@pytest.mark.parametrize("model", ["paper", "rigid_body"])
def test_position_step_with_yaw_on_both_plants(model):
    """A 2 m step in x while yaw is held at 1.2 rad: on the rigid body the tilt mapping turns
    with the yaw, on the paper model (eq. 16 has no yaw) it must not; either way the vehicle
    ends within 5 cm of (2, 0) and y stays within 0.5 m (the initial 0.1 rad attitude drifts
    it a little; the wrong mapping took it 9 m off)."""
    r = quadsmc.simulate(_yaw_step_scenario(model))
    assert r.ok, r.message
    assert abs(r["x"][-1] - 2.0) < 0.05 and abs(r["y"][-1]) < 0.05
    assert np.max(np.abs(r["y"])) < 0.5


@pytest.mark.parametrize(
    "ov, expected",
    [
        (["actuators.min_rotor_speed=100"], "needs a finite actuators.max_rotor_speed"),
        (["controller.thrust_min=10", "controller.thrust_max=1"], "must bracket"),
        (["controller.thrust_max=5"], "must bracket"),
        (["sensors.horizontal_noise=0.1"], "only affects the position loop"),
    ],
)
def test_inconsistent_realistic_options_are_rejected(ov, expected):
    with pytest.raises(quadsmc.ConfigError, match=expected):
        quadsmc.load_scenario("paper", [*KHZ, *ov])


def test_quantised_command_stays_within_the_rotor_limit():
    s = quadsmc.load_scenario(
        "paper",
        [
            *KHZ,
            "actuators.max_rotor_speed=452",
            "actuators.speed_quantum=7",
            "solver.t_final=8",
            "disturbance.3.amplitude=0",
        ],
    )
    r = quadsmc.simulate(s)
    assert r.ok
    for j in range(1, 5):
        assert r[f"rotor_speed_{j}"].max() <= 452.0 + 1e-9


def test_x_references_need_the_position_loop():
    raw = dict(quadsmc.load_scenario("paper", KHZ).source)
    raw["reference"] = list(raw["reference"]) + [
        {"channel": "x", "kind": "constant", "amplitude": 1.0}
    ]
    with pytest.raises(quadsmc.ConfigError, match="needs the position loop"):
        quadsmc.Scenario.from_dict(raw)


def test_min_jerk_segment_and_its_derivatives():
    """The quintic minimum-jerk step: rest to rest in `duration`, its derivatives equal the
    finite differences of the one below, peak velocity 1.875 amplitude / duration, and it
    flies a waypoint sequence in x on the position loop."""
    from quadsmc.inputs.references import ReferenceTerm, evaluate_reference

    term = ReferenceTerm("x", "min_jerk_step", 2.0, 1.0, duration=2.0)
    t = np.linspace(0.0, 4.0, 40_001)
    r = evaluate_reference([term], t)[:, 4, :]
    assert r[0, 0] == 0.0 and r[-1, 0] == pytest.approx(2.0)
    assert np.max(r[:, 1]) == pytest.approx(1.875 * 2.0 / 2.0, rel=1e-6)
    h = t[1] - t[0]
    ends = (np.abs(t - 1.0) < 3 * h) | (np.abs(t - 3.0) < 3 * h)  # where the jerk jumps
    keep = ~ends
    keep[:5] = keep[-5:] = False
    for k in range(3):
        np.testing.assert_allclose(
            np.gradient(r[:, k], h)[keep],
            r[keep, k + 1],
            atol=1e-3 * np.max(np.abs(r[:, k + 1])) + 1e-6,
        )
    raw = dict(quadsmc.load_scenario("figure-eight", ["solver.t_final=20"]).source)
    raw["reference"] = [
        raw["reference"][0],
        {
            "channel": "x",
            "kind": "min_jerk_step",
            "amplitude": 1.5,
            "t_start": 5.0,
            "duration": 4.0,
        },
        {
            "channel": "y",
            "kind": "min_jerk_step",
            "amplitude": 1.0,
            "t_start": 10.0,
            "duration": 4.0,
        },
    ]
    run = quadsmc.simulate(quadsmc.Scenario.from_dict(raw))
    assert run.ok and abs(run["x"][-1] - 1.5) < 0.05 and abs(run["y"][-1] - 1.0) < 0.05


def test_a_tumbling_rigid_body_is_a_diverged_run():
    """With the default differentiator bound, the estimated source loses the realistic
    vehicle when d_z switches off with the rotors saturated: roll passes the attitude limit,
    which the rigid body does not stop at by itself, so the result must say so."""
    limit = 1.2
    r = quadsmc.simulate(
        quadsmc.load_scenario(
            "paper-realistic",
            ["controller.acceleration_source=estimated", f"solver.attitude_limit={limit}"],
        )
    )
    assert r.status == "diverged"
    assert "exceeded solver.attitude_limit 1.2 rad" in r.message and "tumbled" in r.message
    assert np.all(np.abs(r["roll"]) <= limit) and np.all(np.abs(r["pitch"]) <= limit)
    t_fail = float(r.message.split("t = ")[1].split(" s")[0])
    assert 30.0 < t_fail < 40.0 and r.t[-1] < t_fail
    # the same vehicle with the plant's true acceleration keeps its attitude: not flagged
    ok = quadsmc.simulate(
        quadsmc.load_scenario("paper-realistic", [f"solver.attitude_limit={limit}"])
    )
    assert ok.status == "ok" and np.max(np.abs(ok["roll"])) < limit
