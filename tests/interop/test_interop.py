"""python-control interoperability: the exported plant and controller reproduce quadsmc."""

from __future__ import annotations

import numpy as np
import pytest

import quadsmc

control = pytest.importorskip("control")

from quadsmc.interop.python_control import closed_loop, controller_system, plant_system  # noqa: E402


def _compare(scenario, rtol_kw, names=("roll", "pitch", "yaw", "altitude")):
    r = quadsmc.simulate(scenario)
    sys, x0 = closed_loop(scenario)
    resp = control.input_output_response(
        sys, r.t, 0, x0, solve_ivp_method="RK45", solve_ivp_kwargs=rtol_kw
    )
    return {
        n: float(np.max(np.abs(resp.outputs[j] - r[n])))
        for j, n in enumerate(quadsmc.vehicle.paper_model.STATE_NAMES)
        if n in names
    }


def test_python_control_reproduces_the_pid_closed_loop():
    """PID on the disturbance-free manoeuvre, 3 s: control.input_output_response of the
    exported plant + controller (RK45, rtol 1e-9) equals quadsmc's RK4 run to 1e-8."""
    s = quadsmc.load_scenario("no_disturbance", ["solver.t_final=3", "solver.save_every=10"])
    d = _compare(s.with_controller({"kind": "pid"}), dict(rtol=1e-9, atol=1e-11))
    assert max(d.values()) < 1e-8, d


@pytest.mark.slow
def test_python_control_reproduces_the_proposed_controller():
    """The proposed controller (sgn in its derivative; max step 1 ms as quadsmc's RK4),
    0.5 s from the paper's initial attitude: the same run to 1e-6."""
    s = quadsmc.load_scenario("paper", ["solver.t_final=0.5", "solver.save_every=10"])
    d = _compare(s, dict(rtol=1e-8, atol=1e-10, max_step=1e-3))
    assert max(d.values()) < 1e-6, d


def test_linearised_plant_at_hover():
    """control.linearize of the exported plant at hover: B = diag(1/Ix, 1/Iy, 1/Iz, 1/m) on
    the channel accelerations (eq. 20) and x'' = -g theta, y'' = g phi (eq. 16)."""
    s = quadsmc.load_scenario("no_disturbance")
    p = s.plant
    lin = control.linearize(plant_system(s), np.zeros(12), [0, 0, 0, p.mass * p.gravity])
    np.testing.assert_allclose(
        np.diag(lin.B[6:10]),
        [1 / p.inertia_x, 1 / p.inertia_y, 1 / p.inertia_z, 1 / p.mass],
        rtol=1e-6,
    )
    assert lin.A[10, 1] == pytest.approx(-p.gravity, rel=1e-6)
    assert lin.A[11, 0] == pytest.approx(p.gravity, rel=1e-6)
    np.testing.assert_allclose(lin.A[0:6, 6:12], np.eye(6), atol=1e-9)
    assert controller_system(s).ninputs == 12


def test_only_the_ideal_plant_is_exported():
    with pytest.raises(ValueError, match="only the ideal paper plant"):
        plant_system(quadsmc.load_scenario("paper-realistic"))
