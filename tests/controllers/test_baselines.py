"""Baseline controllers under the shared controller interface (issue: fair comparison)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm

import quadsmc
from quadsmc.studies.claims import evaluate_claims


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
    s = quadsmc.Scenario.from_dict(
        {
            "name": "pid-poles",
            "controller": {"kind": "pid"},
            "initial": {"altitude": 1.0},
            "solver": {"t_final": 6.0, "save_every": 10},
        }
    )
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


# ----------------------------------------------------------------- every baseline
from quadsmc.metrics.formulas import channel_metrics  # noqa: E402
from quadsmc.studies.comparison import ABLATIONS, BASELINES, controller_names, controller_table  # noqa: E402

#: Gains tables that make the comparison use every baseline's documented defaults instead
#: of the tuned gains shipped with the package.
DEFAULT_GAINS = {n: {"kind": n} for n in BASELINES}


@pytest.fixture(scope="module", params=["shipped", "defaults"])
def calm_runs(request):
    """Every comparison entry on the disturbance-free paper manoeuvre, one batch per
    controller kernel (as `quadsmc compare` runs them), with the shipped tuned gains and
    with the documented defaults."""
    from quadsmc.studies.comparison import compare

    gains = DEFAULT_GAINS if request.param == "defaults" else None
    return compare(quadsmc.load_scenario("no_disturbance"), gains=gains)


@pytest.mark.parametrize("name", controller_names())
def test_every_controller_stabilises_the_disturbance_free_scenario(calm_runs, name):
    """From the paper's initial condition (0.1 rad on roll, pitch and yaw), without Delta f
    and d_z, every baseline and ablation tracks the manoeuvre: over the last 2 s, after the
    return to 0 m, |e| < 2e-3 rad on the attitude and < 1e-2 m on altitude."""
    r = calm_runs.result(name)
    assert r.status == "ok", r.message
    late = r.t >= 38.0
    for c in ("roll", "pitch", "yaw"):
        assert np.max(np.abs(r[c][late] - r[f"ref_{c}"][late])) < 2e-3, c
    assert np.max(np.abs(r["altitude"][late] - r["ref_altitude"][late])) < 1e-2


def _design_model_altitude(kind, **gains):
    """Altitude step of 1 m from rest on the exact design model (no disturbance)."""
    return quadsmc.Scenario.from_dict(
        {
            "name": "altitude-step",
            "controller": {"kind": kind, **gains},
            "initial": {"altitude": 1.0},
            "solver": {"t_final": 6.0, "save_every": 1},
        }
    )


def test_backstepping_lyapunov_derivative_matches_finite_differences():
    """Bouabdallah & Siegwart's V = (e^2 + lambda chi^2 + z2^2)/2 on the altitude channel of
    the exact model: its finite-difference derivative equals -c1 e^2 - c2 z2^2 (to 1e-4
    relative, the differencing error at 1 ms), and V never increases."""
    ctrl = quadsmc.IntegralBackstepping()
    r = quadsmc.simulate(_design_model_altitude("integral_backstepping"))
    c1, c2, lam = ctrl.error_gain[3], ctrl.rate_error_gain[3], ctrl.integral_gain[3]
    e, z2, chi = r["e_altitude"], r["rate_error_altitude"], r["chi_altitude"]
    v = 0.5 * (e**2 + lam * chi**2 + z2**2)
    vdot_fd = np.gradient(v, r.t)
    vdot = -c1 * e**2 - c2 * z2**2
    inner = slice(2, -2)
    np.testing.assert_allclose(
        vdot_fd[inner], vdot[inner], rtol=1e-4, atol=1e-4 * np.max(np.abs(vdot))
    )
    assert np.all(np.diff(v) <= 1e-12 * v[0])
    assert v[-1] < 1e-3 * v[0]


def test_integral_backstepping_altitude_has_the_stated_poles():
    """The altitude error of the exact model obeys
    e''' + (c1 + c2) e'' + (1 + lambda + c1 c2) e' + c2 lambda e = 0 (module docstring):
    from e(0) = 1 m the simulation equals the matrix-exponential solution to 1e-8 m."""
    from scipy.linalg import expm

    ctrl = quadsmc.IntegralBackstepping()
    r = quadsmc.simulate(_design_model_altitude("integral_backstepping"))
    c1, c2, lam = ctrl.error_gain[3], ctrl.rate_error_gain[3], ctrl.integral_gain[3]
    # state (chi, e, e'): chi' = e, e'' = a = -(c1 + c2) e' - (1 + lam + c1 c2) e - c2 lam chi
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-c2 * lam, -(1 + lam + c1 * c2), -(c1 + c2)]])
    expected = np.array([(expm(a * t) @ [0.0, 1.0, 0.0])[1] for t in r.t])
    np.testing.assert_allclose(r["altitude"], expected, atol=1e-8)
    assert abs(expected[-1]) < 0.05


def _roll_sliding_residual(kind, dt):
    """Largest |s_roll| over 2-7 s of the hover manoeuvre from roll 0.1 rad (no
    disturbance, references held before 7 s), and the first time |s| fell below 1e-5."""
    s = quadsmc.load_scenario("no_disturbance", [f"solver.dt={dt}", "solver.t_final=7"])
    r = quadsmc.simulate(s.with_controller({"kind": kind}))
    assert r.status == "ok", r.message
    sl = np.abs(r["sliding_roll"])
    hit = np.flatnonzero(sl < 1e-5)
    return float(np.max(sl[r.t >= 2.0])), (float(r.t[hit[0]]) if hit.size else None)


def test_super_twisting_reaches_its_sliding_set_in_finite_time_with_second_order_accuracy():
    """Super-twisting reaches s = 0 in finite time: |s_roll| falls below 1e-5 within 1 s
    (from s(0) = lambda e(0) = 0.2 rad/s) and stays at the discretisation level, which is
    O(dt^2) for a second-order sliding mode (Levant 1993): halving dt divides it by 3..5.
    First-order sgn SMC on the same task keeps s at O(dt) only: halving dt divides its
    residual by 1.5..2.5."""
    sta_1, t_hit = _roll_sliding_residual("super_twisting", 1e-3)
    sta_2, _ = _roll_sliding_residual("super_twisting", 5e-4)
    assert t_hit is not None and t_hit < 1.0
    assert sta_1 < 1e-5
    assert 3.0 < sta_1 / sta_2 < 5.0
    smc_1, _ = _roll_sliding_residual("smc", 1e-3)
    smc_2, _ = _roll_sliding_residual("smc", 5e-4)
    assert 1.5 < smc_1 / smc_2 < 2.5
    assert smc_1 > 10 * sta_1


def test_the_terminal_exponent_is_what_makes_s_reach_zero_in_finite_time():
    """Ablation gamma = 1 (terminal=false): starting on sigma = 0, s' = -beta s, an
    exponential; at the terminal controller's reaching time t_r of eq. (36) its |s| is still
    s0 exp(-beta t_r) (to 1 %), far above the band the terminal controller has reached."""
    from test_theory import SLIDING_START

    term = quadsmc.simulate(quadsmc.load_scenario("paper", list(SLIDING_START)))
    lin = quadsmc.simulate(
        quadsmc.load_scenario("paper", list(SLIDING_START) + ["controller.terminal=false"])
    )
    ctrl = term.scenario.controller
    beta, gam, eps = ctrl.beta[0], ctrl.gamma[0], ctrl.singularity_epsilon
    s0 = abs(term["s_roll"][0])
    t_r = s0 ** (1 - gam) / (beta * (1 - gam))
    k = int(np.searchsorted(term.t, t_r))
    assert abs(term["s_roll"][k]) <= eps
    assert abs(lin["s_roll"][k]) == pytest.approx(s0 * np.exp(-beta * term.t[k]), rel=1e-2)
    assert abs(lin["s_roll"][k]) > 10 * eps


@pytest.fixture(scope="module")
def disturbed_runs():
    from quadsmc.studies.comparison import compare

    return compare(
        quadsmc.load_scenario("paper", ["solver.dt=1e-3", "solver.save_every=2"]),
        (
            "asotbsmc",
            "smc",
            "smc_boundary_layer",
            "adaptive_smc",
            "asotbsmc_first_order",
            "asotbsmc_fixed_gain",
        ),
        gains=DEFAULT_GAINS,
        window=(0.0, 40.0),
    )


def test_sign_smc_has_a_larger_total_variation_of_u_than_the_proposed_controller(disturbed_runs):
    """The paper's chattering claim, as an assertion: at the same step (1 ms), the control
    of first-order sgn SMC varies at least 10x more than the proposed controller's on roll
    and on altitude, and so does the ablation without the second layer."""
    rows = {r["controller"]: r for r in disturbed_runs.rows}
    for c in ("roll", "altitude"):
        ours = rows["asotbsmc"][f"{c}.control_tv"]
        assert rows["smc"][f"{c}.control_tv"] > 10 * ours, c
        assert rows["asotbsmc_first_order"][f"{c}.control_tv"] > 10 * ours, c
        # a boundary layer removes the chattering: same order as the proposed controller
        assert rows["smc_boundary_layer"][f"{c}.control_tv"] < 3 * ours, c


def test_plestan_gain_grows_under_the_disturbance_and_shrinks_after(disturbed_runs):
    """Plestan et al.'s law: K_altitude rises while d_z = 20 sin t acts (20-30 s) to the
    order of the disturbance, and unlike eq. (42) decreases again once it has gone (slowly:
    inside the threshold K' = -Kbar |s| is small)."""
    r = disturbed_runs.result("adaptive_smc")
    k = r["k_adaptive_altitude"]
    during = (r.t > 20) & (r.t < 30)
    assert np.max(k[during]) > 10.0
    assert k[-1] < 0.8 * np.max(k[during])
    assert np.all(np.diff(k[r.t > 36.0]) <= 0.0)
    fixed = disturbed_runs.result("asotbsmc_fixed_gain")
    assert np.ptp(fixed["k_hat_altitude"]) == 0.0  # the ablation really holds k_hat


def test_baseline_gains_validated_with_the_valid_names():
    with pytest.raises(quadsmc.ConfigError, match=r"controller\.switching_gain"):
        quadsmc.Scenario.from_dict({"controller": {"kind": "smc", "switching_gain": [1, 1, 1, -1]}})
    with pytest.raises(quadsmc.ConfigError, match="slope"):
        quadsmc.Scenario.from_dict({"controller": {"kind": "super_twisting", "alpha": [1] * 4}})
    with pytest.raises(quadsmc.ConfigError, match="valid controllers are .*super_twisting"):
        controller_table("supertwist", quadsmc.load_scenario("paper"))


def test_ablations_are_options_of_the_proposed_controller():
    s = quadsmc.load_scenario("paper")
    for name, (options, _) in ABLATIONS.items():
        table, _ = controller_table(name, s)
        assert table["kind"] == "asotbsmc" and all(table[k] == v for k, v in options.items())
    assert set(BASELINES) <= set(quadsmc.CONTROLLERS)


def test_packed_layouts_are_complete_and_disjoint():
    """Each baseline packs every gain at the offset its compiled code reads (the module's
    C_* constants, unpacked from the layout its class packs with) and the design model
    after them: the gain blocks must not overlap, must fill cp up to the model, each gain
    must land at its offset, and every validated field but the initial gain is packed."""
    import importlib

    from quadsmc.controllers.base import ChannelGainController

    model = quadsmc.PAPER_2015
    for name, cls in quadsmc.CONTROLLERS.items():
        if not issubclass(cls, ChannelGainController):
            continue
        mod = importlib.import_module(cls.__module__)
        layout = cls.params_layout
        assert layout is mod.PARAMS, name
        gains = dict(zip([f for f, _ in layout.fields], layout.offsets))
        assert gains.pop("model") == mod.C_MODEL == mod.N_CPARAM - len(model.pack()), name
        assert sorted(gains.values()) == list(range(0, mod.C_MODEL, 4)), name
        ctrl = cls()
        cp = ctrl.pack(model)
        assert cp.size == mod.N_CPARAM
        np.testing.assert_array_equal(cp[mod.C_MODEL :], model.pack())
        for fname, off in gains.items():
            np.testing.assert_array_equal(cp[off : off + 4], getattr(ctrl, fname), err_msg=name)
        assert set(gains) | {"initial_gain"} >= set(cls.specs), name


@pytest.mark.parametrize("name", BASELINES + ("asotbsmc_first_order",))
def test_held_sign_evaluation_matches_per_stage(name):
    """With sgn() held over each RK4 step (what a sampled implementation does) every
    controller stays bounded and tracks like the per-stage run: altitude RMSE within a
    factor 2 and an absolute 1e-3 m. Starts the Plestan gain at 0 so it crosses its floor
    (a stage that skips the branch must still leave a held sign)."""
    runs = {}
    for mode in ("per_stage", "held"):
        s = quadsmc.load_scenario("paper", ["solver.t_final=25", f"solver.sign_evaluation={mode}"])
        table = {"kind": name} if name in BASELINES else {"kind": "asotbsmc", "second_layer": False}
        if name == "adaptive_smc":
            table["initial_gain"] = [0.0] * 4
        runs[mode] = quadsmc.simulate(s.with_controller(table))
        assert runs[mode].status == "ok", (mode, runs[mode].message)
    rm = {k: channel_metrics(r, (0.0, 25.0))["altitude"]["rmse"] for k, r in runs.items()}
    assert rm["held"] <= 2 * rm["per_stage"] + 1e-3, rm
