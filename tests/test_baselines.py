"""Baseline controllers under the shared controller interface (issue: fair comparison)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm

import quadsmc
from quadsmc.claims import evaluate_claims


def _pid_paper(disturbed: bool):
    s = quadsmc.load_scenario("paper")
    if not disturbed:
        s = s.with_overrides([f"disturbance.{i}.amplitude=0" for i in range(len(s.disturbances))])
    return dataclasses.replace(s, controller=quadsmc.PID())


@pytest.fixture(scope="module")
def pid_calm():
    return quadsmc.simulate(_pid_paper(disturbed=False))


def test_pid_stabilises_disturbance_free_paper_scenario(pid_calm):
    """From the paper's initial condition (roll, pitch, yaw 0.1 rad), without disturbances,
    the PID brings every channel back to its reference: over the last 2 s |e| < 1e-3 rad
    on the attitude and < 1e-2 m on altitude (its slowest pole, -1/s, still lags the
    reference's return transition that ends at 35 s), and the altitude error shrinks."""
    r = pid_calm
    assert r.status == "ok", r.message
    late = r.t >= 38.0
    for c in ("roll", "pitch", "yaw"):
        assert np.max(np.abs(r[f"e_{c}"][late])) < 1e-3, c
    e_alt = np.abs(r["e_altitude"])
    assert np.max(e_alt[late]) < 1e-2
    assert e_alt[-1] < np.max(e_alt[(r.t >= 35.0) & (r.t < 36.0)])


def test_pid_altitude_has_the_designed_poles():
    """With tilt compensation and gravity feed-forward the altitude error of the exact
    model obeys e''' + kd e'' + kp e' + ki e = 0; from e(0) = 1 m at rest the simulated
    altitude equals the matrix-exponential solution of that linear system to 1e-8 m."""
    pid = quadsmc.PID()
    s = quadsmc.Scenario.from_dict({"name": "pid-poles", "controller": {"kind": "pid"},
                                    "initial": {"altitude": 1.0},
                                    "solver": {"t_final": 6.0, "save_every": 10}})
    r = quadsmc.simulate(s)
    kp, ki, kd = pid.proportional[3], pid.integral[3], pid.derivative[3]
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-ki, -kp, -kd]])  # (zeta, e, e')
    expected = np.array([(expm(a * t) @ [0.0, 1.0, 0.0])[1] for t in r.t])
    np.testing.assert_allclose(r["altitude"], expected, atol=1e-8)
    assert abs(expected[-1]) < 0.05  # the check is not vacuous: the error decays


def test_pid_loses_to_the_proposed_controller_under_the_paper_disturbance():
    """Under d_z = 20 sin(t) the proposed controller's claim (altitude RMSE <= 0.05 m)
    holds and the PID's does not; claims about internals the PID lacks are left out."""
    r = quadsmc.simulate(_pid_paper(disturbed=True))
    claims = evaluate_claims(r)
    alt = next(c for c in claims if c.figure == "Fig. 1")
    assert not alt.holds and alt.value > 0.05
    assert not any("k_hat" in c.statement for c in claims)
    proposed = quadsmc.simulate(quadsmc.load_scenario("paper"))
    alt_p = next(c for c in evaluate_claims(proposed) if c.figure == "Fig. 1")
    assert alt_p.holds and alt_p.value < alt.value


def test_pid_gains_validated_before_any_work():
    with pytest.raises(quadsmc.ConfigError, match=r"controller\.derivative"):
        quadsmc.Scenario.from_dict({"controller": {"kind": "pid", "derivative": [1, 1, 1, -1]}})
    with pytest.raises(quadsmc.ConfigError, match=r"controller\.alpha"):
        quadsmc.Scenario.from_dict({"controller": {"kind": "pid", "alpha": [1, 1, 1, 1]}})
