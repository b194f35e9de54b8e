"""Waypoint references flown without stopping: ``min_snap_waypoints`` (degree-7 segments)
and ``min_jerk_waypoints`` (degree 5), solved at build time and evaluated by the compiled
reference kernel. Each property here could fail: the derivatives the kernel reports, the
continuity the docstrings claim, the waypoints and the rest at the ends, optimality against
the rest-to-rest segments, the validation messages, and a closed loop flying them."""

from __future__ import annotations

import numpy as np
import numpy.polynomial.polynomial as P
import pytest

import quadsmc
from quadsmc.inputs.references import (
    MAX_WAYPOINTS,
    REF_CHANNELS,
    WAYPOINT_ORDER,
    ReferenceTerm,
    evaluate_reference,
    waypoint_polynomials,
)

#: Uneven legs (0.7 s to 4 s) and a reversal, so that nothing is symmetric by accident.
TIMES = (1.0, 2.5, 3.2, 6.0, 10.0)
VALUES = (0.0, 1.5, 2.5, -1.0, 0.5)
KINDS = tuple(WAYPOINT_ORDER)
#: The rest-to-rest segment of the same order, stopping at every waypoint.
REST_TO_REST = {"min_snap_waypoints": "smooth_step", "min_jerk_waypoints": "min_jerk_step"}
X = REF_CHANNELS.index("x")


def _flown(kind, times=TIMES, values=VALUES, channel="x"):
    return ReferenceTerm(channel, kind, waypoints=values, times=times)


def _stopping(kind, times=TIMES, values=VALUES, channel="x"):
    """The same waypoints as a sequence of rest-to-rest segments (plus the start value)."""
    steps = [
        ReferenceTerm(
            channel,
            REST_TO_REST[kind],
            values[i + 1] - values[i],
            times[i],
            duration=times[i + 1] - times[i],
        )
        for i in range(len(times) - 1)
    ]
    return [ReferenceTerm(channel, "constant", values[0])] + steps


def _grid(h):
    return np.arange(TIMES[0] - 1.0, TIMES[-1] + 1.0 + h / 2, h)


@pytest.mark.parametrize("kind", KINDS)
def test_derivatives_match_finite_differences(kind):
    """Velocity, acceleration and jerk equal the central differences of the derivative
    below (h = 1e-4 s: truncation h^2/6 |x''''| well under the tolerance, 1e-6 of each
    derivative's scale). Left out: three samples around the first and last waypoint, where
    the derivative above the claimed end smoothness jumps (snap for minimum snap, jerk for
    minimum jerk), so a central difference straddling it is off by O(1)."""
    h = 1e-4
    t = _grid(h)
    r = evaluate_reference([_flown(kind)], t)[:, X, :]
    keep = (np.abs(t - TIMES[0]) > 3 * h) & (np.abs(t - TIMES[-1]) > 3 * h)
    keep[:2] = keep[-2:] = False
    for k in range(3):
        fd = np.gradient(r[:, k], h)
        scale = np.max(np.abs(r[:, k + 1]))
        assert scale > 0
        np.testing.assert_allclose(fd[keep], r[keep, k + 1], rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("kind", KINDS)
def test_continuity_at_the_waypoints(kind):
    """C^(2r-2) at every interior waypoint (C^6 for minimum snap, C^4 for minimum jerk),
    although only derivatives 1..r-1 are constrained to be continuous: the jumps of
    derivatives r..2r-2 vanish only at the optimum (the stationarity conditions of the
    convex problem), so this checks the solve, not just the packing. The next derivative
    does jump (the claim is sharp). The kernel's four orders agree across each waypoint."""
    r = WAYPOINT_ORDER[kind]
    coeffs = waypoint_polynomials(TIMES, VALUES, r)
    dur = np.diff(TIMES)
    for i in range(len(dur) - 1):
        for k in range(2 * r):
            left = P.polyval(1.0, P.polyder(coeffs[i], k)) / dur[i] ** k
            right = P.polyval(0.0, P.polyder(coeffs[i + 1], k)) / dur[i + 1] ** k
            scale = max(
                np.max(np.abs(P.polyval(np.linspace(0, 1, 11), P.polyder(c, k)) / d**k))
                for c, d in zip(coeffs, dur)
            )
            if k <= 2 * r - 2:
                assert abs(left - right) <= 1e-9 * scale, (i, k)
            else:
                assert abs(left - right) > 1e-3 * scale, (i, k)
    eps = 1e-9
    inner = np.array(TIMES[1:-1])
    before = evaluate_reference([_flown(kind)], inner - eps)[:, X, :]
    at = evaluate_reference([_flown(kind)], inner)[:, X, :]
    np.testing.assert_allclose(before, at, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("kind", KINDS)
def test_passes_every_waypoint_and_rests_at_the_ends(kind):
    """The reference is each waypoint at its time; before the first and after the last it
    holds them with every derivative exactly zero; at the first and last waypoint it is at
    rest to derivative r-1 (velocity, acceleration and, for minimum snap, jerk)."""
    term = _flown(kind)
    r = evaluate_reference([term], TIMES)[:, X, :]
    np.testing.assert_allclose(r[:, 0], VALUES, rtol=0, atol=1e-12)
    hold = evaluate_reference([term], [TIMES[0] - 5.0, TIMES[-1] + 5.0])[:, X, :]
    assert hold[:, 0].tolist() == pytest.approx([VALUES[0], VALUES[-1]], abs=1e-12)
    assert np.all(hold[:, 1:] == 0.0)
    rest = WAYPOINT_ORDER[kind] - 1
    scale = np.max(np.abs(evaluate_reference([term], _grid(1e-2))[:, X, :]), axis=0)
    assert np.all(np.abs(r[[0, -1], 1 : rest + 1]) <= 1e-9 * scale[1 : rest + 1])
    if rest < 3:  # minimum jerk: the jerk jumps at the ends (C^2 there, as documented)
        just_after = evaluate_reference([term], [TIMES[0] + 1e-6])[0, X, 3]
        assert abs(just_after) > 1e-3 * scale[3]


@pytest.mark.parametrize("kind", KINDS)
def test_two_waypoints_are_the_rest_to_rest_segment(kind):
    """With two waypoints nothing is free: the trajectory is the septic smooth step
    (minimum snap) or the quintic minimum-jerk step (minimum jerk), evaluated by their own
    code paths. The grid steps over the ends themselves, where the minimum-jerk step's
    jerk jumps and the two take different (equally valid) sides of the jump."""
    times, values = (2.0, 5.0), (1.0, -2.0)
    t = np.arange(0.005, 7.0, 0.01)
    got = evaluate_reference([_flown(kind, times, values)], t)[:, X, :]
    want = evaluate_reference(_stopping(kind, times, values), t)[:, X, :]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.max(np.abs(want)))


@pytest.mark.parametrize("kind", KINDS)
def test_costs_less_than_stopping_at_every_waypoint(kind):
    """The rest-to-rest segments through the same waypoints at the same times meet every
    constraint of the problem (they are C^(r-1) and at rest at the ends), so the minimiser
    must not cost more; flying through without stopping should cost clearly less. The
    integral of the squared r-th derivative is computed the same way for both: the kernel's
    jerk (differentiated once more for snap) on a 1 ms grid, trapezoidal rule."""
    h = 1e-3
    t = _grid(h)

    def cost(terms):
        jerk = evaluate_reference(terms, t)[:, X, 3]
        x = np.gradient(jerk, h) if WAYPOINT_ORDER[kind] == 4 else jerk
        integrate = getattr(np, "trapezoid", None) or np.trapz  # noqa: NPY201 (numpy < 2)
        return integrate(x * x, t)

    flown, stopping = cost([_flown(kind)]), cost(_stopping(kind))
    assert flown < 0.8 * stopping


def _raw_with(term: dict) -> dict:
    """figure-eight's configuration (position loop on) with x flown by ``term``."""
    raw = dict(quadsmc.load_scenario("figure-eight").source)
    raw["reference"] = [raw["reference"][0], term]
    return raw


GOOD = {
    "channel": "x",
    "kind": "min_snap_waypoints",
    "times": [5.0, 8.0, 11.0],
    "waypoints": [0.0, 1.0, 0.0],
}
BAD = [
    (
        {"times": [5.0, 8.0, 8.0]},
        r"reference\.1\.times\[2\] = 8\.0 must exceed "
        r"reference\.1\.times\[1\] = 8\.0",
    ),
    ({"times": [5.0, 8.0]}, r"reference\.1\.times has 2 entries and reference\.1\.waypoints 3"),
    (
        {"times": [5.0], "waypoints": [1.0]},
        r"reference\.1\.waypoints has 1 entries: .* between "
        r"2 and \d+ waypoints",
    ),
    (
        {
            "times": [float(i) for i in range(MAX_WAYPOINTS + 1)],
            "waypoints": [0.0] * (MAX_WAYPOINTS + 1),
        },
        rf"reference\.1\.waypoints has {MAX_WAYPOINTS + 1} entries: .* between 2 and "
        rf"{MAX_WAYPOINTS}",
    ),
    (
        {"times": [5.0, float("inf"), 11.0]},
        r"reference\.1\.times\[1\] = inf is not finite: expected a finite number",
    ),
    ({"waypoints": [0.0, "a", 0.0]}, r"reference\.1\.waypoints\[1\] = 'a' has the wrong type"),
    ({"waypoints": 1.0}, r"reference\.1\.waypoints = 1\.0 must be a list of numbers"),
    ({"times": None}, r"reference\.1\.times is missing"),
    ({"amplitude": 1.0}, r"reference\.1\.amplitude is not a field of a min_snap_waypoints"),
    (
        {"kind": "smooth_step", "amplitude": 1.0, "duration": 2.0},
        r"reference\.1\.waypoints is only used by the waypoint kinds",
    ),
]


@pytest.mark.parametrize("change,message", BAD, ids=[m[:40] for _, m in BAD])
def test_bad_waypoints_are_rejected_naming_the_field(change, message):
    term = dict(GOOD, **change)
    term = {k: v for k, v in term.items() if v is not None}
    quadsmc.Scenario.from_dict(_raw_with(GOOD))  # the unchanged term is valid
    with pytest.raises(quadsmc.ConfigError, match=message):
        quadsmc.Scenario.from_dict(_raw_with(term))


def test_bad_waypoints_from_the_command_line_are_rejected():
    with pytest.raises(quadsmc.ConfigError, match=r"reference\.0\.times has 2 entries"):
        quadsmc.load_scenario("waypoints", ["reference.0.times=[1.0, 5.0]"])


# ------------------------------------------------------------------ closed loop
#: Three 3-D waypoints after the start, 3 s apart, on figure-eight's realistic vehicle.
LOOP_TIMES = [1.0, 4.0, 7.0, 10.0]
LOOP = {"x": [0.0, 1.5, 2.0, 0.5], "y": [0.0, 0.5, 2.0, 2.5], "altitude": [0.0, 2.0, 3.0, 2.0]}


@pytest.fixture(scope="module")
def flown_loop():
    raw = dict(quadsmc.load_scenario("figure-eight").source)
    raw["reference"] = [
        {"channel": c, "kind": "min_snap_waypoints", "times": LOOP_TIMES, "waypoints": w}
        for c, w in LOOP.items()
    ]
    raw["solver"] = dict(raw["solver"], t_final=13.0)
    raw["report"] = dict(raw["report"], metrics_window=[1.0, 13.0])
    r = quadsmc.simulate(quadsmc.Scenario.from_dict(raw))
    assert r.ok, r.message
    return r


def test_closed_loop_flies_through_the_waypoints(flown_loop):
    """The rigid body with rotor limits, lag, noise and 500 Hz control (figure-eight's
    vehicle), position loop around the paper's controller: at each waypoint's time the
    vehicle is within 0.35 m of it horizontally (legs of 1.5 to 2 m; the drag, 0.25 N s/m
    at up to 1.2 m/s, is an acceleration the PD position loop has no feed-forward for, and
    it lags by about 0.2 m), within 2 cm in altitude; horizontal RMSE below 0.3 m and at
    most 0.6 m off the path over the flight (which starts with the paper's 0.1 rad initial
    tilt); 3 s after the last waypoint it has settled on it within 0.1 m."""
    from quadsmc.metrics.formulas import position_metrics

    r = flown_loop
    for j, tw in enumerate(LOOP_TIMES[1:], start=1):
        i = np.searchsorted(r.t, tw)
        assert np.hypot(r["x"][i] - LOOP["x"][j], r["y"][i] - LOOP["y"][j]) < 0.35, tw
        assert abs(r["altitude"][i] - LOOP["altitude"][j]) < 0.02, tw
    p = position_metrics(r, (1.0, 13.0))
    assert p["rmse"] < 0.3 and p["max_abs_error"] < 0.6
    assert np.hypot(r["x"][-1] - LOOP["x"][-1], r["y"][-1] - LOOP["y"][-1]) < 0.1


def test_builtin_waypoints_scenario_is_a_3d_path_flown_without_stopping():
    """The built-in `waypoints` scenario gives x, y and altitude the same times and at least
    five waypoints after the start, and its reference does not stop in between (speed
    above 0.1 m/s at every interior waypoint)."""
    s = quadsmc.load_scenario("waypoints")
    terms = {r.channel: r for r in s.reference}
    assert set(terms) == {"x", "y", "altitude"}
    assert all(r.kind == "min_snap_waypoints" for r in terms.values())
    times = terms["x"].times
    assert len(times) >= 6 and all(r.times == times for r in terms.values())
    ref = evaluate_reference(list(s.reference), times[1:-1])
    speed = np.linalg.norm(ref[:, [REF_CHANNELS.index(c) for c in terms], 1], axis=1)
    assert np.all(speed > 0.1)
