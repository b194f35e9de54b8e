"""The quadrotor model (eqs. 10, 16-20), disturbances (eqs. 62-63) and references."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import quadsmc
from quadsmc import PAPER_2015
from quadsmc.inputs.disturbances import DisturbanceTerm, evaluate_disturbance
from quadsmc.inputs.references import ReferenceTerm, evaluate_reference
from quadsmc.vehicle import paper_model as plant

RNG_SEED = 20150601


def rhs(x, u, dist, params):
    """dx/dt (12,) of the compiled plant model for state x, input u, disturbance dist."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    trig = np.empty(4)
    plant.attitude_trig(x, trig)
    dx = np.empty(12)
    plant.plant_rhs(
        x,
        np.ascontiguousarray(u, dtype=np.float64),
        np.ascontiguousarray(dist, dtype=np.float64),
        params.pack(),
        trig,
        dx,
    )
    return dx


def mix(f, params):
    """Generalised input (tau_phi, tau_theta, tau_psi, T) of eq. (10) from thrusts f."""
    return plant.generalised_input(f, params)


def unmix(u, params):
    """Rotor thrusts from the generalised input (inverse of eq. 10)."""
    return plant.rotor_thrusts(u, params)


def _random_inputs(rng, n):
    """Generalised inputs around hover: torques up to 0.05 N m, thrust 2-12 N."""
    u = rng.uniform(-0.05, 0.05, (n, 4))
    u[:, 3] = rng.uniform(2.0, 12.0, n)
    return u


def _random_states(rng, n):
    x = np.zeros((n, 12))
    x[:, 0:2] = rng.uniform(-0.6, 0.6, (n, 2))
    x[:, 2] = rng.uniform(-math.pi, math.pi, n)
    x[:, 3:6] = rng.uniform(-5, 5, (n, 3))
    x[:, 6:12] = rng.uniform(-3, 3, (n, 6))
    return x


# --------------------------------------------------------------------------- 9. mixer
def test_mixer_inverse_round_trip():
    """Eq. (10) is invertible: mixer(mixer_inverse(u)) = u and
    mixer_inverse(mixer(f)) = f for random inputs and thrusts (to 1e-12 relative),
    through the kernel's functions and the array functions rotor_thrusts /
    generalised_input alike."""
    rng = np.random.default_rng(RNG_SEED)
    U = _random_inputs(rng, 200)
    F = rng.uniform(-1.0, 4.0, (200, 4))
    for u, f in zip(U, F):
        np.testing.assert_allclose(mix(unmix(u, PAPER_2015), PAPER_2015), u, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(unmix(mix(f, PAPER_2015), PAPER_2015), f, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(
        plant.generalised_input(plant.rotor_thrusts(U, PAPER_2015), PAPER_2015),
        U,
        rtol=1e-12,
        atol=1e-14,
    )
    np.testing.assert_allclose(
        plant.rotor_thrusts(U, PAPER_2015), np.array([unmix(u, PAPER_2015) for u in U]), rtol=1e-12
    )


def test_mixer_matrix_of_eq10():
    """The mixer is the matrix of eq. (10) (erratum E2), column by column for unit rotor
    thrusts: T = f1+f2+f3+f4, tau_phi = l (f3 - f1), tau_theta = l (f2 - f4),
    tau_psi = c (f1 - f2 + f3 - f4), with c = drag_factor / thrust_factor."""
    p = PAPER_2015
    l, c = p.arm_length, p.drag_factor / p.thrust_factor
    assert c == pytest.approx(p.moment_factor, rel=1e-15)
    expected = np.array(
        [
            [-l, 0.0, l, 0.0],  # tau_phi
            [0.0, l, 0.0, -l],  # tau_theta
            [c, -c, c, -c],  # tau_psi
            [1.0, 1.0, 1.0, 1.0],
        ]
    )  # T
    got = np.column_stack([mix(np.eye(4)[j], p) for j in range(4)])
    np.testing.assert_allclose(got, expected, rtol=1e-15, atol=0.0)
    np.testing.assert_allclose(plant.generalised_input(np.eye(4), p), expected.T, rtol=1e-15)


def test_mixer_follows_the_parameters():
    """The arm length and the drag/thrust ratio of eq. (10) are the plant's, not
    constants: doubling l doubles the roll and pitch rows, doubling the drag factor
    doubles the yaw row."""
    p2 = replace(
        PAPER_2015, arm_length=2 * PAPER_2015.arm_length, drag_factor=2 * PAPER_2015.drag_factor
    )
    f = np.array([1.0, 2.0, 3.5, 0.5])
    a, b = mix(f, PAPER_2015), mix(f, p2)
    np.testing.assert_allclose(b[:3], 2 * a[:3], rtol=1e-14)
    assert b[3] == pytest.approx(a[3], rel=1e-15)


def test_hover_thrusts_are_equal():
    """At hover (u = (0, 0, 0, m g)) the inverse mixer gives four equal thrusts m g / 4
    (derivation §1.4: 1.594 N with Table 1), hence Omega = 0."""
    f = unmix(np.array([0.0, 0.0, 0.0, PAPER_2015.hover_thrust]), PAPER_2015)
    np.testing.assert_allclose(f, PAPER_2015.hover_thrust / 4, rtol=1e-14)


# ---------------------------------------------------------------- 10. gyroscopic power
def test_gyroscopic_terms_do_no_work():
    """erratum E3 / derivation §1.2: the gyroscopic torque -omega x (0, 0, Jp Omega) has
    zero power, so with Delta = plant_rhs(Jp) - plant_rhs(Jp = 0),
    Ix Delta(phi'') phi' + Iy Delta(theta'') theta' = 0 at any state and input, while each
    Delta itself is non-zero (Omega != 0 under a yaw torque). Yaw, altitude and x, y are
    unaffected by Jp."""
    rng = np.random.default_rng(RNG_SEED + 1)
    p0 = replace(PAPER_2015, rotor_inertia=0.0)
    X, U = _random_states(rng, 100), _random_inputs(rng, 100)
    biggest = 0.0
    for x, u in zip(X, U):
        d = rhs(x, u, np.zeros(6), PAPER_2015) - rhs(x, u, np.zeros(6), p0)
        power = PAPER_2015.inertia_x * d[6] * x[6] + PAPER_2015.inertia_y * d[7] * x[7]
        scale = PAPER_2015.inertia_x * abs(d[6] * x[6]) + PAPER_2015.inertia_y * abs(d[7] * x[7])
        assert abs(power) <= 1e-12 * scale + 1e-300
        np.testing.assert_array_equal(d[8:12], 0.0)
        np.testing.assert_array_equal(d[0:6], 0.0)
        biggest = max(biggest, abs(d[6]), abs(d[7]))
    assert biggest > 1e-2, "the gyroscopic term never acted: the test would be empty"


def test_gyroscopic_sign_convention():
    """The sign of eq. (18) as corrected (erratum E3): roll gets -Jp theta' Omega / Ix, pitch
    +Jp phi' Omega / Iy, with Omega = w2 + w4 - w1 - w3 from the signed rotor speeds."""
    p = PAPER_2015
    p0 = replace(p, rotor_inertia=0.0)
    u = np.array([0.01, -0.02, 0.03, 7.0])
    x = np.zeros(12)
    x[6], x[7] = 0.7, -1.3
    f = unmix(u, p)
    w = np.sign(f) * np.sqrt(np.abs(f) / p.thrust_factor)
    omega = w[1] + w[3] - w[0] - w[2]
    assert abs(omega) > 1.0
    d = rhs(x, u, np.zeros(6), p) - rhs(x, u, np.zeros(6), p0)
    assert d[6] == pytest.approx(-p.rotor_inertia * x[7] * omega / p.inertia_x, rel=1e-9)
    assert d[7] == pytest.approx(p.rotor_inertia * x[6] * omega / p.inertia_y, rel=1e-9)


# ---------------------------------------------------------------------- 11. equilibrium
def test_hover_is_an_equilibrium():
    """Eqs. (16)-(20): at level attitude, at rest, with u = (0, 0, 0, m g) and no
    disturbance every acceleration vanishes (and positions do not move), for any yaw."""
    for yaw in (0.0, 0.7, -2.5):
        x = np.zeros(12)
        x[2], x[3], x[4], x[5] = yaw, 3.0, -1.0, 2.0
        dx = rhs(x, np.array([0.0, 0.0, 0.0, PAPER_2015.hover_thrust]), np.zeros(6), PAPER_2015)
        np.testing.assert_allclose(dx, 0.0, atol=1e-12)


def test_thrust_direction_and_input_gains():
    """Eq. (16) with the thrust direction (-s theta, c theta s phi, c theta c phi) (erratum
    E1) and eq. (20)'s gains g = (1/Ix, 1/Iy, 1/Iz, c theta c phi / m) (erratum E4): at random
    attitudes, at rest (f_i = 0 except gravity), with thrust T and torques tau."""
    rng = np.random.default_rng(RNG_SEED + 2)
    p = PAPER_2015
    for _ in range(50):
        x = np.zeros(12)
        phi, theta = rng.uniform(-0.8, 0.8, 2)
        x[0], x[1], x[2] = phi, theta, rng.uniform(-3, 3)
        u = _random_inputs(rng, 1)[0]
        T = u[3]
        dx = rhs(x, u, np.zeros(6), p)
        assert dx[10] == pytest.approx(-math.sin(theta) * T / p.mass, rel=1e-12, abs=1e-12)
        assert dx[11] == pytest.approx(
            math.cos(theta) * math.sin(phi) * T / p.mass, rel=1e-12, abs=1e-12
        )
        assert dx[9] == pytest.approx(
            -p.gravity + math.cos(theta) * math.cos(phi) * T / p.mass, rel=1e-12, abs=1e-12
        )
        # At rest the Euler coupling and the gyroscopic terms vanish: tau / I remains.
        assert dx[6] == pytest.approx(u[0] / p.inertia_x, rel=1e-12)
        assert dx[7] == pytest.approx(u[1] / p.inertia_y, rel=1e-12)
        assert dx[8] == pytest.approx(u[2] / p.inertia_z, rel=1e-12)


def test_input_gains_use_each_channels_own_inertia():
    """Eq. (20)'s attitude gains on a vehicle whose three inertias differ (the paper's
    I_x = I_y would hide an index error): at rest, tau_i / I_i on each channel."""
    p = replace(PAPER_2015, inertia_x=0.006, inertia_y=0.009, inertia_z=0.015)
    u = np.array([0.02, -0.03, 0.01, p.mass * p.gravity])
    dx = rhs(np.zeros(12), u, np.zeros(6), p)
    np.testing.assert_allclose(dx[6:9], u[:3] / np.array([0.006, 0.009, 0.015]), rtol=1e-12)


def test_rigid_body_gyroscopic_torque_is_the_papers_at_level_attitude():
    """At level attitude the rigid body's body rates are the Euler rates, so its angular
    accelerations must equal eq. (18)'s drift on the paper's model (coupling and the
    corrected gyroscopic terms -Jp theta' Omega / Ix, +Jp phi' Omega / Iy, erratum E3) for
    the same rates, rotor thrusts and residual rotor speed Omega."""
    from quadsmc.vehicle.rigid_body import rigid_body_rhs, rigid_state_from_euler

    p = replace(PAPER_2015, inertia_x=0.007, inertia_y=0.009, rotor_inertia=2e-3)
    x = np.zeros(12)
    x[6:9] = 0.7, -0.4, 0.3  # body rates at level attitude
    f = np.array([1.5, 1.7, 1.6, 1.4])
    omega = 35.0
    xs = rigid_state_from_euler(x)
    dx = np.zeros(13)
    rigid_body_rhs(xs, 0, *f, omega, np.zeros(6), p.pack(), 0.0, 0.0, 0.0, dx)
    u = plant.generalised_input(f, p)
    f0, f1, f2, *_ = plant.drift_and_gain(x, omega, 1.0, 1.0, p.pack(), 0)
    expect = np.array([f0 + u[0] / p.inertia_x, f1 + u[1] / p.inertia_y, f2 + u[2] / p.inertia_z])
    np.testing.assert_allclose(dx[10:13], expect, rtol=1e-12)
    gyro = p.rotor_inertia * omega * np.array([-x[7] / p.inertia_x, x[6] / p.inertia_y])
    assert np.max(np.abs(gyro)) > 1.0  # the gyroscopic terms matter in this check


def test_euler_coupling_terms():
    """Eq. (18)'s coupling, f_1 = theta' psi' (Iy - Iz)/Ix, f_2 = phi' psi' (Iz - Ix)/Iy,
    f_3 = phi' theta' (Ix - Iy)/Iz (Jp = 0 so only the coupling acts), and its zero power
    sum_i I_i x_(2i) f_i = 0 (derivation §1.2)."""
    p = replace(PAPER_2015, rotor_inertia=0.0, inertia_x=0.007, inertia_y=0.009)
    x = np.zeros(12)
    x[6:9] = 0.9, -1.4, 2.2
    dx = rhs(x, np.zeros(4), np.zeros(6), p)
    ix, iy, iz = p.inertia_x, p.inertia_y, p.inertia_z
    expected = (
        x[7] * x[8] * (iy - iz) / ix,
        x[6] * x[8] * (iz - ix) / iy,
        x[6] * x[7] * (ix - iy) / iz,
    )
    np.testing.assert_allclose(dx[6:9], expected, rtol=1e-12)
    assert abs(ix * x[6] * dx[6] + iy * x[7] * dx[7] + iz * x[8] * dx[8]) < 1e-14


def test_disturbance_enters_as_acceleration():
    """Eq. (20): Delta f_i + d_i add to the channel accelerations, one for one, on
    (roll, pitch, yaw, altitude, x, y)."""
    rng = np.random.default_rng(RNG_SEED + 3)
    x = _random_states(rng, 1)[0]
    u = _random_inputs(rng, 1)[0]
    d = rng.normal(0, 2, 6)
    diff = rhs(x, u, d, PAPER_2015) - rhs(x, u, np.zeros(6), PAPER_2015)
    np.testing.assert_allclose(diff[6:12], d, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(diff[0:6], 0.0)


# ---------------------------------------------------------------- 12. disturbance models
def test_rate_sine_uncertainty():
    """Eq. (62): Delta f_i = amplitude * sin(x_2i), the sine of the channel's own rate, at
    all times (default interval (-inf, inf)), on roll, pitch and yaw."""
    rng = np.random.default_rng(RNG_SEED + 4)
    terms = [
        DisturbanceTerm(c, "rate_sine", a)
        for c, a in (("roll", 1.0), ("pitch", 0.5), ("yaw", -2.0))
    ]
    for t in (-50.0, 0.0, 13.7, 1e4):
        x = _random_states(rng, 1)[0]
        out = evaluate_disturbance(terms, t, x)
        np.testing.assert_allclose(
            out[:3], [math.sin(x[6]), 0.5 * math.sin(x[7]), -2.0 * math.sin(x[8])], rtol=1e-12
        )
        np.testing.assert_array_equal(out[3:], 0.0)


def test_sinusoid_acts_on_the_half_open_interval():
    """Eq. (63): d_z = 20 sin(t) m/s^2 from 20 s to 30 s in absolute time, on the project's
    one window convention [t_start, t_end): on at t = 20 exactly, off at t = 30 exactly and
    outside; 20 sin t inside (jumping by 20 sin 20 = 18.26 and -20 sin 30 = 19.76,
    derivation §6.4). The paper prints the open interval; the two differ at t = 20 only."""
    d = [DisturbanceTerm("altitude", "sinusoid", 20.0, 20.0, 30.0, angular_frequency=1.0)]
    for t in (0.0, 19.999999, 20.0 - 1e-12, 30.0, 30.000001, 35.0):
        np.testing.assert_array_equal(evaluate_disturbance(d, t), 0.0)
    for t in (20.0, 20.0 + 1e-9, 21.3, 25.0, 29.999999, 30.0 - 1e-12):
        out = evaluate_disturbance(d, t)
        assert out[3] == pytest.approx(20.0 * math.sin(t), rel=1e-12)
        np.testing.assert_array_equal(np.delete(out, 3), 0.0)
    jump_on = evaluate_disturbance(d, 20.0)[3] - evaluate_disturbance(d, 20.0 - 1e-12)[3]
    assert jump_on == pytest.approx(20 * math.sin(20.0), rel=1e-6)
    phased = [DisturbanceTerm("x", "sinusoid", 2.0, 0.0, 10.0, angular_frequency=3.0, phase=0.4)]
    assert evaluate_disturbance(phased, 1.1)[4] == pytest.approx(2.0 * math.sin(3.3 + 0.4))


def test_windows_are_half_open_everywhere():
    """One window convention, [t0, t1): a disturbance acting on [20, 30) and a metric or claim
    window [20, 30) take the same samples; the sample at t1 belongs to the next window.
    A roll reference that ends exactly at a window's end without a fade adds nothing to
    that window's RMSE from its last sample."""
    from quadsmc.metrics.formulas import window_mask

    t = np.arange(0, 41) * 1.0
    m = window_mask(t, (20.0, 30.0))
    assert t[m][0] == 20.0 and t[m][-1] == 29.0 and m.sum() == 10
    s = quadsmc.load_scenario(
        "paper", ["solver.t_final=31", "solver.dt=1e-3", "solver.save_every=2"]
    )
    r = quadsmc.simulate(s)
    on = r["dist_altitude"] != 0.0
    assert np.array_equal(on, window_mask(r.t, (20.0, 30.0)))
    # a roll reference switched hard at 30 s: its last value inside [10, 30) is that of the
    # sinusoid, and the window's RMSE does not see the value at 30 s
    hard = s.with_overrides(["reference.2.duration=0", "reference.2.t_end=30"])
    rr = quadsmc.simulate(hard)
    k = int(np.searchsorted(rr.t, 30.0 - 1e-9))
    assert rr["ref_roll"][k] == 0.0 and rr["ref_roll"][k - 1] != 0.0
    e = (rr["roll"] - rr["ref_roll"])[window_mask(rr.t, (10.0, 30.0))]
    assert quadsmc.channel_metrics(rr, (10.0, 30.0))["roll"]["rmse"] == pytest.approx(
        float(np.sqrt(np.trapezoid(e**2, rr.t[window_mask(rr.t, (10.0, 30.0))]) / 19.998)), rel=1e-9
    )


def test_step_and_pulse_disturbances():
    """The step is its amplitude on [t_start, t_end); the pulse is its amplitude during
    the first ``width`` seconds of every ``period`` counted from t_start, zero otherwise
    (DisturbanceTerm docstring); they enter eq. (20) as d_i like eq. (63). Terms on one
    channel add."""
    step = DisturbanceTerm("y", "step", 3.0, 1.0, 4.0)
    assert evaluate_disturbance([step], 1.0 - 1e-12)[5] == 0.0
    assert evaluate_disturbance([step], 1.0)[5] == 3.0
    assert evaluate_disturbance([step], 2.5)[5] == 3.0
    assert evaluate_disturbance([step], 4.0)[5] == 0.0
    pulse = DisturbanceTerm("pitch", "pulse", -1.5, 2.0, 20.0, period=2.0, width=0.5)
    for t, on in (
        (2.1, True),
        (2.49, True),
        (2.6, False),
        (3.9, False),
        (4.2, True),
        (6.45, True),
        (6.55, False),
        (19.0, False),
        (25.0, False),
    ):
        assert evaluate_disturbance([pulse], t)[1] == (-1.5 if on else 0.0), t
    both = evaluate_disturbance([step, DisturbanceTerm("y", "step", -1.0)], 2.0)
    assert both[5] == pytest.approx(2.0)


# -------------------------------------------------------------------- 13. references
def _ref(terms, t, channel, order):
    ch = ("roll", "pitch", "yaw", "altitude").index(channel)
    return evaluate_reference(terms, np.atleast_1d(t))[:, ch, order]


def test_smooth_step_is_c3():
    """The septic smoothstep of derivation §6.5 (erratum E15: the climb of Section 5 must be
    C^3 because mu'' needs r'''): value 0 before t_start and the amplitude after
    t_start + duration; r', r'', r''' vanish at and outside both ends and tend to 0 from
    inside (|r^(k)(t0 + d)| = O(d^(4-k))); peak velocity 35/16 A/D at the midpoint."""
    A, t0, D = 10.0, 7.0, 5.0
    term = [ReferenceTerm("altitude", "smooth_step", A, t0, duration=D)]
    np.testing.assert_array_equal(_ref(term, [0.0, 6.9, t0], "altitude", 0), 0.0)
    np.testing.assert_allclose(_ref(term, [t0 + D, 20.0], "altitude", 0), A, rtol=1e-14)
    for k in (1, 2, 3):
        np.testing.assert_array_equal(_ref(term, [5.0, t0, t0 + D, 30.0], "altitude", k), 0.0)
        for delta in (1e-3, 1e-4):
            for edge in (t0 + delta, t0 + D - delta):
                bound = 1e3 * A * delta ** (4 - k) / D**4
                assert abs(_ref(term, edge, "altitude", k)[0]) <= bound, (k, edge)
    assert _ref(term, t0 + D / 2, "altitude", 1)[0] == pytest.approx(35 / 16 * A / D, rel=1e-12)
    assert _ref(term, t0 + D / 2, "altitude", 0)[0] == pytest.approx(A / 2, rel=1e-12)


def _jump(terms, t, channel, order, delta=1e-9):
    return abs(
        _ref(terms, t + delta, channel, order)[0] - _ref(terms, t - delta, channel, order)[0]
    )


def test_sinusoid_fade_keeps_derivatives_continuous():
    """The roll sinusoid of the paper scenario (0.2 rad at pi/2 rad/s on [7, 30) s, 1 s
    septic fades; paper.toml ASSUMPTION): r, r', r'', r''' have no jump at t_start,
    t_start + fade, t_end - fade and t_end (each jump across +-1e-9 s below 1e-6 of that
    derivative's scale; mu'' of eq. 28 needs a continuous third derivative, erratum E9
    and 15), while the same sinusoid switched hard (fade 0) jumps in r' by
    A omega at t_start, which this check detects."""
    kw = dict(amplitude=0.2, t_start=7.0, t_end=30.0, angular_frequency=math.pi / 2)
    faded = [ReferenceTerm("roll", "sinusoid", duration=1.0, **kw)]
    hard = [ReferenceTerm("roll", "sinusoid", duration=0.0, **kw)]
    grid = np.linspace(0.0, 31.0, 31001)
    for k in range(4):
        scale = np.max(np.abs(_ref(faded, grid, "roll", k)))
        assert scale > 0
        for edge in (7.0, 8.0, 29.0, 30.0):
            assert _jump(faded, edge, "roll", k) <= 1e-6 * scale, (k, edge)
    assert _jump(hard, 7.0, "roll", 1) == pytest.approx(0.2 * math.pi / 2, rel=1e-6)
    # Inside the window the sinusoid is exact.
    t = 15.3
    assert _ref(faded, t, "roll", 0)[0] == pytest.approx(0.2 * math.sin(math.pi / 2 * (t - 7.0)))
    assert _ref(faded, t, "roll", 3)[0] == pytest.approx(
        -0.2 * (math.pi / 2) ** 3 * math.cos(math.pi / 2 * (t - 7.0))
    )


def test_references_sum_per_channel():
    """A channel's reference r of eq. (26) is the sum of its primitives (references module):
    the paper's climb and return give 10 m on [12, 30] s and 0 m after 35 s; a constant
    adds everywhere."""
    terms = [
        ReferenceTerm("altitude", "smooth_step", 10.0, 7.0, duration=5.0),
        ReferenceTerm("altitude", "smooth_step", -10.0, 30.0, duration=5.0),
        ReferenceTerm("altitude", "constant", 0.5),
    ]
    np.testing.assert_allclose(_ref(terms, [13.0, 29.9], "altitude", 0), 10.5, rtol=1e-14)
    np.testing.assert_allclose(_ref(terms, [0.0, 36.0], "altitude", 0), 0.5, rtol=1e-14)
    np.testing.assert_array_equal(_ref(terms, [13.0], "roll", 0), 0.0)


def test_reference_derivatives_are_consistent_over_the_paper_horizon():
    """r', r'', r''' of every primitive are the time derivatives of r, r', r'' (the
    controller's mu' and mu'' of eq. 28 use them, erratum E9), over the whole paper
    scenario (0-40 s: climb, roll sinusoid with fade-in and fade-out, return). Central
    differences at h = 2e-4 s, tolerance 1e-5 of each derivative's scale; samples within
    3 h of a knot (where r'''' jumps, derivation §6.5) are left out."""
    from conftest import paper

    s = paper()
    h = 2e-4
    t = np.arange(0.0, 40.0 + h / 2, h)
    R = evaluate_reference(list(s.reference), t)
    knots = []
    for term in s.reference:
        knots += [term.t_start, term.t_start + term.duration]
        if term.kind == "sinusoid":
            knots += [term.t_end - term.duration, term.t_end]
    keep = np.ones(t.size, bool)
    keep[:2] = keep[-2:] = False
    for k in knots:
        keep &= np.abs(t - k) > 3 * h
    for ch, name in enumerate(("roll", "pitch", "yaw", "altitude")):
        for k in range(3):
            fd = np.gradient(R[:, ch, k], t)
            d = R[:, ch, k + 1]
            scale = np.max(np.abs(d))
            err = np.max(np.abs(fd - d)[keep])
            assert err <= 1e-5 * scale + 1e-12, (name, k, err, scale)
