"""Rotor drag and blade flapping (`quadsmc.vehicle.aerodynamics`): each force and moment
against the formula written out again here, from the recorded thrusts, rotor speeds,
attitude and velocities."""

from __future__ import annotations

import math

import numpy as np
import pytest

import quadsmc

K_D, K_Z, A_FLAP, HUB = 1.19e-4, 2.32e-4, 0.01, 0.05

#: hover at rest except for 2 m/s along the paper's y, for 50 ms: the attitude has no time
#: to move the velocity, so its change is the rotors' drag alone
DRIFTING = [
    "dynamics.model=rigid_body",
    "reference=[]",
    "disturbance=[]",
    "initial.roll=0",
    "initial.pitch=0",
    "initial.yaw=0",
    "initial.y_rate=2.0",
    "solver.t_final=0.05",
    "solver.save_every=1",
]


def _run(extra, base=DRIFTING, scenario="paper"):
    s = quadsmc.load_scenario(scenario, [*base, *extra])
    r = quadsmc.simulate(s)
    assert r.ok, r.message
    return s, r


def _sum(r, name):
    return sum(r[f"{name}_{j}"] for j in range(1, 5))


def test_without_the_options_nothing_drags():
    _, r = _run([])
    assert np.all(r["y_rate"] == 2.0) and r["accel_roll"][0] == 0.0


@pytest.mark.parametrize(
    "extra, lumped",
    [
        ([f"dynamics.rotor_drag=[{K_D},0]"], lambda r: K_D * _sum(r, "rotor_speed")),
        ([f"dynamics.blade_flapping={A_FLAP}"], lambda r: A_FLAP * _sum(r, "thrust")),
    ],
    ids=["rotor drag", "blade flapping"],
)
def test_the_drift_slows_at_the_lumped_coefficient_over_m(extra, lumped):
    """v' = -c v / m with c = k_d (sum of w_j) for rotor drag, A_flap (sum of f_j) for
    blade flapping: the velocity decays by exp(-c t / m)."""
    s, r = _run(extra)
    rate = np.mean(lumped(r)) / s.plant.mass
    assert r["y_rate"][-1] == pytest.approx(2.0 * math.exp(-rate * r.t[-1]), rel=1e-5)
    # at the hubs' height 0 it turns nothing
    assert np.max(np.abs(r["roll"])) < 1e-12


@pytest.mark.parametrize(
    "extra, lumped",
    [
        ([f"dynamics.rotor_drag=[{K_D},0]"], lambda r: K_D * _sum(r, "rotor_speed")),
        ([f"dynamics.blade_flapping={A_FLAP}"], lambda r: A_FLAP * _sum(r, "thrust")),
    ],
    ids=["rotor drag", "blade flapping"],
)
def test_the_hub_moment_rolls_the_vehicle_away_from_its_motion(extra, lumped):
    """At the hubs' height h the in-plane force F (against the motion, along the paper's
    -y) rolls the vehicle by -h F / I_x: roll acceleration negative for a drift along +y,
    tilting the thrust against the motion (Hoffmann et al. 2007's M_b,lon)."""
    s, r = _run([*extra, f"dynamics.hub_height={HUB}"])
    force = lumped(r)[0] * 2.0  # c v at the start, N
    # (the recorded thrusts are averages over the first step: 1e-5)
    assert r["accel_roll"][0] == pytest.approx(-HUB * force / s.plant.inertia_x, rel=1e-5)
    assert r["roll"][-1] < 0.0


def test_wind_drags_as_motion_through_still_air():
    """Only the velocity relative to the air counts: at rest in a 2 m/s wind along -y the
    velocity changes as it does drifting at +2 m/s in still air."""
    _, moving = _run([f"dynamics.rotor_drag=[{K_D},{K_Z}]"])
    _, blown = _run(
        [f"dynamics.rotor_drag=[{K_D},{K_Z}]", "initial.y_rate=0", "wind.mean=[0,-2,0]"]
    )
    assert np.max(np.abs((blown["y_rate"] - 0.0) - (moving["y_rate"] - 2.0))) < 1e-12


def test_the_climbing_rotor_loses_k_z_w_v_z_of_thrust():
    """Over the paper's climb on the rigid body each recorded thrust is k w_j^2 minus
    k_z w_j times the body-z component of the velocity, R^T v, written out here. The
    thrusts are averages over each saved step, the speeds their value at its start: they
    agree to 0.2 % of the effect (exactly at the last sample, which has no interval)."""
    s, r = _run(
        [f"dynamics.rotor_drag=[0,{K_Z}]"],
        base=["dynamics.model=rigid_body", "solver.t_final=12", "solver.save_every=1"],
    )
    phi, theta, psi = r["roll"], r["pitch"], r["yaw"]
    # world velocity: x, y along minus the paper's, z up; body z = R e_z in the world
    v = np.stack([-r["x_rate"], -r["y_rate"], r["altitude_rate"]])
    ez = np.stack(
        [
            np.cos(psi) * np.sin(theta) * np.cos(phi) + np.sin(psi) * np.sin(phi),
            np.sin(psi) * np.sin(theta) * np.cos(phi) - np.cos(psi) * np.sin(phi),
            np.cos(theta) * np.cos(phi),
        ]
    )
    vz = np.sum(ez * v, axis=0)
    k = s.plant.thrust_factor
    for j in range(1, 5):
        w = r[f"rotor_speed_{j}"]
        effect = K_Z * w * vz
        assert np.max(np.abs(effect)) > 0.2  # N: the climb is fast enough to show it
        error = np.abs(r[f"thrust_{j}"] - (k * w**2 - effect))
        assert np.max(error) < 2e-3 * np.max(np.abs(effect)), j
        assert error[-1] < 1e-12, j


def test_the_realistic_vehicle_flies_the_manoeuvre_with_them():
    """paper-realistic with RotorPy's Hummingbird coefficients and flapping keeps the
    vehicle through 40 s, its altitude within 5 cm of the run without them at 10 m."""
    base = quadsmc.simulate(quadsmc.load_scenario("paper-realistic"))
    s = quadsmc.load_scenario(
        "paper-realistic",
        [
            f"dynamics.rotor_drag=[{K_D},{K_Z}]",
            f"dynamics.blade_flapping={A_FLAP}",
            f"dynamics.hub_height={HUB}",
        ],
    )
    r = quadsmc.simulate(s)
    assert r.ok and r.t[-1] == pytest.approx(40.0)
    m = (r.t >= 12.0) & (r.t < 20.0)
    assert np.max(np.abs(r["altitude"][m] - base["altitude"][m])) < 0.05
    assert np.max(np.abs(r["altitude"][m] - base["altitude"][m])) > 0.0


@pytest.mark.parametrize(
    "override, field",
    [
        ("dynamics.rotor_drag=[-1e-4,0]", "dynamics.rotor_drag"),
        ("dynamics.rotor_drag=[1e-4]", "dynamics.rotor_drag"),
        ("dynamics.blade_flapping=-0.01", "dynamics.blade_flapping"),
        ("dynamics.hub_height=-0.05", "dynamics.hub_height"),
    ],
)
def test_bad_values_are_named(override, field):
    with pytest.raises(quadsmc.ConfigError, match=field):
        quadsmc.load_scenario("paper", ["dynamics.model=rigid_body", override])


def test_wind_needs_some_drag():
    """Rotor drag alone lets the wind act; with no drag of any kind it is refused."""
    quadsmc.load_scenario("paper", [*DRIFTING, "wind.mean=[0,1,0]", "dynamics.rotor_drag=[1e-4,0]"])
    with pytest.raises(quadsmc.ConfigError, match="no rotor drag or blade flapping"):
        quadsmc.load_scenario("paper", [*DRIFTING, "wind.mean=[0,1,0]"])
