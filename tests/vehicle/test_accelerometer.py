"""The accelerometer (a model of specific force, :mod:`quadsmc.vehicle.sensors`) and the proposed
controller's ``accelerometer`` acceleration source, which reconstructs the altitude
acceleration from it with the measured attitude.

Sign convention under test: f = R^T (a + g e_z), world z up, so an accelerometer at rest or
in hover reads +g along body z and one in free fall reads zero.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import quadsmc
from conftest import NO_DISTURBANCE, NO_REFERENCE, OFF_BALANCE_MASS
from quadsmc.sim import engine
from quadsmc.vehicle.assembly import E
from quadsmc.vehicle.paper_model import plant_rhs
from quadsmc.vehicle.rigid_body import euler_accelerations, euler_view, rigid_body_rhs
from quadsmc.vehicle.sensors import accelerometer, specific_force, vertical_acceleration

G = quadsmc.PAPER_2015.gravity
#: The accelerometer on, read by the proposed controller.
ACCEL = ("sensors.accelerometer=true", "controller.acceleration_source=accelerometer")
#: The paper's manoeuvre up to the end of the climb, on the rigid body: initial attitude
#: 0.1 rad, the roll sinusoid from 7 s, the climb 7-12 s, the rate_sine uncertainties.
MANOEUVRE = ("dynamics.model=rigid_body", "solver.t_final=12", "solver.save_every=1")
#: Differentiator bound on the angular channels that keeps the paper-realistic vehicle
#: (500 Hz sampling, 20 ms motor lag) stable when the differentiator feeds the controller
#: (the default 200 does not: see docs/realistic.md).
REALISTIC_LIPSCHITZ = "controller.differentiator_lipschitz=[1000, 1000, 1000, 500]"


def _rotation(q):
    """Body-to-world rotation of the unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _true_specific_force(r):
    """R(q)^T (a + g e_z) from the run's own quaternion and the central differences of its
    world velocity (independent of the kernel's Euler-angle path); interior samples."""
    dt = np.diff(r.t)[0]
    v = np.column_stack([r["world_vx"], r["world_vy"], r["world_vz"]])
    a = (v[2:] - v[:-2]) / (2 * dt)
    a[:, 2] += G
    q = np.column_stack([r[f"quat_{c}"] for c in "wxyz"])[1:-1]
    return np.einsum("nji,nj->ni", np.array([_rotation(qq) for qq in q]), a)


def _reading(r):
    return np.column_stack([r[f"accelerometer_{c}"] for c in "xyz"])


def _third_row(r):
    """World-z row of R at the run's roll and pitch: (-s th, s phi c th, c phi c th)."""
    phi, theta = r["roll"], r["pitch"]
    return np.column_stack(
        [-np.sin(theta), np.sin(phi) * np.cos(theta), np.cos(phi) * np.cos(theta)]
    )


def _run(*overrides, base="paper"):
    r = quadsmc.simulate(quadsmc.load_scenario(base, list(overrides)))
    assert r.ok, r.message
    return r


@pytest.fixture(scope="module")
def manoeuvre():
    return _run(*MANOEUVRE, *ACCEL)


# ------------------------------------------------------------------ the reading itself
def test_at_rest_it_reads_plus_g_along_the_up_axis_whatever_the_attitude():
    v = np.zeros(12)
    dv = np.zeros(12)
    f = np.zeros(3)
    for phi, theta, psi in ((0.0, 0.0, 0.0), (0.3, -0.2, 1.0), (-1.0, 0.7, -2.5)):
        v[0:3] = phi, theta, psi
        specific_force(v, dv, G, f, 0)
        # gravity's reaction is +g e_z in the world: in the body frame, R^T (0, 0, g)
        np.testing.assert_allclose(
            f,
            G
            * np.array(
                [-math.sin(theta), math.sin(phi) * math.cos(theta), math.cos(phi) * math.cos(theta)]
            ),
            atol=1e-12,
        )
        trig = np.array([math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)])
        assert vertical_acceleration(f[0], f[1], f[2], trig, G) == pytest.approx(0, abs=1e-12)


@pytest.mark.parametrize("model", ["rigid_body", "paper"])
def test_in_free_fall_it_reads_zero(model):
    """Rotors off: each plant's own derivative falls at g, and the accelerometer reads 0."""
    p = quadsmc.PAPER_2015.pack()
    dist = np.zeros(6)
    v = np.zeros(12)
    dv = np.zeros(12)
    x12 = np.array([0.4, -0.3, 0.8, 5.0, 1.0, 2.0, 0.5, -0.2, 0.1, -3.0, 0.7, 0.4])
    if model == "rigid_body":
        from quadsmc.vehicle.rigid_body import rigid_state_from_euler

        xs = rigid_state_from_euler(x12)
        dx = np.zeros(13)
        rigid_body_rhs(xs, 0, 0.0, 0.0, 0.0, 0.0, 0.0, dist, p, 0.0, 0.0, 0.0, dx)
        euler_view(xs, 0, v)
        euler_accelerations(xs, 0, dx, v, dv)
    else:
        trig = np.array([math.sin(x12[0]), math.cos(x12[0]), math.sin(x12[1]), math.cos(x12[1])])
        plant_rhs(x12, np.zeros(4), dist, p, trig, dv)
        v[:] = x12
    assert dv[9] == pytest.approx(-G)
    f = np.ones(3)
    specific_force(v, dv, G, f, 0)
    np.testing.assert_allclose(f, 0.0, atol=1e-12)


@pytest.mark.parametrize("model", [pytest.param("rigid_body", marks=pytest.mark.slow), "paper"])
def test_in_hover_it_reads_plus_g_along_body_z(model):
    """Level hover: the reading is the rotors' thrust per unit mass along body z (to
    rounding), which holds the vehicle up: g, to the 1e-3 m/s^2 of the switching's
    chattering about the equilibrium."""
    r = _run(
        f"dynamics.model={model}",
        "sensors.accelerometer=true",
        "solver.t_final=2",
        "initial.roll=0",
        "initial.pitch=0",
        "initial.yaw=0",
        *NO_DISTURBANCE,
        *NO_REFERENCE,
    )
    reading = _reading(r)
    # the reading is taken at the instant; the recorded thrusts are averages over each
    # saved interval (the input the plant integrated), so compare at the instant
    inst = quadsmc.sim.engine.evaluate(
        r.scenario, r.t, np.column_stack([r[n] for n in quadsmc.sim.engine.pack(r.scenario).labels])
    )
    thrust = sum(inst[f"thrust_{j}"] for j in range(1, 5))
    np.testing.assert_allclose(reading[:, :2], 0.0, atol=1e-9)
    np.testing.assert_allclose(reading[:, 2], thrust / quadsmc.PAPER_2015.mass, rtol=1e-12)
    np.testing.assert_allclose(reading[:, 2], G, atol=1e-3)


def test_noise_is_held_over_its_sample_period():
    s = quadsmc.load_scenario(
        "paper",
        [
            "sensors.accelerometer=true",
            "sensors.rate=100",
            "sensors.accelerometer_noise=[0.1, 0.1, 0.1]",
        ],
    )
    pp = engine.pack(s).pp

    def reading(t):
        f = np.zeros(3)
        accelerometer(t, 0.0, pp, E.sensors, 0, np.zeros(12), np.zeros(12), G, f, 0)
        return f[2]

    assert reading(0.0101) == reading(0.0199) != reading(0.0201)


# ------------------------------------------------------------------ along a manoeuvre
def test_ideal_reading_is_the_specific_force_along_a_manoeuvre(manoeuvre):
    """Zero noise: the reading agrees with R(q)^T (a + g e_z) from the quaternion and the
    central differences of the world velocity (truncation error O(dt^2) of the
    differences) to 1e-3 m/s^2, while the vehicle rolls and pitches by more than 0.1 rad."""
    r = manoeuvre
    assert np.max(np.abs(r["roll"])) > 0.1 and np.max(np.abs(r["pitch"])) > 0.05
    np.testing.assert_allclose(_reading(r)[1:-1], _true_specific_force(r), atol=1e-3)


def test_reconstructed_vertical_acceleration_is_the_true_one(manoeuvre):
    """What the controller uses (accel_used_altitude) is the plant's z'': to rounding
    against its own derivative, to 1e-3 m/s^2 against the differences of world_vz."""
    r = manoeuvre
    used = r["accel_used_altitude"]
    np.testing.assert_allclose(used, r["accel_altitude"], rtol=0, atol=1e-9)
    dt = np.diff(r.t)[0]
    fd = (r["world_vz"][2:] - r["world_vz"][:-2]) / (2 * dt)
    np.testing.assert_allclose(used[1:-1], fd, atol=1e-3)
    assert np.ptp(used) > 1.0  # the climb's acceleration is really seen


def test_the_angular_accelerations_come_from_the_differentiator(manoeuvre):
    r = manoeuvre
    for c in ("roll", "pitch", "yaw"):
        np.testing.assert_array_equal(r[f"accel_used_{c}"], r[f"red_acc_{c}"])
    # the altitude's differentiator is unused, so frozen at its initial state
    assert np.ptp(r["red_acc_altitude"]) == 0.0


def test_a_bias_shows_up_as_its_offset():
    """A bias b (body axes) adds b to the reading (checked where the controller does not
    read it, so the manoeuvre is the smooth unbiased one the differences resolve) and R's
    third row . b to the z'' the controller reconstructs (exactly: the attitude is
    measured without error)."""
    bias = np.array([0.05, -0.03, 0.2])
    biased = [
        *MANOEUVRE,
        "solver.t_final=8",
        "sensors.accelerometer=true",
        f"sensors.accelerometer_bias=[{bias[0]}, {bias[1]}, {bias[2]}]",
    ]
    r = _run(*biased)
    err = _reading(r)[1:-1] - _true_specific_force(r)
    np.testing.assert_allclose(err, np.broadcast_to(bias, err.shape), atol=1e-3)
    r = _run(*biased, "controller.acceleration_source=accelerometer")
    offset = r["accel_used_altitude"] - r["accel_altitude"]
    np.testing.assert_allclose(offset, _third_row(r) @ bias, rtol=0, atol=1e-9)


NOISE = np.array([0.1, 0.2, 0.4])
NOISY = (
    *MANOEUVRE,
    "solver.t_final=10",
    "sensors.accelerometer=true",
    f"sensors.accelerometer_noise=[{NOISE[0]}, {NOISE[1]}, {NOISE[2]}]",
)


@pytest.fixture(scope="module")
def noisy():
    """Noise of NOISE m/s^2 on body x, y, z, a new draw each 1 ms step, saved at every
    step, read by the controller: seeds 0, 0, 1."""
    return [_run(*NOISY, *ACCEL, f"seed={k}") for k in (0, 0, 1)]


def test_noise_has_the_stated_standard_deviation(noisy):
    """The reading's error per axis has the set std (checked where the controller does not
    read it, so that the differences resolve the smooth manoeuvre), and the error of the
    reconstructed altitude acceleration the std of R's third row applied to it,
    sqrt(mean(sum_i r_i^2 sigma_i^2)); both to 5 % (10^4 independent samples: 1 % sampling
    error), with zero mean."""
    r = _run(*NOISY)
    err = _reading(r)[1:-1] - _true_specific_force(r)
    np.testing.assert_allclose(err.std(axis=0), NOISE, rtol=0.05)
    assert np.all(np.abs(err.mean(axis=0)) < 4 * NOISE / math.sqrt(err.shape[0]))
    r = noisy[0]
    recon = r["accel_used_altitude"] - r["accel_altitude"]
    expected = math.sqrt(np.mean(_third_row(r) ** 2 @ NOISE**2))
    assert recon.std() == pytest.approx(expected, rel=0.05)
    assert abs(recon.mean()) < 4 * expected / math.sqrt(recon.size)


def test_noise_is_seeded_and_reproducible(noisy):
    a, b, c = noisy
    np.testing.assert_array_equal(_reading(a), _reading(b))
    assert np.max(np.abs(_reading(a) - _reading(c))) > 0.1
    assert np.max(np.abs(a["thrust"] - c["thrust"])) > 1e-6  # and the controller sees it


def test_an_accelerometer_nobody_reads_changes_nothing():
    """On: the general path; with the measured source the run is the fast path's to 1e-9
    (the model only observes). Off the exact hover balance of the paper's start (a plant
    mass off the design's: ``conftest.OFF_BALANCE_MASS`` says why)."""
    off = OFF_BALANCE_MASS
    s = quadsmc.load_scenario("paper", ["solver.t_final=5", "sensors.accelerometer=true", off])
    ref = quadsmc.load_scenario("paper", ["solver.t_final=5", off])
    p = engine.pack(s)
    assert p.pp[E.ideal] == 0.0
    a, _, _ = engine.run_kernel([engine.pack(ref)], ref.solver)
    b, _, _ = engine.run_kernel([p], s.solver)
    np.testing.assert_allclose(b[0], a[0], rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------ closed loop
def _altitude_rmse(r, t0, t1):
    w = (r.t >= t0) & (r.t <= t1)
    return float(np.sqrt(np.mean((r["altitude"] - r["ref_altitude"])[w] ** 2)))


def test_paper_realistic_flies_on_the_accelerometer():
    """paper-realistic with the accelerometer source (0.1 m/s^2 noise per axis) and the
    differentiator bound of REALISTIC_LIPSCHITZ: stable; altitude RMSE below 5 mm while
    the roll sinusoid runs at 10 m (10-20 s) and below 5 cm once back (37-40 s); roll RMSE
    below 5e-3 rad on 10-20 s; and the altitude is tracked better than with the
    differentiator's estimate of it (``estimated``, same bound). Eq. (42) as the paper has it
    (paper-realistic's conditional adaptation recovers slower from d_z's excursion, see
    tests/vehicle/test_realistic_flight.py)."""
    common = [REALISTIC_LIPSCHITZ, "controller.adaptation_saturation=integrate"]
    r = _run(*ACCEL, "sensors.accelerometer_noise=[0.1, 0.1, 0.1]", *common, base="paper-realistic")
    est = _run("controller.acceleration_source=estimated", *common, base="paper-realistic")
    assert _altitude_rmse(r, 10, 20) < 5e-3
    assert _altitude_rmse(r, 37, 40) < 5e-2
    assert quadsmc.channel_metrics(r, (10.0, 20.0))["roll"]["rmse"] < 5e-3
    assert _altitude_rmse(r, 10, 20) < _altitude_rmse(est, 10, 20)


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    "overrides, expected",
    [
        (
            ["sensors.accelerometer=true", "sensors.accelerometer_noise=[0.1, -0.1, 0.1]"],
            r"sensors.accelerometer_noise\[1\] = -0.1 is outside the allowed range: .*\[0, inf\)",
        ),
        (
            ["sensors.accelerometer=true", "sensors.accelerometer_bias=[0.1, 0.1]"],
            r"sensors.accelerometer_bias = .* must be a list of 3 numbers \(x, y, z\)",
        ),
        (["sensors.accelerometer=1"], "sensors.accelerometer = 1 has the wrong type"),
        (
            ["controller.acceleration_source=accelerometer"],
            "controller.acceleration_source = 'accelerometer' reads the accelerometer model, which "
            "is off: set sensors.accelerometer = true",
        ),
        (
            ["sensors.accelerometer_noise=[0.1, 0.1, 0.1]"],
            r"sensors.accelerometer_noise = \[0.1, 0.1, 0.1\] describes the accelerometer, which "
            "is off",
        ),
        (["sensors.accelerometer_bias=[0, 0, 0.2]"], "sensors.accelerometer_bias = .* is off"),
        (
            ['report.acceleration_sources=["measured", "accelerometer"]'],
            r"report.acceleration_sources\[1\] = 'accelerometer' reads the accelerometer model",
        ),
        (
            ["controller.acceleration_source=gyro"],
            "controller.acceleration_source = 'gyro' is not allowed: expected one of 'measured', "
            "'nominal', 'estimated', 'accelerometer'",
        ),
    ],
)
def test_bad_accelerometer_settings_are_rejected(overrides, expected):
    with pytest.raises(quadsmc.ConfigError, match=expected):
        quadsmc.load_scenario("paper", overrides)


def test_the_settings_round_trip_through_toml(tmp_path):
    s = quadsmc.load_scenario(
        "paper",
        [
            *ACCEL,
            "sensors.accelerometer_noise=[0.1, 0.2, 0.3]",
            "sensors.accelerometer_bias=[0, 0, 0.05]",
        ],
    )
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    back = quadsmc.load_scenario(str(path))
    assert back.sensors == s.sensors and back.controller == s.controller


def test_every_compiled_module_keys_the_kernel_cache():
    """The accelerometer's compiled code lives in sensors.py: an edit there (or in any
    module with compiled functions) must invalidate numba's cache of the kernel, which
    numba itself checks only against the kernel's own file."""
    from pathlib import Path

    from quadsmc.core import jit as _jit

    here = Path(_jit.__file__).parents[1]  # the package: the patterns are relative to it
    covered = {p for pattern in _jit.COMPILED_SOURCES for p in here.glob(pattern)}
    # a module compiles when it imports a compiling name of core.jit (not its notices)
    compiling = re.compile(
        r"from quadsmc\.core\.jit import \(?[^)\n]*\b(jit|alloc_jit|function_copy|FASTMATH)\b"
        r"|numba\.njit"
    )
    compiled = {p for p in here.rglob("*.py") if compiling.search(p.read_text())}
    assert len(compiled) > 20  # the detection finds the compiled modules
    assert compiled <= covered, sorted(str(p.relative_to(here)) for p in compiled - covered)
