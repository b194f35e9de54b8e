"""Between the samples of sampled control the RK4 stages evaluate the vehicle alone
(`quadsmc.sim.scalar.closed_loop.between_samples_rhs`): the same derivative, bit for bit,
as the whole closed loop (`closed_loop_rhs`), whose controller part is not used there."""

from __future__ import annotations

import numpy as np
import pytest

import quadsmc
from quadsmc.inputs.references import N_REF
from quadsmc.sim import engine
from quadsmc.sim.scalar import closed_loop as cl
from quadsmc.vehicle.assembly import E

#: Sampled scenarios with what each adds: sensor noise and motor lag (paper-realistic),
#: the position loop (figure-eight), a gust and turbulence (crazyflie-gust).
SAMPLED = ("paper-realistic", "figure-eight", "crazyflie-gust")

#: What the integrator reads of a stage besides dy (`_accumulate`, the means).
GW_READ = ("rotor_thrust", "rotor_speed", "true_view", "true_view_dot", "wind_velocity")


def _full(t, y, p):
    dy = np.full(y.size, np.nan)
    gw = np.full(cl.N_GENERAL, np.nan)
    cl.closed_loop_rhs(
        t, t, y, p.cid, p.pp, p.cp, p.rtab, p.dtab, 0, np.zeros(N_REF), np.zeros(4),
        np.zeros(4), np.zeros(6), np.zeros(cl.N_ACCEL), np.zeros(16), np.zeros(8),
        np.zeros(cl.MAX_DIAG), gw, dy,
    )  # fmt: skip
    return dy, gw


def _plant_only(t, y, p):
    dy = np.full(y.size, np.nan)
    gw = np.full(cl.N_GENERAL, np.nan)
    cl.between_samples_rhs(t, y, p.pp, p.dtab, np.zeros(4), np.zeros(6), gw, dy)
    return dy, gw


@pytest.mark.parametrize("name", SAMPLED)
def test_the_vehicle_alone_has_the_whole_loops_derivative(name):
    """At states off the trajectory (the start perturbed: attitude, rates, rotor speeds,
    the held input, the controller's and the position loop's states) and times inside the
    gust, dy and every stage value the integrator reads are the whole loop's, bit for bit;
    the controller's, the position loop's and the held input's dy are 0."""
    s = quadsmc.load_scenario(name)
    p = engine.pack(s)
    assert p.pp[E.ctrl_every] > 0 and p.pp[E.ideal] != 1.0  # sampled, general path
    rng = np.random.default_rng(7)
    n_plant, held = int(p.pp[E.nplant]), int(p.pp[E.held])
    for t in (0.0, 1.2345, 3.5, 7.25):
        y = p.y0 * (1.0 + 0.05 * rng.standard_normal(p.y0.size))
        y += 0.02 * rng.standard_normal(p.y0.size)
        dy_full, gw_full = _full(t, y, p)
        dy, gw = _plant_only(t, y, p)
        assert np.array_equal(dy, dy_full), (name, t, np.flatnonzero(dy != dy_full))
        assert np.all(np.isfinite(dy))
        assert not dy[n_plant:].any() and not dy[held : held + 4].any()
        assert dy[:n_plant].any()  # the vehicle moves
        for field in GW_READ:
            o = getattr(cl.W, field)
            n = dict(cl.STAGE.fields)[field]
            assert np.array_equal(gw[o : o + n], gw_full[o : o + n]), (name, t, field)


def test_a_scenario_with_wind_moves_the_wind_fields():
    """The comparison above sees the wind: crazyflie-gust's wind velocity is not 0 in the
    gust, so a stage that left the wind out would differ."""
    s = quadsmc.load_scenario("crazyflie-gust")
    p = engine.pack(s)
    assert p.pp[E.windy] != 0.0
    _, gw = _plant_only(3.5, p.y0.copy(), p)
    assert np.any(gw[cl.W.wind_velocity : cl.W.wind_velocity + 3] != 0.0)
