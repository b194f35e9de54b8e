"""The vehicle presets (`quadsmc.vehicle.params.CRAZYFLIE_2`, `HUMMINGBIRD`) and their
built-in scenarios: each flies `figure-eight` and `gust` within the bounds stated here
(docs/gains.md, "Two vehicles"), and the Crazyflie's slow motors need the adaptation its
files choose."""

from __future__ import annotations

import numpy as np
import pytest

import quadsmc
from quadsmc.vehicle.params import CRAZYFLIE_2, HUMMINGBIRD

#: scenario -> (horizontal error RMS bound, m, or None for the gust's free drift; largest
#: altitude error, m; largest roll/pitch error, rad; largest k_hat of any channel), after
#: 5 s (the climb)
BOUNDS = {
    "crazyflie-figure-eight": (0.2, 0.02, 0.06, 3.0),
    "crazyflie-gust": (None, 0.03, 0.3, 3.0),
    "hummingbird-figure-eight": (0.25, 0.02, 0.005, 150.0),
    "hummingbird-gust": (None, 0.02, 0.002, 150.0),
}


def _errors(r):
    m = r.t >= 5.0
    ref = {a: r[f"ref_{a}"][m] if f"ref_{a}" in r.signals else 0.0 for a in "xy"}
    horizontal = np.hypot(r["x"][m] - ref["x"], r["y"][m] - ref["y"])
    altitude = np.max(np.abs(r["altitude"][m] - r["ref_altitude"][m]))
    tilt = max(np.max(np.abs(r[c][m] - r[f"ref_{c}"][m])) for c in ("roll", "pitch"))
    k_hat = max(np.max(r[f"k_hat_{c}"]) for c in ("roll", "pitch", "yaw", "altitude"))
    return float(np.sqrt(np.mean(horizontal**2))), float(altitude), float(tilt), float(k_hat)


@pytest.fixture(scope="module")
def flights():
    out = {}
    for kind in ("figure-eight", "gust"):  # one batch per length
        names = [n for n in BOUNDS if n.endswith(kind)]
        out |= dict(zip(names, quadsmc.simulate_batch([quadsmc.load_scenario(n) for n in names])))
    return out


@pytest.mark.parametrize("name", list(BOUNDS))
def test_each_preset_flies_within_its_bounds(flights, name):
    r = flights[name]
    assert r.ok, r.message
    assert r.t[-1] == pytest.approx(r.scenario.solver.t_final)
    horizontal, altitude, tilt, k_hat = _errors(r)
    h_bound, alt_bound, tilt_bound, k_bound = BOUNDS[name]
    if h_bound is not None:
        assert horizontal < h_bound, horizontal
    assert altitude < alt_bound, altitude
    assert tilt < tilt_bound, tilt
    assert k_hat < k_bound, k_hat


def test_the_controller_designs_with_the_vehicle_it_flies():
    for name, preset in (
        ("crazyflie-gust", CRAZYFLIE_2),
        ("hummingbird-figure-eight", HUMMINGBIRD),
    ):
        s = quadsmc.load_scenario(name)
        assert s.plant == preset and s.model == preset, name


def test_the_papers_adaptation_loses_the_crazyflie():
    """With eq. (42) at the paper's rate (0.5) the Crazyflie's 72 ms motors leave a limit
    cycle on which k_hat grows without bound: the vehicle is lost before 45 s of the
    figure-eight (the file's choice, a tenth of the rate with leakage, flies it)."""
    s = quadsmc.load_scenario(
        "crazyflie-figure-eight",
        ["controller.adaptation_law=paper", "controller.adaptation_rate=[0.5,0.5,0.5,0.5]"],
    )
    r = quadsmc.simulate(s)
    assert not r.ok and r.t[-1] < 45.0


def test_a_preset_replaces_the_base_vehicle_and_fields_beside_it_change_it(tmp_path):
    path = tmp_path / "heavy.toml"
    path.write_text(
        'extends = "crazyflie-gust"\nname = "heavy"\n[plant]\npreset = "HUMMINGBIRD"\nmass = 0.6\n'
    )
    s = quadsmc.load_scenario(str(path))
    assert s.plant.mass == 0.6 and s.plant.arm_length == HUMMINGBIRD.arm_length
    # the design model stays the base's (a file that changes [plant] alone changes the
    # true vehicle only)
    assert s.model == CRAZYFLIE_2


@pytest.mark.parametrize(
    "vehicle, preset", [("crazyflie", CRAZYFLIE_2), ("hummingbird", HUMMINGBIRD)]
)
def test_the_presets_hold_rotorpys_numbers(vehicle, preset):
    pytest.importorskip("rotorpy")
    from quadsmc.interop.rotorpy_frames import plant_params_from_rotorpy
    from quadsmc.interop.rotorpy_setup import rotorpy_quad_params

    theirs = plant_params_from_rotorpy(rotorpy_quad_params(vehicle))
    for field in ("mass", "arm_length", "inertia_x", "inertia_y", "inertia_z"):
        assert getattr(preset, field) == pytest.approx(getattr(theirs, field), rel=1e-9), field
    assert preset.thrust_factor == theirs.thrust_factor
    assert preset.drag_factor == theirs.drag_factor


def test_rotorpys_crazyflie_tuning_is_the_scenarios_gains():
    """`quadsmc.interop.rotorpy_setup.TUNINGS["crazyflie"]` flies RotorPy's Crazyflie with
    the gains of the crazyflie-* scenarios: held equal here, not kept by hand."""
    from quadsmc.interop.rotorpy_setup import TUNINGS

    c = quadsmc.load_scenario("crazyflie-figure-eight").controller
    for field, value in TUNINGS["crazyflie"]["controller"]["asotbsmc"].items():
        assert getattr(c, field) == value, field
