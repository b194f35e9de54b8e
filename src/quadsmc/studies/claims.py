"""The paper's claims (the captions of Figs. 1-8) as measurable statements about a result,
each with the value expected, where that expectation comes from, and a tolerance.

Two kinds of expectation, both able to fail (docs/derivation.md section 7):

* **The corrected design, converged.** Tracking and chattering claims compare the run with
  the corrected controller of the same scenario (its ``as_printed`` lists cleared; for a
  baseline, the proposed controller with the paper's gains) integrated at ``dt`` and
  ``dt / 2``, extrapolated to ``dt -> 0`` assuming first order (sgn() makes the
  right-hand side discontinuous; the report's step-size study measures the order). A run
  of the proposed controller must reproduce that value within `CONVERGED_RTOL` (both ways:
  a printed form that tracks *better* is not the paper's design either); a baseline is
  held to it as an upper bound.
* **The sliding band of the theory.** With the acceleration measured (A1) the closed loop
  obeys sigma_i' = d/dt(Delta f_i + d_i) - k_hat_i sgn(sigma_i) - b sigma_i/(||sigma||^2 +
  eps) (docs/derivation.md 2.1). Integrated with steps of h, sigma then stays within a band
  of width h (k_hat_i + D_i), D_i the largest rate of the uncertainty, and eq. (42) can add
  at most v_i h (k_hat_i + D_i) per second to k_hat_i. Adaptation claims compare the growth
  of k_hat with that feed.

Windows are half-open, [t0, t1), as everywhere in quadsmc. They come from the scenario
(the altitude disturbance's interval, the roll reference's, the first reference or
disturbance event), so the same claims apply to variants of the paper scenario.

Examples
--------
>>> import quadsmc
>>> from quadsmc.studies.claims import evaluate_claims
>>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=12"]))
>>> [c.figure for c in evaluate_claims(r)]            # no d_z before 20 s: no Fig. 1, 2
['Fig. 3', 'Fig. 4', 'Fig. 5', 'Fig. 6', 'Fig. 7', 'Fig. 8']
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from quadsmc.metrics.formulas import HF_CUTOFF_HZ, hf_power, window_mask
from quadsmc.sim.engine import simulate
from quadsmc.sim.result import Result

#: Relative tolerance of the tracking claims against the converged corrected design: the
#: project's target for its headline numbers (the default step is chosen to meet it).
CONVERGED_RTOL = 0.02
#: Relative tolerance used to compare bounds between runs (how far a claim's measure moved,
#: `quadsmc.reports.errata`), for measures of the order of the discretisation itself.
NO_WORSE_RTOL = 0.25
#: "Free of chattering": at most this fraction of the power above `HF_CUTOFF_HZ` of the same
#: design switching in u itself (an order of magnitude less; docs/derivation.md 7).
CHATTER_FRACTION = 0.1
#: Moving-average length that separates the input's "high frequency" part, s.
SMOOTHING_S = 0.025
#: Samples next to a disturbance's switching instant left out of its rate, D_i.
_JUMP_SAMPLES = 2


@dataclass(frozen=True)
class Claim:
    """One claim of the paper checked on a run.

    Attributes
    ----------
    figure : str
        The figure whose caption makes the claim (``Fig. 1`` ... ``Fig. 8``).
    statement : str
        The claim in words.
    measure : str
        What is measured, over which window, in which unit.
    value : float
        The measured value.
    expected : float
        The value the claim expects (see `relation`).
    tolerance : float
        Allowed difference, in the unit of `value`.
    relation : str
        ``"=="``: ``|value - expected| <= tolerance``; ``"<="``: ``value <= expected +
        tolerance``; ``">"``: ``value > expected``.
    reference : str
        Where `expected` comes from.
    holds : bool
        Whether this run shows the claim.
    label : str
        The figure, with a letter where it makes several claims (``Fig. 2a``).
    """

    figure: str
    statement: str
    measure: str
    value: float
    expected: float
    tolerance: float
    relation: str
    reference: str
    holds: bool
    label: str = ""

    @property
    def threshold(self) -> str:
        """The expectation as text: ``"0.0068 +- 0.00014"``, ``"<= 0.012"``, ``"> 0.16"``."""
        if self.relation == "==":
            return f"{self.expected:.4g} +- {self.tolerance:.2g}"
        if self.relation == "<=":
            return f"<= {self.expected + self.tolerance:.4g}"
        return f"> {self.expected:.4g}"


def _claim(figure, statement, measure, value, expected, tolerance, relation, reference):
    value, expected = float(value), float(expected)
    if relation == "==":
        holds = abs(value - expected) <= tolerance
    elif relation == "<=":
        holds = value <= expected + tolerance
    else:
        holds = value > expected
    return Claim(
        figure,
        statement,
        measure,
        value,
        expected,
        float(tolerance),
        relation,
        reference,
        bool(holds and math.isfinite(value)),
    )


# ------------------------------------------------------------------------ the reference
@dataclass(frozen=True)
class Reference:
    """The corrected design of a scenario at the run's step (``coarse``) and at half of it
    (``fine``), saved at the same instants, and the same design switching in u itself
    (``switching``: ``second_layer = false``, at the run's step); `converged` extrapolates a
    measure of the first two."""

    coarse: Result
    fine: Result
    switching: Result | None = None

    def converged(self, measure) -> float:
        """``measure(result)`` extrapolated to dt -> 0 from the two runs (first order:
        2 m(dt/2) - m(dt))."""
        return 2.0 * measure(self.fine) - measure(self.coarse)


#: What the paper's design fixes, whatever a scenario chooses (`design_scenario`): the
#: acceleration of assumption A1 measured, the full law (no ablation), and the project's
#: remedy where eq. (61)'s printed one is chosen (erratum E13).
DESIGN_FIELDS = {
    "acceleration_source": "measured",
    "use_adaptation": True,
    "second_layer": True,
    "use_norm_term": True,
    "terminal": True,
    "as_printed": (),
}


def design_scenario(scenario):
    """The paper's design, corrected, on ``scenario``: the proposed controller with the
    scenario's gains and numerical options but every printed form (``as_printed``, eq.
    (61)'s remedy; docs/errata.md) replaced by its correction, the acceleration measured
    (A1) and no ablation, on a plant and design model without printed forms; a baseline
    is replaced by the proposed controller with the paper's gains.

    Examples
    --------
    >>> import quadsmc
    >>> s = quadsmc.load_scenario("paper", ["controller.as_printed=['eq40_f']",
    ...                                     "controller.acceleration_source=nominal"])
    >>> d = design_scenario(s).controller
    >>> d.as_printed, d.acceleration_source
    ((), 'measured')
    """
    if scenario.controller.name != "asotbsmc":
        scenario = scenario.with_controller({"kind": "asotbsmc"})
    if is_design(scenario):
        return scenario
    ctrl = scenario.controller
    changes = {k: v for k, v in DESIGN_FIELDS.items() if getattr(ctrl, k) != v}
    if ctrl.singularity_remedy == "paper":
        changes["singularity_remedy"] = "band"
    if changes:
        scenario = scenario.replace_controller(
            **{k: list(v) if isinstance(v, tuple) else v for k, v in changes.items()}
        )
    if scenario.plant.as_printed or scenario.model.as_printed:
        scenario = scenario.with_overrides(["plant.as_printed=[]", "model.as_printed=[]"])
    return scenario


def is_design(scenario) -> bool:
    """Whether ``scenario`` runs the paper's corrected design itself (`design_scenario`)."""
    ctrl = scenario.controller
    return (
        ctrl.name == "asotbsmc"
        and ctrl.singularity_remedy != "paper"
        and all(getattr(ctrl, k) == v for k, v in DESIGN_FIELDS.items())
        and not scenario.plant.as_printed
        and not scenario.model.as_printed
    )


def reference_runs(scenario, coarse=None, fine=None) -> Reference:
    """The `Reference` of ``scenario``: its `design_scenario` simulated at ``solver.dt`` and
    at half of it (``save_every`` doubled, so both are saved at the same instants), and
    without the second layer at ``solver.dt``. ``coarse``/``fine``: those runs where the
    caller has them already (the run itself when it is the corrected design; the step-size
    study's half-step run)."""
    design = design_scenario(scenario)
    if coarse is None:
        coarse = simulate(design)
    if fine is None:
        sv = design.solver
        fine = simulate(
            design.with_overrides(
                [f"solver.dt={sv.dt / 2!r}", f"solver.save_every={2 * sv.save_every}"]
            )
        )
    switching = simulate(design.replace_controller(second_layer=False))
    return Reference(coarse, fine, switching)


# ------------------------------------------------------------------------ measures
def _rmse(result, signal, ref, window):
    m = window_mask(result.t, window)
    return float(np.sqrt(np.mean((result[signal][m] - result[ref][m]) ** 2)))


def _rms(result, signal, window):
    m = window_mask(result.t, window)
    return float(np.sqrt(np.mean(result[signal][m] ** 2)))


def chattering_ratio(t, u, full_range, smoothing=SMOOTHING_S) -> float:
    """RMS of what a moving average of length ``smoothing`` (s) removes from ``u``, relative
    to ``full_range`` (the input's range over the run): about 0 for a smooth input, of order
    0.1-1 for a chattering one. A relative total variation would mislead for an input that
    is almost constant, whose variation is all numerical ripple of negligible amplitude."""
    dt = float(np.median(np.diff(t)))
    n = max(3, int(round(smoothing / dt)) | 1)
    if u.size <= 2 * n or full_range <= 0:
        return float("nan")
    smooth = np.convolve(u, np.ones(n) / n, mode="same")
    hf = (u - smooth)[n:-n]
    return float(np.sqrt(np.mean(hf * hf)) / full_range)


def chattering_against(result, switching, channels, window) -> float:
    """The largest ratio, over ``channels``, of the input's power above the cutoff
    (`quadsmc.metrics.hf_power`, Welch) in ``window`` to that of ``switching`` (the same
    design switching in u itself); channels on which ``switching`` has no power above the
    cutoff beyond rounding (it does not switch there) are left out; 0 when none is left."""
    m = window_mask(result.t, window)
    ms = window_mask(switching.t, window)
    ratios = []
    for c in channels:
        ref = hf_power(switching.t[ms], switching[c][ms]).power
        scale = float(np.ptp(switching[c][ms])) or 1.0
        if ref > (1e-6 * scale) ** 2:
            ratios.append(hf_power(result.t[m], result[c][m]).power / ref)
    return max(ratios, default=0.0)


def _disturbance_rate(result, channel, window) -> float:
    """D_i: the largest rate of the channel's uncertainty and disturbance, Delta f_i + d_i,
    over ``window`` (finite differences of the recorded signal, the samples next to a
    switching instant of a disturbance left out: a jump has no finite rate)."""
    t = result.t
    d = result[f"dist_{channel}"]
    ok = window_mask(t, window)
    ok = ok[:-1] & ok[1:]
    for term in result.scenario.disturbances:
        for edge in (term.t_start, term.t_end):
            if math.isfinite(edge):
                k = int(np.searchsorted(t, edge))
                ok[max(k - _JUMP_SAMPLES, 0) : k + _JUMP_SAMPLES] = False
    if not ok.any():
        return 0.0
    return float(np.max(np.abs(np.diff(d) / np.diff(t))[ok]))


def adaptation_feed(result, channel, window) -> float:
    """What eq. (42) can add to k_hat_i over ``window`` while sigma_i stays in the sliding
    band of the controller's step h (`controller_step`): v_i h (max k_hat_i + D_i)
    (t1 - t0) (module docstring)."""
    i = ("roll", "pitch", "yaw", "altitude").index(channel)
    ctrl = result.scenario.controller
    k = result[f"k_hat_{channel}"][window_mask(result.t, window)]
    return (
        ctrl.adaptation_rate[i]
        * controller_step(result.scenario)
        * (float(k.max()) + _disturbance_rate(result, channel, window))
        * (window[1] - window[0])
    )


def controller_step(scenario) -> float:
    """The step h at which the controller's sgn() and states advance, s: the RK4 step, or
    with sampled control (``[control] rate``) its sample period."""
    every, _ = scenario.control.steps(scenario.solver.dt)
    return scenario.solver.dt * max(1, every)


def _ratio(a, b) -> float:
    """a / b, with 0 / 0 = 0 (no growth where nothing feeds it) and a / 0 = inf."""
    if b > 0:
        return a / b
    return 0.0 if a <= 0 else float("inf")


def rate_error_ratio(result, channel, window) -> float:
    """RMS of z1 = x2 - mu over ``window`` relative to 2 h (k_hat + D) / eta: once sigma is in
    its band B = h (k_hat + D) and s in its own, s' = sigma - beta phi(s) stays within 2 B,
    and z1' = -eta z1 + s' (eq. 33) keeps |z1| within 2 B / eta."""
    i = ("roll", "pitch", "yaw", "altitude").index(channel)
    m = window_mask(result.t, window)
    band = controller_step(result.scenario) * (
        float(result[f"k_hat_{channel}"][m].max()) + _disturbance_rate(result, channel, window)
    )
    bound = 2.0 * band / result.scenario.controller.eta[i]
    return _rms(result, f"z1_{channel}", window) / bound if bound > 0 else float("inf")


def _growth(result, channel, window):
    k = result[f"k_hat_{channel}"][window_mask(result.t, window)]
    return float(k[-1] - k[0])


def disturbance_interval(scenario, channel="altitude"):
    """[t0, t1) spanning the scenario's disturbance terms on ``channel`` with a finite
    interval and a nonzero amplitude (the paper's d_z: (20.0, 30.0)), or None.

    Examples
    --------
    >>> import quadsmc
    >>> disturbance_interval(quadsmc.load_scenario("paper"))
    (20.0, 30.0)
    >>> disturbance_interval(quadsmc.load_scenario("no_disturbance")) is None
    True
    """
    spans = [
        (d.t_start, d.t_end)
        for d in scenario.disturbances
        if d.channel == channel
        and d.amplitude != 0
        and np.isfinite(d.t_start)
        and np.isfinite(d.t_end)
    ]
    if not spans:
        return None
    return min(s for s, _ in spans), max(e for _, e in spans)


def calm_start(scenario) -> float:
    """Start of the claims' calm windows, s: the first reference or disturbance event after
    the start (the initial reaching is over by then in the paper scenario: sigma reaches in
    about 3 s, s within eq. (36)'s 3.7 s after), else a quarter of the run."""
    t0, t1 = scenario.solver.t_start, scenario.solver.t_final
    events = [r.t_start for r in scenario.reference if r.kind != "constant"]
    events += [d.t_start for d in scenario.disturbances if d.amplitude != 0]
    events = [e for e in events if math.isfinite(e) and t0 + 1.0 < e < t1]
    return min(events) if events else t0 + 0.25 * (t1 - t0)


# ------------------------------------------------------------------------ the claims
def evaluate_claims(result, reference: Reference | None = None) -> list:
    """Check each caption claim of the paper on ``result`` (see the module docstring).

    Parameters
    ----------
    result : Result
        A finished run.
    reference : Reference, optional
        The corrected design's runs (`reference_runs`); computed when not given (two runs
        of the scenario).

    Returns
    -------
    list of Claim
        In figure order. Claims about internals a controller does not have (k_hat, the
        virtual control mu) are left out, so a baseline is judged on those that apply.
    """
    s = result.scenario
    if reference is None:
        reference = reference_runs(s, coarse=result if is_design(s) else None)
    proposed = s.controller.name == "asotbsmc"
    adaptive = "k_hat_altitude" in result.signals
    backstepping = "z1_pitch" in result.signals
    t_end = s.solver.t_final
    claims = []
    dist = disturbance_interval(s)
    roll_ref = [r for r in s.reference if r.channel == "roll" and r.kind == "sinusoid"]
    calm = (calm_start(s), t_end)
    tracking = "==" if proposed else "<="
    conv = (
        "the corrected design converged (dt and dt/2, first order)"
        if proposed
        else "the proposed (corrected) design converged, as an upper bound"
    )

    def converged_claim(figure, statement, measure, fn):
        expected = reference.converged(fn)
        claims.append(
            _claim(
                figure,
                statement,
                measure,
                fn(result),
                expected,
                CONVERGED_RTOL * abs(expected),
                tracking,
                conv,
            )
        )

    if dist and dist[1] <= t_end:
        converged_claim(
            "Fig. 1",
            "altitude tracking is robust to the disturbance d_z",
            f"altitude RMSE over [{dist[0]:g}, {dist[1]:g}) s, m",
            lambda r: _rmse(r, "altitude", "ref_altitude", dist),
        )
        if adaptive:
            feed = adaptation_feed(result, "altitude", dist)
            claims.append(
                _claim(
                    "Fig. 2",
                    "k_hat_4 grows while the disturbance acts, by more than sliding "
                    "alone feeds eq. (42)",
                    f"growth of k_hat_4 over [{dist[0]:g}, {dist[1]:g}) s",
                    _growth(result, "altitude", dist),
                    feed,
                    0.0,
                    ">",
                    "the sliding band's feed v_4 h (k_hat_4 + D_4) T",
                )
            )
            before = (calm[0], dist[0])
            if before[1] > before[0]:
                feed = adaptation_feed(result, "altitude", before)
                claims.append(
                    _claim(
                        "Fig. 2",
                        "k_hat_4 grows when the disturbance appears, and not before "
                        "(sigma_4 stays in its sliding band)",
                        f"growth of k_hat_4 over [{before[0]:g}, {before[1]:g}) s",
                        _growth(result, "altitude", before),
                        feed,
                        0.0,
                        "<=",
                        "the sliding band's feed v_4 h (k_hat_4 + D_4) T",
                    )
                )
    # chattering where the switching works hardest: while d_z acts, past its onset's jump
    busy = (dist[0] + 0.5, dist[1]) if dist and dist[1] <= t_end else calm
    for fig, channels in (
        ("Fig. 3", ("roll_torque", "pitch_torque", "yaw_torque")),
        ("Fig. 4", ("thrust",)),
    ):
        claims.append(
            _claim(
                fig,
                "the control input is free of chattering",
                f"largest power above {HF_CUTOFF_HZ:g} Hz of {', '.join(channels)} over "
                f"[{busy[0]:g}, {busy[1]:g}) s relative to the same design switching in u",
                chattering_against(result, reference.switching, channels, busy),
                CHATTER_FRACTION,
                0.0,
                "<=",
                "the same design switching in u (second_layer = false), at this step",
            )
        )
    converged_claim(
        "Fig. 5",
        "pitch and yaw converge and track their references",
        f"largest RMSE of pitch, yaw over [{calm[0]:g}, {calm[1]:g}) s, rad",
        lambda r: max(_rmse(r, c, f"ref_{c}", calm) for c in ("pitch", "yaw")),
    )
    if roll_ref:
        w = (roll_ref[0].t_start + 3.0, min(roll_ref[0].t_end, t_end))
        if w[1] > w[0]:
            converged_claim(
                "Fig. 6",
                "roll tracks its sinusoidal reference",
                f"roll RMSE over [{w[0]:g}, {w[1]:g}) s, rad",
                lambda r: _rmse(r, "roll", "ref_roll", w),
            )
    if adaptive:
        ratios = [
            _ratio(_growth(result, c, calm), adaptation_feed(result, c, calm))
            for c in ("roll", "pitch", "yaw")
        ]
        claims.append(
            _claim(
                "Fig. 7",
                "k_hat_1..3 settle: once sliding, they grow only by what the band feeds eq. (42)",
                f"largest growth of k_hat_1..3 over [{calm[0]:g}, {calm[1]:g}) s"
                " relative to its band's feed",
                max(ratios),
                1.0,
                0.0,
                "<=",
                "the sliding band's feed v_i h (k_hat_i + D_i) T",
            )
        )
    if backstepping and proposed:
        quiet = (calm[0], dist[0]) if dist and dist[0] > calm[0] else calm
        claims.append(
            _claim(
                "Fig. 8",
                "pitch and yaw rates track their desired values mu (eq. 28) as the "
                "sliding band allows",
                f"largest RMS of rate - mu for pitch, yaw over "
                f"[{quiet[0]:g}, {quiet[1]:g}) s relative to 2 h (k_hat + D) / eta",
                max(rate_error_ratio(result, c, quiet) for c in ("pitch", "yaw")),
                1.0,
                0.0,
                "<=",
                "the first layer driven by the sliding band: z1' = -eta z1 + s'",
            )
        )
    return _labelled(claims)


def _labelled(claims) -> list:
    """The claims with their `Claim.label`: the figure, lettered where it has several."""
    figures = [c.figure for c in claims]
    seen: dict = {}
    out = []
    for c in claims:
        if figures.count(c.figure) > 1:
            seen[c.figure] = seen.get(c.figure, 0) + 1
            out.append(replace(c, label=f"{c.figure}{'abcdefgh'[seen[c.figure] - 1]}"))
        else:
            out.append(replace(c, label=c.figure))
    return out
