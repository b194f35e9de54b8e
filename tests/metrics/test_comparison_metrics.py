"""Comparison metrics (issue 3): high-frequency control power, sign changes of u-dot,
reaching times of the sliding variable, rotor-thrust extremes, and their wiring into
channel_metrics / vehicle_metrics."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import quadsmc
from conftest import OFF_BALANCE_MASS
from quadsmc.metrics.formulas import (
    COMPARISON_METRICS,
    METRICS,
    TRACKING_METRICS,
    VEHICLE_METRICS,
    channel_metrics,
    channel_reaching_times,
    hf_power,
    jsonable,
    min_rotor_thrust,
    peak_rotor_thrust,
    reaching_times,
    sign_changes_per_s,
    transient_instants,
    vehicle_metrics,
)

CHANNELS = ("roll", "pitch", "yaw", "altitude")
OLD_KEYS = (
    "rmse",
    "iae",
    "ise",
    "itae",
    "max_abs_error",
    "settling_time",
    "overshoot",
    "control_energy",
    "control_tv",
    "control_rate_tv",
)
NEW_KEYS = ("hf_power", "hf_power_fraction", "udot_sign_changes_per_s", "reaching_time")


@pytest.fixture(scope="module")
def short_paper():
    """The paper scenario cut to its first 10 s (initial reaching, climb and roll start)."""
    r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=10"]))
    assert r.status == "ok", r.message
    return r


# ------------------------------------------------------------------ hf_power
def _two_sines(a1=1.0, a50=0.2, offset=0.0, fs=500.0, span=10.0):
    t = np.arange(int(span * fs)) / fs
    return t, offset + a1 * np.sin(2 * np.pi * 1.0 * t) + a50 * np.sin(2 * np.pi * 50.0 * t + 0.3)


def test_hf_power_of_two_sines_is_the_fast_sines_power():
    """Above 10 Hz, 1 Hz + 50 Hz sines hold the 50 Hz sine's power A^2/2, and the fraction
    is A50^2 / (A1^2 + A50^2), each within 3 %."""
    a1, a50 = 1.0, 0.2
    t, u = _two_sines(a1, a50)
    p = hf_power(t, u, cutoff_hz=10.0)
    assert p.power == pytest.approx(a50**2 / 2, rel=0.03)
    assert p.fraction == pytest.approx(a50**2 / (a1**2 + a50**2), rel=0.03)
    power, fraction = p  # unpacks as a pair
    assert (power, fraction) == (p.power, p.fraction)


def test_hf_power_ignores_the_mean_and_where_the_cutoff_sits_between_the_sines():
    t, u = _two_sines()
    ref = hf_power(t, u, 10.0)
    shifted = hf_power(t, u + 6.4, 10.0)  # e.g. the hover thrust's offset
    assert shifted.power == pytest.approx(ref.power, rel=1e-6)
    assert shifted.fraction == pytest.approx(ref.fraction, rel=1e-6)
    assert hf_power(t, u, 30.0).power == pytest.approx(ref.power, rel=0.01)
    assert hf_power(t, u, 60.0).power < 1e-3 * ref.power  # nothing above 60 Hz


def test_hf_power_edge_cases():
    t = np.arange(1000) / 500.0
    assert all(math.isnan(v) for v in hf_power(t, np.sin(t), cutoff_hz=250.0))  # >= Nyquist
    const = hf_power(t, np.full_like(t, 6.37) + 1e-15 * np.sin(900 * t))
    assert const.power < 1e-25 and math.isnan(const.fraction)
    with pytest.raises(ValueError):
        hf_power(np.r_[t[:10], t[11:]], np.r_[t[:10], t[11:]])  # not uniformly sampled
    short = hf_power(t[:100], np.sin(2 * np.pi * 50 * t[:100]))  # 0.2 s: one segment
    assert short.power == pytest.approx(0.5, rel=0.05)


# ------------------------------------------------------------------ sign changes
def test_sign_changes_of_a_5hz_sine_are_ten_per_second():
    t = np.arange(5000) / 500.0
    assert sign_changes_per_s(t, np.sin(2 * np.pi * 5 * t)) == pytest.approx(10.0, rel=0.02)


def test_sign_changes_skip_zeros_and_rounding_dither():
    t = np.linspace(0.0, 4.0, 9)
    # Exact zeros and values below 1e-9 of the peak carry no sign: +, (dither), + is none.
    assert sign_changes_per_s(t, [1, 0, 1e-12, -1e-12, 0, 1, 0, -1, -1]) == 0.25
    assert sign_changes_per_s(t, np.zeros(9)) == 0.0
    assert sign_changes_per_s(t, [1e-12, -1e-12] * 4 + [1e-12], abs_tol=1e-10) == 0.0
    assert sign_changes_per_s(t, [1e-12, -1e-12] * 4 + [1e-12]) == 2.0  # no abs_tol given


# ------------------------------------------------------------------ reaching times
def test_reaching_time_of_exponential_decays_is_analytic():
    """Two transients, each followed by an exponential decay of |s|: each reaching time is
    tau ln(peak / band) to one sample, with the band relative to each segment's peak."""
    dt = 1e-3
    t = np.arange(0, 10 + dt / 2, dt)
    s = np.where(t < 6.0, 3.0 * np.exp(-(t - 1.0) / 0.5), -5.0 * np.exp(-(t - 6.0) / 0.3))
    s[t < 1.0] = 0.0
    times = reaching_times(t, s, [6.0, 1.0], rel_band=1e-2, band_floor=0.0)  # unsorted
    expect = [0.5 * math.log(100.0), 0.3 * math.log(100.0)]
    assert times == pytest.approx(expect, abs=dt + 1e-9)
    assert np.all(times >= np.array(expect) - 1e-9)  # never before the analytic entry
    # An absolute band: |s| = 0.1 is reached tau ln(peak / 0.1) after each transient.
    assert reaching_times(t, s, [1.0, 6.0], band=0.1) == pytest.approx(
        [0.5 * math.log(30.0), 0.3 * math.log(50.0)], abs=dt + 1e-9
    )


def test_reaching_time_is_nan_when_never_reached_and_zero_when_never_left():
    dt = 1e-3
    t = np.arange(0, 5 + dt / 2, dt)
    assert math.isnan(reaching_times(t, np.ones_like(t), [0.0])[0])  # stays at its peak
    slow = np.exp(-t / 10.0)  # needs 46 s to reach 1 % of its peak: interrupted at 2 s
    got = reaching_times(t, slow, [0.0, 2.0], rel_band=1e-2, band_floor=0.0)
    assert math.isnan(got[0]) and math.isnan(got[1])
    # Sigma held on the surface (chattering below the floor) reads 0 s.
    assert reaching_times(t, 1e-3 * np.sin(700 * t), [0.0, 2.5]).tolist() == [0.0, 0.0]
    with pytest.raises(ValueError):
        reaching_times(t, slow, [6.0])


# ------------------------------------------------------------------ the paper run
def test_paper_run_reaches_on_every_channel(short_paper):
    """The first 10 s of Section 5: transients at 0 (start) and 7 s (climb, roll sinusoid);
    sigma comes back to its band after each on every channel (eq. 35's second layer reaches
    in finite time), the initial reach of roll taking longest (|sigma(0)| ~ 22)."""
    assert transient_instants(short_paper).tolist() == [0.0, 7.0]
    for c in CHANNELS:
        instants, times = channel_reaching_times(short_paper, c)
        assert instants.tolist() == [0.0, 7.0]
        assert np.all(np.isfinite(times)) and np.all((times >= 0) & (times < 7.0)), (c, times)
    m = channel_metrics(short_paper)
    for c in CHANNELS:
        assert math.isfinite(m[c]["reaching_time"])
        assert m[c]["reaching_time"] == np.max(channel_reaching_times(short_paper, c)[1])
    assert m["roll"]["reaching_time"] > 1.0  # |sigma_roll(0)| ~ 22 takes about 2 s


def test_paper_run_rotor_thrusts(short_paper, paper_result):
    p = short_paper.scenario.plant
    hover = p.mass * p.gravity / 4
    v = vehicle_metrics(short_paper)
    assert set(v) == set(VEHICLE_METRICS)
    assert hover < v["peak_rotor_thrust"] < 2 * p.mass * p.gravity  # one rotor < 2 weights
    assert 0 < v["min_rotor_thrust"] < hover
    # the default window is the whole run, [t_start, t_final): every sample but the last
    thrusts = np.column_stack([short_paper[f"thrust_{j}"][:-1] for j in range(1, 5)])
    assert v["peak_rotor_thrust"] == thrusts.max() == peak_rotor_thrust(short_paper)
    assert v["min_rotor_thrust"] == thrusts.min() == min_rotor_thrust(short_paper)
    # The whole run asks for negative thrust (the unsaturated model; d_z of eq. 63 and the
    # return): the minimum shows it, the first 10 s do not.
    assert min_rotor_thrust(paper_result) < 0 < min_rotor_thrust(paper_result, (0.0, 10.0))


def test_channel_metrics_keys_and_json(short_paper):
    """The JSON contract: every old key kept, the new ones added, all in METRICS."""
    assert METRICS[: len(OLD_KEYS)] == OLD_KEYS == TRACKING_METRICS
    assert set(NEW_KEYS) <= set(METRICS) and set(NEW_KEYS) <= set(COMPARISON_METRICS)
    m = channel_metrics(short_paper, (0.0, 10.0))
    assert set(m) == set(CHANNELS)
    for c in CHANNELS:
        assert set(m[c]) == set(METRICS) == set(OLD_KEYS) | set(NEW_KEYS)
        assert m[c]["hf_power"] >= 0 and 0 <= m[c]["hf_power_fraction"] <= 1
        # The proposed controller switches k_hat sgn(sigma) in u-dot: it changes sign often.
        assert m[c]["udot_sign_changes_per_s"] > 0
    json.dumps(jsonable(m), allow_nan=False)


def test_window_end_on_a_transient_is_not_charged_to_the_previous_one(paper_result):
    """In the 20-30 s window (d_z of eq. 63) the sample at 30 s already belongs to d_z
    switching off: the altitude reaching time is the full run's for the 20 s transient."""
    m = channel_metrics(paper_result, (20.0, 30.0))
    instants, times = channel_reaching_times(paper_result, "altitude")
    assert instants.tolist() == [0.0, 7.0, 20.0, 30.0]
    assert m["altitude"]["reaching_time"] == pytest.approx(times[2], abs=1e-12)
    assert 0 < times[2] < 10.0


def test_fallbacks_without_udot_or_sliding_variable(short_paper):
    """A controller without u-dot or sliding signals (e.g. the PID baseline): u-dot is the
    finite difference of the input (a constant input has no sign changes, even with rounding
    noise) and the reaching time is NaN."""
    sig = {
        k: v
        for k, v in short_paper.signals.items()
        if not k.startswith(("udot_", "sigma_", "sliding_"))
    }
    t = short_paper.t
    sig["yaw_torque"] = np.full_like(t, 0.02) * (1 + 4e-16 * np.sin(1e3 * t))  # rounding
    sig["roll_torque"] = 0.01 * np.sin(2 * np.pi * 5 * t)
    bare = dataclasses.replace(short_paper, signals=sig)
    m = channel_metrics(bare)
    assert m["yaw"]["udot_sign_changes_per_s"] == 0.0
    assert m["roll"]["udot_sign_changes_per_s"] == pytest.approx(10.0, rel=0.02)
    assert all(math.isnan(m[c]["reaching_time"]) for c in CHANNELS)
    # the rate's total variation is that of the same forward difference, for every
    # controller (a u-dot signal of the controller's own is not used)
    assert m["yaw"]["control_rate_tv"] < 1e-9
    assert m["roll"]["control_rate_tv"] == pytest.approx(
        float(np.sum(np.abs(np.diff(np.diff(sig["roll_torque"][:-1]) / np.diff(t)[0])))), rel=1e-9
    )
    # A sliding_* signal is preferred over sigma_*.
    sig2 = dict(short_paper.signals, sliding_pitch=np.zeros_like(t))
    m2 = channel_metrics(dataclasses.replace(short_paper, signals=sig2))
    assert m2["pitch"]["reaching_time"] == 0.0
    assert m2["roll"]["reaching_time"] == channel_metrics(short_paper)["roll"]["reaching_time"]


@pytest.mark.parametrize("n, nperseg", [(1000, 128), (1001, 127), (4001, 500), (64, 64)])
def test_welch_psd_is_scipys_welch(n, nperseg):
    from scipy.signal import welch

    from quadsmc.metrics.formulas import welch_psd

    u = np.random.default_rng(n).standard_normal(n) + np.linspace(0.0, 3.0, n)
    f, p = welch_psd(u, 500.0, nperseg)
    f2, p2 = welch(u, 500.0, window="hann", nperseg=nperseg, detrend="constant", scaling="density")
    np.testing.assert_array_equal(f, f2)
    np.testing.assert_allclose(p, p2, rtol=1e-10, atol=1e-14 * p2.max())


# ------------------------------------------------------------------ the recorded input
def _smc(*overrides):
    from quadsmc.studies.comparison import controller_table

    s = quadsmc.load_scenario("paper", ["solver.t_final=7", *overrides])
    r = quadsmc.simulate(s.with_controller(controller_table("smc", s)[0]))
    assert r.ok, r.message
    return r


@pytest.mark.parametrize("evaluation", ["per_stage", "held"])
def test_smc_records_the_hover_thrust(evaluation):
    """The recorded input is the one the plant integrated: the first-order sliding mode
    (sgn() in u itself) in steady hover, 1-7 s, records a mean thrust within 1 % of the
    thrust the hover needs, m g / (cos roll cos pitch) (its altitude error stays below
    0.1 mm there), with sgn() evaluated per RK4 stage or held over the step. A sample of
    the input at the instants alone would alias its step-rate switching (22.8 N of a 6.4 N
    hover once did). The plant's mass is off the design's (`OFF_BALANCE_MASS`): at the
    design's, the start is an exact hover balance, sigma_z stays exactly 0 and the smc
    never switches (its altitude error 0), which no sampling can alias."""
    r = _smc(f"solver.sign_evaluation={evaluation}", OFF_BALANCE_MASS)
    m = (r.t >= 1.0) & (r.t < 7.0)
    need = r.scenario.plant.hover_thrust / (np.cos(r["roll"][m]) * np.cos(r["pitch"][m]))
    assert np.max(np.abs(r["altitude"][m] - r["ref_altitude"][m])) < 1e-4
    assert abs(np.mean(r["thrust"][m]) / np.mean(need) - 1.0) <= 0.01


def test_recorded_input_is_what_the_plant_integrated():
    """Over each saved interval the recorded input is the RK4-weighted average the plant
    integrated: on the paper's model the altitude rate changes over an interval by exactly
    the integral of -g + c theta c phi T / m + d_z, so with the attitude and d_z nearly
    constant over 2 ms the recorded thrust reproduces the saved rates' change to 1e-6 of the
    hover thrust, for the switching smc; and the proposed controller's recorded input is
    the average of its (continuous) control state over the interval, which differs from
    the state at the interval's start by about half the interval's change."""
    # off the design's mass: at it the paper's start is an exact hover balance, sigma_z
    # stays exactly 0 and the smc never switches, and a smooth thrust averages alike
    # under any stage weights (mutant M20 survived that)
    r = _smc("solver.save_every=8", OFF_BALANCE_MASS)
    t = r.t
    dt = np.diff(t)
    g, m = r.scenario.plant.gravity, r.scenario.plant.mass
    tilt = np.cos(r["roll"]) * np.cos(r["pitch"])
    pred = (-g + tilt[:-1] * r["thrust"][:-1] / m) * dt
    got = np.diff(r["altitude_rate"])
    keep = t[:-1] >= 1.0
    assert np.max(np.abs(got - pred)[keep]) <= 1e-6 * g * dt[0] * 10
    p = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=2"]))
    u, rec = p["u_roll"], p["roll_torque"]
    half = 0.5 * (u[1:] + u[:-1])
    moving = np.abs(np.diff(u)) > 1e-9
    assert np.max(np.abs(rec[:-1] - half)[moving]) < 0.2 * np.max(np.abs(np.diff(u))[moving])
    assert np.mean(np.abs(rec[:-1] - u[:-1])[moving]) > 0.3 * np.mean(np.abs(np.diff(u))[moving])


def test_compare_records_the_smc_hover_thrust():
    """`quadsmc compare paper` saves every step; there too the recorded thrust of the
    switching smc is the one the plant integrated, within 1 % of the hover thrust on
    average over the hover (1-7 s)."""
    from quadsmc.studies.comparison import compare

    comp = compare(quadsmc.load_scenario("paper", ["solver.t_final=7"]), ["smc"])
    r = comp.result("smc")
    assert r.scenario.solver.save_every == 1
    m = (r.t >= 1.0) & (r.t < 7.0)
    need = r.scenario.plant.hover_thrust / (np.cos(r["roll"][m]) * np.cos(r["pitch"][m]))
    assert abs(np.mean(r["thrust"][m]) / np.mean(need) - 1.0) <= 0.01


def test_rmse_and_energy_of_a_sine_are_analytic():
    """tracking_metrics on an error e = A sin(2 pi t) over whole periods: RMSE A / sqrt(2),
    IAE 2 A / pi per second, ISE A^2 / 2 per second; the control energy of u = B is B^2 T."""
    from quadsmc.metrics.formulas import tracking_metrics

    t = np.linspace(0.0, 4.0, 40001)
    A, B = 0.3, 2.0
    m = tracking_metrics(t, A * np.sin(2 * np.pi * t), np.zeros_like(t), np.full_like(t, B))
    assert m["rmse"] == pytest.approx(A / math.sqrt(2), rel=1e-6)
    assert m["iae"] == pytest.approx(4 * 2 * A / math.pi, rel=1e-6)
    assert m["ise"] == pytest.approx(4 * A * A / 2, rel=1e-6)
    assert m["control_energy"] == pytest.approx(B * B * 4.0, rel=1e-12)
