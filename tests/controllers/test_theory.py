"""The controller's theory, checked on simulated closed loops.

Derivatives against finite differences (eqs. 28-40 with erratum E9), the closed-loop sigma
identity (docs/derivation.md §2.1), the reaching laws of eq. (36) and the corrected
eq. (46), the Lyapunov function of eq. (47), continuity of u (eqs. 39-43), the adaptation
law eq. (42), the sign-evaluation option and the scipy cross-check.
"""

from __future__ import annotations

import numpy as np
import pytest

import quadsmc
from conftest import ATTITUDE, CHANNELS, NO_DISTURBANCE, NO_REFERENCE, first_time, paper
from quadsmc.sim import engine

EPS = np.finfo(float).eps


# --------------------------------------------------------------------------- 1. FD checks
SMOOTH = (
    "controller.rotor_rate_model=exact",
    "controller.initial_gain=0",
    "controller.use_adaptation=false",
    # eq. (28)'s zeta weighted (zeta_gain, the paper's is 1): its derivatives carry it too
    "controller.zeta_gain=[4, 2, 3, 1.5]",
    "disturbance.3.amplitude=0",
    "solver.dt=1e-4",
    "solver.save_every=1",
    "solver.t_final=12",
)


@pytest.fixture(scope="module")
def smooth_run():
    """A closed loop without any switching: k_hat = 0 and frozen removes sgn(sigma),
    d_z (which jumps) is off, Omega' is modelled exactly. Every signal is then smooth
    except where r'''' jumps (the knots of the septic transitions)."""
    r = quadsmc.simulate(paper(*SMOOTH))
    assert r.status == "ok", r.message
    return r


def _knots(scenario):
    """Times where the references' fourth derivative jumps (derivation §6.5)."""
    out = []
    for term in scenario.reference:
        if term.kind == "smooth_step":
            out += [term.t_start, term.t_start + term.duration]
        elif term.kind == "sinusoid":
            out += [
                term.t_start,
                term.t_start + term.duration,
                term.t_end - term.duration,
                term.t_end,
            ]
    return out


DERIVATIVE_PAIRS = [
    ("f_{c}", "fdot_{c}"),
    ("g_{c}", "gdot_{c}"),
    ("mu_{c}", "mudot_{c}"),
    ("mudot_{c}", "muddot_{c}"),
    ("s_{c}", "sdot_{c}"),
    ("ref_{c}", "ref_{c}_d1"),
    ("ref_{c}_d1", "ref_{c}_d2"),
    ("ref_{c}_d2", "ref_{c}_d3"),
    ("u_{c}", "udot_{c}"),
]


@pytest.mark.parametrize("channel", CHANNELS)
@pytest.mark.parametrize("pair", DERIVATIVE_PAIRS, ids=lambda p: f"{p[0]}->{p[1]}")
def test_derivatives_match_finite_differences(smooth_run, channel, pair):
    """Each reported derivative is the time derivative of its signal along the run:
    f' and g' of eq. (18)/(20) (erratum E9with Omega' exact), mu' and mu'' of eq. (28),
    s' of eq. (33), the reference derivatives r', r'', r''' of the C^3 references and
    u' of eqs. (39)-(43). Central differences at h = 1e-4 s have a truncation error
    h^2/6 |x'''| ~ 1e-8 relative and a round-off error ~ eps X / h, X the magnitude of
    the states the signal is computed from (up to ~10: altitude in m); the tolerance is
    1e-4 of the derivative's scale plus 1e3 eps max(|x|, 10) / h. Samples within 3 steps of a knot
    of the references (where r'''' jumps, so the central difference of r'' has an O(h)
    error) are left out."""
    r = smooth_run
    x = r[pair[0].format(c=channel)]
    d = r[pair[1].format(c=channel)]
    fd = np.gradient(x, r.t)
    h = r.scenario.solver.dt
    keep = np.ones(r.t.size, bool)
    keep[:3] = keep[-3:] = False
    for k in _knots(r.scenario):
        keep &= np.abs(r.t - k) > 3.5 * h
    scale = max(np.max(np.abs(d[keep])), np.max(np.abs(fd[keep])))
    tol = 1e-4 * scale + 1e3 * EPS * max(np.max(np.abs(x)), 10.0) / h
    err = np.abs(fd - d)[keep]
    worst = int(np.argmax(err))
    assert err[worst] <= tol, (
        f"{pair[1].format(c=channel)} differs from d/dt "
        f"{pair[0].format(c=channel)} by {err[worst]:.3e} "
        f"(tolerance {tol:.3e}) at t = {r.t[keep][worst]:.4f} s"
    )


def test_smooth_run_is_not_trivial(smooth_run):
    """Guard for the finite-difference test: the smooth configuration still exercises
    every term (the roll reference moves, the altitude climbs, Omega != 0 so the
    gyroscopic part of f' matters, eq. 18)."""
    r = smooth_run
    assert np.ptp(r["ref_roll"]) > 0.3 and np.ptp(r["ref_altitude"]) > 9.0
    assert np.max(np.abs(r["fdot_roll"])) > 1e-3
    assert np.max(np.abs(r["gdot_altitude"])) > 1e-3
    assert np.max(np.abs(r["residual_rotor_speed"])) > 1e-3


CLOSED_LOOP_FD = ("controller.rotor_rate_model=exact",)


def _random_states(scenario, n, seed):
    """Closed-loop states near the paper trajectory, perturbed at random: body rates,
    integral states, torques and k_hat (kept positive); thrusts stay near hover so every
    rotor thrust is far from zero (the exact Omega' model is regular there, §6.2)."""
    base = quadsmc.simulate(scenario.with_overrides(["solver.save_every=20"]))
    assert base.ok
    p = engine.pack(scenario)
    assert p.labels[12:28] == tuple(
        f"{k}_{c}" for k in ("zeta", "int_z1", "u", "k_hat") for c in CHANNELS
    )
    Y = np.column_stack([base[name] for name in p.labels])
    rng = np.random.default_rng(seed)
    rows = rng.choice(base.t.size, n, replace=False)
    t = base.t[rows]
    y = Y[rows].copy()
    y[:, 6:10] += rng.normal(0.0, 0.5, (n, 4))  # rates
    y[:, 12:20] += rng.normal(0.0, 0.05, (n, 8))  # zeta, integral of z1
    y[:, 20:23] += rng.normal(0.0, 0.01, (n, 3))  # torques (N m)
    y[:, 24:28] = rng.uniform(0.5, 5.0, (n, 4))  # k_hat
    return t, y, p


def _flow_rate(scenario, labels, t, y):
    """dy/dt of the closed loop at (t, y), assembled from the public signals of
    :func:`quadsmc.sim.engine.evaluate`: positions' rates, the channel accelerations
    ``accel_*``, zeta' = e, (integral of z1)' = z1, u' = ``udot_*``. Entries that no
    controller signal depends on (x, y and their rates, k_hat, the differentiator, frozen
    with the measured source) are set to 0."""
    sig = engine.evaluate(scenario, t, y)
    dy = np.zeros_like(y)
    dy[:, 0:6] = y[:, 6:12]
    col = {name: j for j, name in enumerate(labels)}
    for c in CHANNELS:
        dy[:, 6 + CHANNELS.index(c)] = sig[f"accel_{c}"]
        dy[:, col[f"zeta_{c}"]] = sig[f"e_{c}"]
        dy[:, col[f"int_z1_{c}"]] = sig[f"z1_{c}"]
        dy[:, col[f"u_{c}"]] = sig[f"udot_{c}"]
    return sig, dy


def _flow_difference(scenario, t, y, p, h=1e-6):
    """Signals at (t - h, y - h y'), (t, y), (t + h, y + h y') and y'."""
    mid, dy = _flow_rate(scenario, p.labels, t, y)
    lo = engine.evaluate(scenario, t - h, y - h * dy)
    hi = engine.evaluate(scenario, t + h, y + h * dy)
    return lo, mid, hi, dy


def test_sigma_identity_at_random_states():
    """Closed-loop identity of derivation §2.1 (eqs. 37-43 with errata E9, E10): with the
    measured acceleration, the design model equal to the plant and Omega' exact,
    sigma_i' = Delta f_i' + d_i' - k_hat_i sgn(sigma_i) - b sigma_i / (||sigma||^2 + eps)
    at any state. Here Delta f_i' = cos(x_2i) x_2i' (eq. 62) and d_z' = 20 cos t inside
    (20, 30) s (eq. 63). Checked by a central difference along the flow, h = 1e-6, to
    1e-5 relative (the difference's error is ~1e-7)."""
    s = paper(*CLOSED_LOOP_FD)
    t, y, p = _random_states(s, 30, seed=7)
    t[:5] = np.linspace(21.0, 29.0, 5)  # some states while d_z acts
    h = 1e-6
    lo, mid, hi, dy = _flow_difference(s, t, y, p, h)
    eps = s.controller.norm_epsilon
    for i, c in enumerate(CHANNELS):
        fd = (hi[f"sigma_{c}"] - lo[f"sigma_{c}"]) / (2 * h)
        sig = mid[f"sigma_{c}"]
        if i < 3:
            dist_rate = np.cos(y[:, 6 + i]) * dy[:, 6 + i]
        else:
            dist_rate = np.where((t > 20.0) & (t < 30.0), 20.0 * np.cos(t), 0.0)
        khat = y[:, 24 + i]
        pred = dist_rate - khat * np.sign(sig) - mid["b"] * sig / (mid["sigma_norm2"] + eps)
        clear = np.abs(sig) > 1e-3  # sgn(sigma) constant over the difference
        assert clear.sum() >= 20
        np.testing.assert_allclose(
            fd[clear], pred[clear], rtol=1e-5, atol=1e-5, err_msg=f"sigma identity fails on {c}"
        )


def test_sigma_identity_residual_without_exact_rotor_rate():
    """With rotor_rate_model = neglect, f' leaves out Omega', so the identity of §2.1
    keeps, in roll and pitch only, delta_Omega = (-Jp theta' Omega'/Ix, +Jp phi' Omega'/Iy)
    (derivation §2.1, third bullet; eq. 18). The residual of the central difference
    equals this term (Omega' itself by a central difference), to 1e-4 relative, and yaw
    and altitude keep the exact identity."""
    s = paper()
    assert s.controller.rotor_rate_model == "neglect"
    t, y, p = _random_states(s, 20, seed=11)
    h = 1e-6
    lo, mid, hi, dy = _flow_difference(s, t, y, p, h)
    eps = s.controller.norm_epsilon
    pp = s.plant
    omega_dot = (hi["residual_rotor_speed"] - lo["residual_rotor_speed"]) / (2 * h)
    delta = {
        "roll": -pp.rotor_inertia * y[:, 7] * omega_dot / pp.inertia_x,
        "pitch": pp.rotor_inertia * y[:, 6] * omega_dot / pp.inertia_y,
        "yaw": 0.0,
        "altitude": 0.0,
    }
    for i, c in enumerate(CHANNELS):
        fd = (hi[f"sigma_{c}"] - lo[f"sigma_{c}"]) / (2 * h)
        sig = mid[f"sigma_{c}"]
        dist_rate = (
            np.cos(y[:, 6 + i]) * dy[:, 6 + i]
            if i < 3
            else np.where((t > 20.0) & (t < 30.0), 20.0 * np.cos(t), 0.0)
        )
        pred = dist_rate - y[:, 24 + i] * np.sign(sig) - mid["b"] * sig / (mid["sigma_norm2"] + eps)
        clear = np.abs(sig) > 1e-3
        expected = np.broadcast_to(delta[c], fd.shape)[clear]
        np.testing.assert_allclose(
            (fd - pred)[clear], expected, rtol=1e-4, atol=1e-4, err_msg=f"residual on {c}"
        )
    assert np.max(np.abs(delta["roll"])) > 1e-2, "delta_Omega too small to test anything"


# --------------------------------------------------------------------------- 2. eq. (36)
SLIDING_START = (
    "controller.initial_control=sliding",
    "controller.rotor_rate_model=exact",
    *NO_DISTURBANCE,
    *NO_REFERENCE,
    "solver.t_final=2",
    "solver.save_every=1",
)


def _sliding(remedy):
    r = quadsmc.simulate(paper(*SLIDING_START, f"controller.singularity_remedy={remedy}"))
    assert r.status == "ok", r.message
    return r


@pytest.fixture(scope="module")
def sliding_run():
    """Start on sigma = 0 (initial_control = sliding) with no disturbance and zero
    references, attitude 0.1 rad: s(0) = alpha e(0) on roll, pitch and yaw."""
    return _sliding("band")


@pytest.fixture(scope="module", params=["band", "threshold", "paper"])
def sliding_runs(request, sliding_run):
    """`sliding_run` under each singularity remedy (E13)."""
    return sliding_run if request.param == "band" else _sliding(request.param)


@pytest.mark.parametrize("channel", ATTITUDE)
def test_reaching_time_of_s(sliding_runs, channel):
    """Eq. (36), for every singularity remedy: on sigma = 0, s' = -beta |s|^gamma sgn s, so
    |s| reaches 0 at t_r = |s0|^(1-gamma) / (beta (1-gamma)). Above |s| = eps every remedy
    has the power law, so the first saved time with |s| <= eps is within 2 % (+ one step)
    of t_eps = (|s0|^(1-gamma) - eps^(1-gamma)) / (beta (1-gamma)) < t_r, and
    |s|^(1-gamma) falls linearly at the rate beta (1-gamma), to 0.1 %. Below eps the band
    replaces the power law (an exponential, next test), while ``threshold`` and ``paper``
    keep it: they reach eps/100 within 1 % (+ one step) of the power law's time."""
    r = sliding_runs
    ctrl = r.scenario.controller
    i = CHANNELS.index(channel)
    beta, gam, eps = ctrl.beta[i], ctrl.gamma[i], ctrl.singularity_epsilon
    dt = r.scenario.solver.dt
    s = r[f"s_{channel}"]
    s0 = abs(s[0])
    assert s0 == pytest.approx(ctrl.alpha[i] * abs(r.scenario.initial[i]), rel=1e-9)
    assert s0 > 10 * eps
    assert abs(r[f"sigma_{channel}"][0]) < 1e-8 * s0, "initial_control=sliding: sigma(0) != 0"

    def t_power(level):
        return (s0 ** (1 - gam) - level ** (1 - gam)) / (beta * (1 - gam))

    t_r = s0 ** (1 - gam) / (beta * (1 - gam))
    t_hit = first_time(r.t, np.abs(s) <= eps)
    assert t_hit is not None, f"|s_{channel}| never reached {eps}"
    assert t_hit <= t_r
    assert abs(t_hit - t_power(eps)) <= 0.02 * t_power(eps) + dt, (t_hit, t_power(eps))
    power = np.abs(s) >= 10 * eps
    slope = np.polyfit(r.t[power], np.abs(s[power]) ** (1 - gam), 1)[0]
    assert slope == pytest.approx(-beta * (1 - gam), rel=1e-3)
    if ctrl.singularity_remedy != "band":
        deep = first_time(r.t, np.abs(s) <= eps / 100)
        assert deep is not None and abs(deep - t_power(eps / 100)) <= 0.01 * t_r + dt


@pytest.mark.parametrize("channel", ATTITUDE)
def test_band_phase_is_exponential(sliding_run, channel):
    """Derivation §4c: inside the band |s| < eps the Zhao-Li-Gao polynomial makes
    s' = -beta s (r1 + r2 |s|), an exponential decay at a rate between
    beta eps^(gamma-1) and beta (2-gamma) eps^(gamma-1) (eq. 61 remedy, erratum E13); s then
    never leaves the band. Rate fitted over the 50 ms after entry."""
    r = sliding_run
    ctrl = r.scenario.controller
    i = CHANNELS.index(channel)
    beta, gam, eps = ctrl.beta[i], ctrl.gamma[i], ctrl.singularity_epsilon
    s = np.abs(r[f"s_{channel}"])
    k = int(np.argmax(s <= eps))
    seg = slice(k, k + int(round(0.05 / r.scenario.solver.dt)))
    rate = -np.polyfit(r.t[seg], np.log(s[seg]), 1)[0]
    lo, hi = beta * eps ** (gam - 1), beta * (2 - gam) * eps ** (gam - 1)
    assert lo * 0.99 <= rate <= hi * 1.01, (rate, lo, hi)
    assert np.all(s[k:] <= eps * (1 + 1e-9))


def test_sigma_stays_on_the_second_layer(sliding_run):
    """Started on sigma = 0 without disturbance, sigma stays within the discrete-time
    chattering band of the switching term: |sigma_i| <= 2 k_hat_i dt (eq. 39's
    -k_hat sgn sigma moves sigma by at most k_hat dt per step), and eq. (42) therefore
    lets k_hat grow by less than v_i * 2 k_hat dt * T."""
    r = sliding_run
    dt = r.scenario.solver.dt
    T = r.t[-1] - r.t[0]
    for i, c in enumerate(CHANNELS):
        k = r[f"k_hat_{c}"]
        assert np.max(np.abs(r[f"sigma_{c}"])) <= 2 * k.max() * dt
        v = r.scenario.controller.adaptation_rate[i]
        assert k[-1] - k[0] <= v * 2 * k.max() * dt * T


@pytest.mark.parametrize("channel", CHANNELS)
def test_sigma_stays_in_its_sliding_band(paper_result, channel):
    """Docs/derivation.md 7: once sliding, the measured-acceleration closed loop keeps
    |sigma_i| within the discrete-time band h (k_hat_i + D_i) (one step of the largest
    sigma' the law allows, D_i the largest rate of Delta f_i + d_i), in every window of the
    paper run where no disturbance jumps: before d_z ([7, 20) s) and after it has been
    reached again ([31, 40) s); roll and yaw also while d_z acts (pitch then carries the
    neglected Omega' term, derivation 2.1, and altitude d_z's rate). Measured: at most half
    the band. A law whose known terms do not cancel leaves it (next test)."""
    from quadsmc.studies.claims import _disturbance_rate

    r = paper_result
    h = r.scenario.solver.dt
    windows = [(7.0, 20.0), (31.0, 40.0)] + ([(20.5, 30.0)] if channel in ("roll", "yaw") else [])
    for w in windows:
        m = (r.t >= w[0]) & (r.t < w[1])
        band = h * (r[f"k_hat_{channel}"][m].max() + _disturbance_rate(r, channel, w))
        assert np.max(np.abs(r[f"sigma_{channel}"][m])) <= band, (channel, w)


def test_sigma_leaves_its_band_under_the_printed_eq40():
    """The band test can fail: with eq. (40)'s printed -mu'' (erratum E9) the known term
    2 mu'' is left in sigma', and sigma_1 leaves its band by orders of magnitude while the
    roll reference moves."""
    from quadsmc.studies.claims import _disturbance_rate

    r = quadsmc.simulate(paper("controller.as_printed=['eq40_mu_ddot_sign']", "solver.t_final=20"))
    m = (r.t >= 7.0) & (r.t < 20.0)
    band = r.scenario.solver.dt * (
        r["k_hat_roll"][m].max() + _disturbance_rate(r, "roll", (7.0, 20.0))
    )
    assert np.max(np.abs(r["sigma_roll"][m])) > 100 * band


# --------------------------------------------------------------- 3. eq. (46), 4. eq. (47)
HOVER = (
    "controller.rotor_rate_model=exact",
    *NO_DISTURBANCE,
    "controller.initial_gain=[5,5,5,5]",
    "solver.t_final=6",
    "solver.save_every=1",
)


def _hover_run(*extra):
    r = quadsmc.simulate(paper(*HOVER, *extra))
    assert r.status == "ok", r.message
    return r


@pytest.fixture(scope="module")
def hover_run():
    """Hover start (sigma(0) != 0 on roll, pitch, yaw), no disturbance, k_hat(0) = 5,
    Omega' exact so the cancellation of §2.1 is exact; 6 s, before the climb at 7 s."""
    return _hover_run()


def _chatter_threshold(r):
    """Discrete-time chattering level of ||sigma||: 10 k_hat_max dt (one RK4 step of the
    switching term -k_hat sgn(sigma) moves sigma_i by at most k_hat_i dt)."""
    return 10.0 * float(r.channel("k_hat").max()) * r.scenario.solver.dt


def test_reaching_time_of_sigma(hover_run):
    """Corrected eq. (46), derivation §4b: V_sigma' <= -kappa ||sigma||_2 with
    kappa = min_i k_hat_i(0), so ||sigma|| reaches 0 before T = ||sigma(0)||_2 / kappa
    and stays there. Numerically: the first time ||sigma|| drops below the chattering
    threshold is <= T, and ||sigma|| stays below it until the end of the run."""
    r = hover_run
    S = r.channel("sigma")
    norm = np.linalg.norm(S, axis=1)
    kappa = min(r.scenario.controller.initial_gain)
    bound = norm[0] / kappa
    assert norm[0] > 10.0, "hover start should leave sigma(0) far from 0"
    thr = _chatter_threshold(r)
    t_reach = first_time(r.t, norm <= thr)
    assert t_reach is not None and t_reach <= bound, (t_reach, bound)
    k = int(np.searchsorted(r.t, t_reach))
    assert np.max(norm[k:]) <= thr
    assert np.all(r.channel("k_hat") >= np.array(r.scenario.controller.initial_gain) - 1e-12)


@pytest.mark.parametrize("lyap_gamma", [None, 0.5], ids=["Gamma=1", "Gamma=v"])
def test_lyapunov_V3_non_increasing_until_reaching(hover_run, lyap_gamma):
    """Eq. (47) as derivation §4d computes it: V3 = 1/2 sum(sigma_i^2 + k_tilde_i^2/Gamma_i)
    has V3' = sum k_hat|sigma|(v/Gamma - 1) - b||sigma||^2/(||sigma||^2 + eps) <= 0 when
    Gamma_i >= v_i. On every saved step while ||sigma|| is above the chattering threshold
    10 k_hat dt, V3 does not increase (tolerance 1e-9 V3(0)); Gamma = v is the boundary
    case. And V2 = V1 + V3 at the end of the reaching phase is below V2(0)."""
    r = (
        hover_run
        if lyap_gamma is None
        else _hover_run(
            f"controller.lyapunov_gamma=[{lyap_gamma},{lyap_gamma},{lyap_gamma},{lyap_gamma}]"
        )
    )
    ctrl = r.scenario.controller
    assert all(g >= v for g, v in zip(ctrl.lyapunov_gamma, ctrl.adaptation_rate))
    norm = np.linalg.norm(r.channel("sigma"), axis=1)
    thr = _chatter_threshold(r)
    V3 = r["V3"]
    dV = np.diff(V3)
    above = norm[:-1] > thr
    assert above.sum() > 100
    assert np.max(dV[above]) <= 1e-9 * V3[0], f"V3 rose by {np.max(dV[above]):.3e}"
    k = int(np.argmax(norm <= thr))
    assert r["V2"][k] < r["V2"][0]


def test_lyapunov_V2_non_increasing_where_the_theorem_holds(hover_run):
    """V2 = V1 + V3 of eq. (47) as corrected (derivation 4a, 4d): V2' = sum(-alpha_i e_i^2 +
    e_i z1_i) + sum k_hat_i |sigma_i| (v_i/Gamma_i - 1) - b ||sigma||^2/(||sigma||^2 + eps).
    Along the reaching phase of the hover run (no disturbance, exact cancellation,
    Gamma >= v: the theorem's assumptions), np.gradient of V2 equals that expression to
    0.1 % while sgn(sigma) is constant; and on every step where the cross term the paper's
    eq. (30) drops is dominated (sum e z1 <= sum alpha e^2) and ||sigma|| is above the
    chattering threshold, V2 decreases (a segment of well over 1000 steps)."""
    r = hover_run
    ctrl = r.scenario.controller
    E, Z, S, K = r.channel("e"), r.channel("z1"), r.channel("sigma"), r.channel("k_hat")
    alpha = np.array(ctrl.alpha)
    v, G = np.array(ctrl.adaptation_rate), np.array(ctrl.lyapunov_gamma)
    cross = np.sum(E * Z, axis=1)
    damp = np.sum(alpha * E**2, axis=1)
    pred = (
        -damp
        + cross
        + np.sum(K * np.abs(S) * (v / G - 1), axis=1)
        - r["b"] * r["sigma_norm2"] / (r["sigma_norm2"] + ctrl.norm_epsilon)
    )
    fd = np.gradient(r["V2"], r.t)
    far = np.all(np.abs(S[:, :3]) > 0.05, axis=1)
    keep = np.arange(2, int(np.argmin(far)) - 2)
    assert keep.size > 50
    np.testing.assert_allclose(fd[keep], pred[keep], rtol=1e-3)
    norm = np.linalg.norm(S, axis=1)
    seg = (cross <= damp) & (norm > _chatter_threshold(r))
    assert seg.sum() > 1000
    assert np.max(np.diff(r["V2"])[seg[:-1]]) < 0.0


def test_lyapunov_V3_rises_when_gamma_below_v():
    """The condition Gamma_i >= v_i of §4d matters: with Gamma = v/2 the first sum of
    V3' (eq. 47) is +k_hat|sigma| and dominates the b-term while k_hat ||sigma|| >> b,
    so V3 increases during reaching. Shows the monotonicity test can fail."""
    r = _hover_run("controller.lyapunov_gamma=[0.25,0.25,0.25,0.25]")
    assert np.max(np.diff(r["V3"])) > 0.0
    assert r["V3"][int(np.argmax(np.linalg.norm(r.channel("sigma"), axis=1) < 1.0))] > r["V3"][0]


def test_lyapunov_V3_rate_matches_formula():
    """V3' of derivation §4d holds as an equality without disturbance:
    V3' = sum_i k_hat_i |sigma_i| (v_i/Gamma_i - 1) - b ||sigma||^2 / (||sigma||^2 + eps)
    (eqs. 42, 43, 47). Checked with Gamma = 0.7 against np.gradient of V3 (dt = 1e-3) while
    every channel with sigma_i(0) != 0 is still far from sigma_i = 0 (|sigma_i| > 0.05,
    so sgn is constant); tolerance 1 % of |V3'|."""
    r = _hover_run("controller.lyapunov_gamma=[0.7,0.7,0.7,0.7]")
    ctrl = r.scenario.controller
    S, K = r.channel("sigma"), r.channel("k_hat")
    v, G = np.array(ctrl.adaptation_rate), np.array(ctrl.lyapunov_gamma)
    pred = np.sum(K * np.abs(S) * (v / G - 1), axis=1) - r["b"] * r["sigma_norm2"] / (
        r["sigma_norm2"] + ctrl.norm_epsilon
    )
    fd = np.gradient(r["V3"], r.t)
    active = np.abs(S[0]) > 0.05
    assert active[:3].all()
    far = np.all(np.abs(S[:, active]) > 0.05, axis=1)
    stop = int(np.argmin(far))  # first sample where some channel nears sigma_i = 0
    keep = np.arange(2, stop - 2)  # np.gradient is one-sided at the ends: skip them
    assert keep.size > 50
    np.testing.assert_allclose(fd[keep], pred[keep], rtol=1e-2)


# ------------------------------------------------------------------ 5. continuity of u
CONT_OVERRIDES = ("solver.save_every=1", "solver.t_final=32")


@pytest.fixture(scope="module")
def step_pair():
    """The paper scenario (to 32 s: climb, roll manoeuvre, d_z on and off) at dt = 1e-3
    and dt = 5e-4, every step saved."""
    out = {}
    for dt in (1e-3, 5e-4):
        r = quadsmc.simulate(paper(*CONT_OVERRIDES, f"solver.dt={dt!r}"))
        assert r.ok, r.message
        out[dt] = r
    return out


def _away_from_switches(t):
    """Steps (t_n, t_n+1) farther than 0.05 s from the d_z switching instants (eq. 63)."""
    far = ~(((t > 19.95) & (t < 20.05)) | ((t > 29.95) & (t < 30.05)))
    return far[:-1] & far[1:]


@pytest.mark.parametrize("channel", CHANNELS)
def test_control_is_continuous(step_pair, channel):
    """u is the integral of a bounded u' (eqs. 39-43, erratum E10; Figs. 3-4: no chattering
    in u): the largest step-to-step increment of u scales with dt (halving dt gives a
    ratio in [0.35, 0.65]; a jump in u would give a ratio near 1), and
    |u_(n+1) - u_n| <= max|u'| dt (1 + 10 %), the 10 % covering RK4 stage values of u'
    that the saved samples do not see."""
    incr = {}
    for dt, r in step_pair.items():
        u = r[f"u_{channel}"]
        keep = _away_from_switches(r.t)
        du = np.abs(np.diff(u))[keep]
        udot_max = np.max(np.abs(r[f"udot_{channel}"]))
        assert np.max(du) <= udot_max * dt * 1.1, (dt, np.max(du), udot_max * dt)
        incr[dt] = np.max(du)
    ratio = incr[5e-4] / incr[1e-3]
    assert 0.35 <= ratio <= 0.65, ratio


# --------------------------------------------------------------------- 6. adaptation law
def test_paper_adaptation_is_non_decreasing(paper_result):
    """Eq. (42): k_hat_i' = v_i |sigma_i| >= 0, so k_hat never decreases (up to
    round-off, 1e-12 k_hat), and it grows on every channel whose sigma left 0."""
    for c in CHANNELS:
        k = paper_result[f"k_hat_{c}"]
        assert np.min(np.diff(k)) >= -1e-12 * np.max(k), c
        assert k[-1] > k[0], c


@pytest.fixture(scope="module")
def plestan_runs():
    """Plestan's bounded law (erratum E11) with threshold 0.05 and the floor at k_hat(0) = 1
    (so the floor is active from the start), and the same law with the default floor 0.1."""
    law = ("controller.adaptation_law=plestan", "controller.adaptation_threshold=0.05")
    floored = quadsmc.simulate(paper(*law, "controller.adaptation_floor=1.0"))
    free = quadsmc.simulate(paper(*law, "controller.adaptation_floor=0.1"))
    assert floored.ok and free.ok
    return floored, free


def test_plestan_law_decreases_and_respects_floor(plestan_runs):
    """Plestan's law k_hat' = v|sigma| sgn(|sigma| - eps_a) (erratum E11option of eq. 42):
    after d_z switches on at 20 s k_hat_4 decreases somewhere (where |sigma_4| < eps_a),
    unlike eq. (42); and k_hat never goes below adaptation_floor by more than one RK4
    step's worth of decrease, v eps_a dt."""
    floored, _ = plestan_runs
    ctrl = floored.scenario.controller
    dt = floored.scenario.solver.dt
    after = floored.t[:-1] > 20.0
    dk4 = np.diff(floored["k_hat_altitude"])
    assert np.min(dk4[after]) < -1e-9, "k_hat_4 never decreases under Plestan's law"
    k4 = floored["k_hat_altitude"]
    late = floored.t >= 30.0
    assert k4[-1] < np.max(k4[late]), "k_hat_4 does not come down after the disturbance"
    for i, c in enumerate(CHANNELS):
        tol = ctrl.adaptation_rate[i] * ctrl.adaptation_threshold * dt
        assert np.min(floored[f"k_hat_{c}"]) >= ctrl.adaptation_floor - tol, c


def test_plestan_floor_is_what_holds_k_hat(plestan_runs):
    """Companion of the floor test (eq. 42 variant, erratum E11): with the floor at 0.1,
    k_hat_4 falls below its initial value 1 (sigma_4 is tiny during the climb), so with the
    floor at 1 the floor clause of the law is what keeps it there."""
    _, free = plestan_runs
    assert np.min(free["k_hat_altitude"]) < free.scenario.controller.initial_gain[3] - 1e-3


# -------------------------------------------------------------------- 7. sign evaluation
def test_held_and_per_stage_signs_agree(paper_result):
    """solver.sign_evaluation: holding sgn(sigma) over an RK4 step (a controller sampled
    at 1/dt) instead of evaluating it per stage changes u by O(k_hat dt) per step, so both
    stay stable, both meet the Fig. 1 claim (altitude RMSE <= 0.05 m on 20-30 s) and their
    altitudes agree within 1 mm (2 % of that claim's threshold) over the whole run."""
    held = quadsmc.simulate(paper("solver.sign_evaluation=held"))
    assert held.ok and paper_result.ok
    assert paper_result.scenario.solver.sign_evaluation == "per_stage"
    for r in (held, paper_result):
        assert quadsmc.channel_metrics(r, (20.0, 30.0))["altitude"]["rmse"] <= 0.05
    assert np.max(np.abs(held["altitude"] - paper_result["altitude"])) <= 1e-3


# ------------------------------------------------------------------------ 8. RK4's order
def test_rk4_is_fourth_order_on_a_smooth_time_varying_closed_loop():
    """On a closed loop without switching (k_hat = 0 frozen, Omega' exact, the band of the
    singularity remedy shrunk to 1e-12 so its C^1 seam is never crossed, the attitude at
    rest) driven by a disturbance that varies smoothly in time (d_z = 20 sin t over the
    whole run) and an initial altitude error, the
    compiled RK4's error at t = 2 s falls 16-fold per halving of the step: the weights
    (1, 2, 2, 1)/6 and the stage times t, t + dt/2, t + dt are right (a wrong weight or
    stage time leaves order 1 or 2). Errors against dt = 1.25e-4 s; the ratio of the
    errors at 2 ms and 1 ms must exceed 12."""
    base = paper(
        "controller.rotor_rate_model=exact",
        "controller.initial_gain=0",
        "controller.use_adaptation=false",
        "controller.singularity_epsilon=1e-12",
        "disturbance.3.t_start=-1",
        "disturbance.3.t_end=100",
        "solver.t_final=2",
        "initial.altitude=-0.3",
        "initial.roll=0",
        "initial.pitch=0",
        "initial.yaw=0",
    )
    end = {}
    for dt in (2e-3, 1e-3, 1.25e-4):
        r = quadsmc.simulate(
            base.with_overrides([f"solver.dt={dt!r}", f"solver.save_every={int(round(2 / dt))}"])
        )
        assert r.ok, r.message
        end[dt] = np.array([r[c][-1] for c in ("roll", "altitude", "altitude_rate", "u_altitude")])
    e1 = np.max(np.abs(end[2e-3] - end[1.25e-4]))
    e2 = np.max(np.abs(end[1e-3] - end[1.25e-4]))
    assert e1 > 1e-12 and e1 / e2 > 12.0, (e1, e2)


# ------------------------------------------------------------------------ 8. scipy check
def test_scipy_rk45_agrees_with_rk4():
    """Section 5 integrates with ODE45: the compiled RK4 and scipy's RK45 (the same
    Dormand-Prince pair; rtol 1e-6, atol 1e-9,
    max_step = dt) integrate the same right-hand side. Over the first 0.3 s, with a
    0.2 m initial altitude error so the altitude channel moves, no sigma crosses 0 (sgn
    is constant, the right-hand side smooth), so both converge to the same solution: RK4's
    error is O(dt^4) and RK45's is held by its tolerances. Roll and altitude must agree to
    10 (rtol max|x| + atol)."""
    s = paper("solver.t_final=0.3", "initial.altitude=-0.2")
    a = quadsmc.simulate(s)
    b = quadsmc.simulate(s, method="RK45")
    assert a.ok and b.ok and b.provenance["method"] == "RK45"
    assert a.t.size == b.t.size
    np.testing.assert_allclose(a.t, b.t, atol=1e-12)
    for c in ("roll", "altitude"):
        assert np.min(np.abs(a[f"sigma_{c}"])) > 0.1, "sigma crossed 0: not a smooth check"
        assert np.ptp(a[c]) > 0.01, f"{c} does not move: the check would be empty"
        tol = 10 * (s.solver.rtol * np.max(np.abs(a[c])) + s.solver.atol)
        assert np.max(np.abs(a[c] - b[c])) <= tol, c
