"""Ground effect (`quadsmc.vehicle.assembly.Dynamics.ground_effect`, Cheeseman & Bennett
1955): near the ground each rotor gives 1 / (1 - (R / 4h)^2) times its thrust; far from it,
nothing changes."""

from __future__ import annotations

import numpy as np
import pytest

import quadsmc

HOVER_ON_THE_GROUND = [
    "dynamics.model=rigid_body",
    "reference=[]",
    "disturbance=[]",
    "initial.roll=0",
    "initial.pitch=0",
    "initial.yaw=0",
    "solver.t_final=6",
]


def _gain(radius, height):
    h = max(height, radius / 2)
    return 1.0 / (1.0 - (radius / (4.0 * h)) ** 2)


@pytest.mark.parametrize("radius, height", [(0.1, 0.1), (0.12, 0.05), (0.1, 1.0)])
def test_hover_at_zero_needs_less_rotor_speed(radius, height):
    """Held at altitude 0, the rotors give m g between them (the recorded thrusts) from
    the speeds that would give m g / gain out of ground effect."""
    s = quadsmc.load_scenario(
        "paper",
        [*HOVER_ON_THE_GROUND, "dynamics.ground_effect=true",
         f"dynamics.rotor_radius={radius}", f"dynamics.rotor_height={height}"],
    )  # fmt: skip
    r = quadsmc.simulate(s)
    assert r.ok, r.message
    late = r.t > 4.0
    k = s.plant.thrust_factor
    thrust = sum(r[f"thrust_{j}"][late] for j in range(1, 5))
    speed2 = sum(r[f"rotor_speed_{j}"][late] ** 2 for j in range(1, 5))
    mg = s.plant.mass * s.plant.gravity
    assert np.mean(thrust) == pytest.approx(mg, rel=1e-3)
    assert np.mean(k * speed2) == pytest.approx(mg / _gain(radius, height), rel=1e-3)


def test_far_from_the_ground_nothing_changes():
    """At 10 m (10-20 s of the paper's manoeuvre, 2.5 cm of rotor above 100 radii) the
    altitude and roll follow the same course within 1e-5 with and without the model."""
    base = ["dynamics.model=rigid_body", "solver.t_final=20"]
    a = quadsmc.simulate(quadsmc.load_scenario("paper", base))
    b = quadsmc.simulate(quadsmc.load_scenario("paper", [*base, "dynamics.ground_effect=true"]))
    m = (a.t >= 12.0) & (a.t < 20.0)
    for name in ("altitude", "roll"):
        assert np.max(np.abs(a[name][m] - b[name][m])) < 1e-5, name
    # and on the ground it did differ: the rotors ran slower before the climb
    early = a.t < 7.0
    assert np.mean(b["rotor_speed_1"][early]) < 0.99 * np.mean(a["rotor_speed_1"][early])


@pytest.mark.parametrize("field", ["rotor_radius", "rotor_height"])
def test_bad_ground_effect_geometry_is_named(field):
    with pytest.raises(quadsmc.ConfigError, match=f"dynamics.{field} = 0"):
        quadsmc.load_scenario("paper", ["dynamics.model=rigid_body", f"dynamics.{field}=0"])
