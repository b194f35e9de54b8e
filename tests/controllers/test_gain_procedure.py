"""docs/gains.md's procedure, checked on the closed loop: once the sliding layers have
reached, the tracking error obeys e'' + alpha e' + kappa e = 0 (eq. 28 with zeta_gain =
kappa), so its slowest decay rate is the smaller root of s^2 + alpha s + kappa."""

from __future__ import annotations

import numpy as np
import pytest

import quadsmc

#: Hold the initial roll error of 0.1 rad (no reference motion, no disturbance) and watch
#: it decay.
HOLD = ["reference=[]", "disturbance=[]", "solver.save_every=40"]


def _decay_rate(alpha, kappa, t0, t1):
    s = quadsmc.load_scenario(
        "paper",
        [*HOLD, f"solver.t_final={t1}", f"controller.alpha=[{alpha}, 2, 2, 3]",
         f"controller.zeta_gain=[{kappa}, 1, 1, 1]"],
    )  # fmt: skip
    r = quadsmc.simulate(s)
    assert r.ok, r.message
    m = (r.t >= t0) & (r.t <= t1)
    slope = np.polyfit(r.t[m], np.log(np.abs(r["roll"][m])), 1)[0]
    return -slope


def _slow_pole(alpha, kappa):
    return (alpha - np.sqrt(alpha**2 - 4 * kappa)) / 2


@pytest.mark.parametrize(
    "alpha, kappa, window",
    [
        (10.0, 1.0, (10.0, 40.0)),  # the paper's roll: a 0.10 rad/s pole
        (5.0, 4.0, (6.0, 12.0)),  # kappa = 4 moves it to 1 rad/s (the other at 4)
    ],
)
def test_the_error_decays_at_the_slow_pole(alpha, kappa, window):
    rate = _decay_rate(alpha, kappa, *window)
    assert rate == pytest.approx(_slow_pole(alpha, kappa), rel=0.05)


def test_the_paper_caps_the_error_bandwidth_at_one_rad_per_s():
    """With kappa = 1 no alpha makes the slow pole faster than 1 rad/s; the procedure's
    alpha = 2 omega, kappa = omega^2 puts both at -omega."""
    alphas = np.linspace(2.0, 50.0, 100)
    assert np.all(_slow_pole(alphas, 1.0) <= 1.0 + 1e-12)
    for omega in (2.0, 5.0, 10.0):
        assert _slow_pole(2 * omega, omega**2) == pytest.approx(omega)
