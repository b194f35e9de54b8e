"""paper-realistic flies with what a flight computer has: the extended-state observer's
accelerations (``acceleration_source = "observer"``) and eq. (42) stopped while the thrust
is held at a bound (``adaptation_saturation = "freeze"``). Each bound below is stated in
docs/realistic.md and fails for the paper's law or for the differentiator."""

from __future__ import annotations

import numpy as np
import pytest

import quadsmc

#: d_z = 20 sin t acts on 20-30 s (eq. 63).
DZ_END = 30.0
#: k_hat_4 stays below this over the 40 s (the paper's law: above 4,000).
K_HAT_ALTITUDE_BOUND = 400.0
#: The thrust leaves its bound this soon after d_z ends (s).
LEAVES_SATURATION_WITHIN = 0.1
#: Total variation of the thrust over 31-40 s, N/s (the paper's law: 700-1,000).
THRUST_VARIATION_BOUND = 300.0


def _run(*overrides):
    return quadsmc.simulate(quadsmc.load_scenario("paper-realistic", list(overrides)))


@pytest.fixture(scope="module")
def flight():
    r = _run()
    assert r.ok, r.message
    return r


def _saturated(r):
    c = r.scenario.controller
    T = r["thrust"]
    return T <= c.thrust_min + 1e-6, T >= c.thrust_max - 1e-6


def leaves_saturation_after(r, t0=DZ_END):
    """Seconds from t0 until the thrust is first off its bounds."""
    lo, hi = _saturated(r)
    j = int(np.searchsorted(r.t, t0))
    while j < r.t.size and (lo[j] or hi[j]):
        j += 1
    return float(r.t[min(j, r.t.size - 1)] - t0)


def thrust_variation(r, a=31.0, b=40.0):
    """Total variation of the recorded thrust over [a, b], per second (N/s)."""
    m = (r.t >= a) & (r.t <= b)
    return float(np.sum(np.abs(np.diff(r["thrust"][m]))) / (b - a))


def test_defaults_are_the_flight_ready_ones(flight):
    c = flight.scenario.controller
    assert (c.acceleration_source, c.adaptation_saturation) == ("observer", "freeze")
    assert flight.t[-1] == pytest.approx(40.0)


def test_k_hat_bounded_and_the_thrust_recovers(flight):
    """k_hat_4 stays below K_HAT_ALTITUDE_BOUND; after d_z the thrust leaves saturation within
    LEAVES_SATURATION_WITHIN, never returns to full thrust after 31 s and varies less than
    THRUST_VARIATION_BOUND."""
    assert flight["k_hat_altitude"].max() < K_HAT_ALTITUDE_BOUND
    assert leaves_saturation_after(flight) < LEAVES_SATURATION_WITHIN
    lo, hi = _saturated(flight)
    assert not np.any(hi[flight.t >= 31.0])
    assert thrust_variation(flight) < THRUST_VARIATION_BOUND


def test_the_paper_adaptation_winds_up_on_the_same_flight():
    """The same flight with eq. (42) integrating at the bounds: every bound above fails."""
    r = _run("controller.adaptation_saturation=integrate")
    assert r.ok, r.message
    assert r["k_hat_altitude"].max() > 10 * K_HAT_ALTITUDE_BOUND
    assert leaves_saturation_after(r) > LEAVES_SATURATION_WITHIN
    assert thrust_variation(r) > 2 * THRUST_VARIATION_BOUND


def test_the_differentiator_loses_the_vehicle_the_observer_keeps(flight):
    """With the robust exact differentiator (its default bound) the vehicle is lost before
    40 s; with the observer it tracks the roll sinusoid and the altitude at 10 m (10-20 s)."""
    est = _run("controller.acceleration_source=estimated")
    assert not est.ok and est.t[-1] < 40.0
    m = quadsmc.channel_metrics(flight, (10.0, 20.0))
    assert m["altitude"]["rmse"] < 5e-3
    assert m["roll"]["rmse"] < 2e-3


def test_freeze_changes_nothing_without_bounds():
    """With the paper's unbounded thrust the conditional adaptation never acts: the paper
    run is the same bit for bit."""
    a = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=25"]))
    b = quadsmc.simulate(
        quadsmc.load_scenario(
            "paper", ["solver.t_final=25", "controller.adaptation_saturation=freeze"]
        )
    )
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


OBSERVER_BANDWIDTH = 50.0  # rad/s, the default


def test_observer_estimates_the_true_acceleration_on_the_ideal_plant():
    """On the paper's plant (no noise) the observer's acceleration follows the true one
    within its lag: the RMS error (t > 1 s) is below 2 / omega_o times the RMS jerk on every
    channel, and its disturbance estimate lags d_z = 20 sin t (eq. 63) by at most the
    steady ramp error of two poles at -omega_o, 2 max|d_z'| / omega_o = 0.8 m/s^2, following
    -(2 / omega_o) d_z' (the observer's designed lag) within 0.05 m/s^2."""
    r = quadsmc.simulate(
        quadsmc.load_scenario(
            "paper", ["controller.acceleration_source=observer", "solver.t_final=25"]
        )
    )
    assert r.ok, r.message
    m = r.t > 1.0
    lag = 2.0 / OBSERVER_BANDWIDTH
    for ch in ("roll", "pitch", "yaw", "altitude"):
        true = np.gradient(r[f"{ch}_rate"], r.t)
        jerk = np.gradient(true, r.t)
        err = np.sqrt(np.mean((r[f"accel_used_{ch}"] - true)[m] ** 2))
        assert err < lag * np.sqrt(np.mean(jerk[m] ** 2)), ch
    late = (r.t > 22.0) & (r.t < 25.0)
    t = r.t[late]
    lagging = r["eso_disturbance_altitude"][late] - 20.0 * np.sin(t)
    assert np.max(np.abs(lagging)) < 1.02 * lag * 20.0
    # and it lags as designed: d_hat - d = -(2 / omega_o) d' to first order (the second-order
    # term, 6 d'' / omega_o^2, is below 0.05 m/s^2 here)
    assert np.max(np.abs(lagging + lag * 20.0 * np.cos(t))) < 0.05


@pytest.mark.parametrize("u_altitude, held", [(30.0, 25.35), (-2.0, 0.313), (10.0, 10.0)])
def test_observer_models_the_thrust_the_rotors_are_commanded(u_altitude, held):
    """The observer's model input is the thrust as held within thrust_min, thrust_max (what
    the plant is commanded), not the integrated state beyond them: at a state with u_4 =
    ``u_altitude`` and d_hat_4 = 0.7 m/s^2, a_4 = c phi c theta held / m - g + d_hat_4."""
    from quadsmc.sim.engine import evaluate, pack

    s = quadsmc.load_scenario(
        "paper",
        ["controller.acceleration_source=observer", "controller.thrust_min=0.313",
         "controller.thrust_max=25.35"],
    )  # fmt: skip
    p = pack(s)
    y = p.y0.copy()
    labels = list(p.labels)
    y[labels.index("u_altitude")] = u_altitude
    y[labels.index("eso_disturbance_altitude")] = 0.7
    a = evaluate(s, [0.0], y[None])["accel_used_altitude"][0]
    c = np.cos(s.initial[0]) * np.cos(s.initial[1])
    assert a == pytest.approx(c * held / s.model.mass - s.model.gravity + 0.7, rel=1e-12)
