"""Assemble ``report.md``: assumptions, metrics, claims, source comparison, step study.

The Markdown helpers are in `quadsmc.reports.md_format`, the reading of a scenario file's
text in `quadsmc.reports.scenario_text` and the realistic counterpart's section in
`quadsmc.reports.realistic`; their names stay importable from here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from quadsmc.metrics.formulas import SETTLING_FLOOR, position_metrics
from quadsmc.metrics.units import OUTPUT_UNITS, metric_header, value_words
from quadsmc.reports.md_format import _fmt as _fmt
from quadsmc.reports.md_format import md_cell as md_cell
from quadsmc.reports.md_format import md_table as md_table
from quadsmc.reports.realistic import SATURATION_BAND as SATURATION_BAND
from quadsmc.reports.realistic import _ratio_words as _ratio_words
from quadsmc.reports.realistic import _span as _span
from quadsmc.reports.realistic import realistic_section as realistic_section
from quadsmc.reports.realistic import saturation as saturation
from quadsmc.reports.scenario_text import assumptions_from_text
from quadsmc.reports.scenario_text import without_section as without_section
from quadsmc.scenario.model import describe_mismatch
from quadsmc.studies.claims import design_scenario, evaluate_claims, is_design, reference_runs

if TYPE_CHECKING:
    from quadsmc.sim.result import Result
    from quadsmc.studies.claims import Reference

#: Unit of each channel's output (`quadsmc.metrics.units.OUTPUT_UNITS`).
UNITS = OUTPUT_UNITS
#: Units of the signals of the scipy cross-check that are no channel's output.
_SIGNAL_UNITS = {"thrust": "N"}


def metrics_table(
    metrics: dict,
    names: Sequence[str] = (
        "rmse",
        "iae",
        "itae",
        "max_abs_error",
        "settling_time",
        "overshoot",
        "control_energy",
        "control_tv",
        "control_rate_tv",
    ),
) -> str:
    """A Markdown table of ``metrics`` (channel -> metric name -> value): a row per channel
    (with its unit), a column per metric of ``names`` (with its units on these channels,
    `quadsmc.metrics.units.metric_unit`). A value that is a statement rather than an amount
    (a settling time that never left the band, say) is written in words
    (`quadsmc.metrics.units.value_words`).

    Examples
    --------
    >>> nan = float("nan")
    >>> print(metrics_table({"altitude": {"rmse": 0.5, "settling_time": 0.0, "overshoot": nan},
    ...                      "roll": {"rmse": 0.1, "settling_time": nan, "overshoot": 4.0}},
    ...                     names=("rmse", "settling_time", "overshoot")))
    | channel | rmse (m or rad) | settling_time (s) | overshoot (%) |
    |---|---|---|---|
    | altitude (m) | 0.5 | never left the band | undefined |
    | roll (rad) | 0.1 | not settled | 4 |
    """
    channels = list(metrics)
    return md_table(
        ["channel"] + [metric_header(n, channels) for n in names],
        [
            [f"{c} ({UNITS.get(c, '')})"]
            + [value_words(n, metrics[c][n]) or _fmt(metrics[c][n]) for n in names]
            for c in channels
        ],
    )


def claims_section(result: Result, reference: Reference | None = None) -> tuple[str, list]:
    """The claims table of ``result`` (`quadsmc.studies.claims.evaluate_claims`) and the claims."""
    claims = evaluate_claims(result, reference)
    rows = [
        [
            c.label,
            c.statement,
            c.measure,
            _fmt(c.value),
            c.threshold,
            c.reference,
            "**yes**" if c.holds else "**no**",
        ]
        for c in claims
    ]
    return md_table(
        ["figure", "claim", "measured", "value", "expected", "expected from", "shown by this run"],
        rows,
    ), claims


def build_report(
    result: Result,
    *,
    metrics: Mapping[str, dict],
    windows: Mapping[str, tuple[float, float]],
    figures: Sequence[tuple[str, str]],
    variants: Mapping[str, tuple[Result, str]] | None = None,
    step_study: dict | None = None,
    cross_check: dict | None = None,
    scenario_text: str = "",
    command: str = "",
    realistic: tuple[Result, str, str] | None = None,
    realistic_choices: Mapping[str, Result] | None = None,
    reference: Reference | None = None,
    formats: Sequence[str] = ("npz",),
    precision: str = "float64",
    kept_signals: str = "all",
) -> str:
    """Markdown text of the report for ``result`` and its companions; ``reference``: the
    corrected design's runs for its claims (`quadsmc.studies.claims.reference_runs`);
    ``formats``, ``precision``, ``kept_signals`` (``all`` or ``compared``): the result
    files written and how they store the signals (`quadsmc.sim.result.Result.save`);
    ``realistic_choices``: the realistic counterpart with each flight-ready choice undone
    (`quadsmc.reports.realistic.paper_choice_overrides`)."""

    s = result.scenario
    p = result.provenance
    src = getattr(s.controller, "acceleration_source", "n/a")
    lines = [
        f"# quadsmc report: scenario `{s.name}`",
        "",
        s.description,
        "",
        f"- status: **{result.status}** {result.message}",
        f"- controller: `{s.controller.name}`, acceleration source **{src}**",
        f"- vehicle and design model: {describe_mismatch(s)}",
        f"- integration: {p['method']}, dt = {s.solver.dt:g} s, {p['steps']} steps, "
        f"sgn() {s.solver.sign_evaluation.replace('_', ' ')}, wall time "
        f"{p['wall_time_s'] * 1e3:.1f} ms",
        f"- made by quadsmc {p['version']} at commit `{p['git_commit']}` on "
        f"{p['created_utc']}; seed {s.seed}",
    ]
    if command:
        lines.append(f"- regenerate with: `{command}`")
    lines += [
        "- full configuration: `scenario.toml`; data: "
        + ", ".join(f"`result.{f}`" for f in formats)
        + (f" (signals stored as {precision})" if precision != "float64" else "")
        + (
            " holding the signals the reports compare (`provenance.json`'s `saved_signals`; "
            "`--set report.variant_signals=all` on the paper run keeps every one)"
            if kept_signals != "all"
            else ""
        )
        + "; metrics: `metrics.json` (from the run itself)",
        "",
    ]

    assumptions = assumptions_from_text(scenario_text)
    if assumptions:
        lines += [
            "## Assumptions (quantities the paper leaves unstated)",
            "",
            "Each is a named field of `scenario.toml`; docs/errata.md lists the "
            "paper's errata and gaps (E1-E17) and how each is resolved.",
            "",
        ]
        lines += [f"- {a}" for a in assumptions]
        lines.append("")

    claims = None
    if result.ok:
        if reference is None:
            # made once here: the acceleration-source variants share it (same design)
            reference = reference_runs(s, coarse=result if is_design(s) else None)
        table, claims = claims_section(result, reference)
        held = sum(c.holds for c in claims)
        lines += [
            "## The paper's claims (the captions of Figs. 1-8)",
            "",
            f"{held} of {len(claims)} claims are shown by this run. Each is measured "
            "against the corrected design converged (the same scenario at dt and dt/2, "
            "extrapolated to dt -> 0) or against the sliding band of the theory "
            "(docs/derivation.md section 7).",
            "",
            table,
            "",
        ]
    else:
        lines += ["## The paper's claims", "", f"Not evaluated: the run {result.message}.", ""]

    lines += ["## Metrics", ""]
    for label, (t0, t1) in windows.items():
        lines += [f"### {label}: {t0:g}-{t1:g} s", "", metrics_table(metrics[label]), ""]
        pos = position_metrics(result, (t0, t1)) if result.t.size > 1 else None
        if pos:
            lines += [
                f"Horizontal position (x, y against their references): RMSE "
                f"{_fmt(pos['rmse'])} m, largest distance {_fmt(pos['max_abs_error'])} m.",
                "",
            ]
    lines += [
        "Each column's unit is that of the row's channel: rad or m for the errors, torques "
        "in N m and the thrust in N for u. `control_energy` is the integral of u^2 (so the "
        "altitude channel includes the hover thrust); `control_tv` and `control_rate_tv` "
        "are total variations of u and du/dt over the saved samples "
        f"({1 / (s.solver.dt * s.solver.save_every):g} Hz). `settling_time` is measured "
        "from the window's start into the settling band (2 % of the reference's range or "
        f"the initial error, at least {SETTLING_FLOOR['roll']:g} rad or "
        f"{SETTLING_FLOOR['altitude']:g} m): *never left the band* means the error "
        "stayed inside it throughout, *not settled* that it is outside at the window's end. "
        "`overshoot` is *undefined* where the reference turns back (a sinusoid) or neither "
        "its change nor the initial error exceeds the band.",
        "",
    ]

    if variants:
        lines += _variants_section(result, variants, reference, claims)
    if realistic:
        real, folder, text = realistic
        lines += realistic_section(
            result, real, folder, text, main_text=scenario_text, alternatives=realistic_choices
        )
    if step_study:
        lines += _step_section(step_study, s.solver.dt)
    if cross_check:
        lines += [
            "## Cross-check against scipy",
            "",
            f"The same compiled right-hand side integrated by scipy's "
            f"{cross_check['method']} (rtol {cross_check['rtol']:g}, atol "
            f"{cross_check['atol']:g}, max step {cross_check['max_step']:g} s) over "
            f"0-{cross_check['t_final']:g} s: {cross_check['nfev']} evaluations in "
            f"{cross_check['wall_s']:.1f} s (the RK4 path: "
            f"{cross_check['rk4_wall_s'] * 1e3:.1f} ms).",
            "",
            md_table(
                ["signal", "max abs difference RK4 vs scipy"],
                [
                    [_with_unit(k, UNITS.get(k) or _SIGNAL_UNITS.get(k)), _fmt(v)]
                    for k, v in cross_check["differences"].items()
                ],
            ),
            "",
        ]
    if figures:
        lines += ["## Figures", ""]
        for caption, path in figures:
            lines += [f"**{caption}**", "", f"![{caption}]({path})", ""]
    return "\n".join(lines) + "\n"


#: How `quadsmc run` keeps its comparison runs (the acceleration-source variants and the
#: realistic counterpart) unless ``report.variant_precision`` / ``report.variant_signals``
#: say otherwise: they are kept to be compared, and float32's 7 digits take a third of
#: float64's compressed size; "compared" keeps the signals the reports read of them.
VARIANT_PRECISION = "float32"
VARIANT_SIGNALS = "compared"


def variant_storage(scenario) -> tuple[str, bool]:
    """How ``quadsmc run`` keeps ``scenario``'s comparison runs: (the precision, whether
    every signal is kept), from its ``[report]`` table or the defaults above."""
    report = scenario.report
    precision = report.get("variant_precision", VARIANT_PRECISION)
    return precision, report.get("variant_signals", VARIANT_SIGNALS) == "all"


def _with_unit(name: str, unit: str | None) -> str:
    return f"{name} ({unit})" if unit else name


def _variants_section(main, variants, reference=None, main_claims=None) -> list:
    lines = [
        "## Acceleration source (erratum E8)",
        "",
        "The controller needs the channel accelerations (eq. 34). `measured` hands it the "
        "plant's true acceleration (assumption A1 read literally, the default here); "
        "`nominal` uses the design model f + g u without the unknown Delta f + d; "
        "`estimated` uses a robust exact differentiator of the measured rates; "
        "`accelerometer` (with `[sensors] accelerometer = true`) reconstructs the "
        "altitude acceleration from the accelerometer's specific force and the "
        "measured attitude, and differentiates the rates for the angles. Every source's "
        "claims are measured against the paper's design, which reads A1 as a measured "
        "acceleration: the claims a source breaks are those it does not reproduce.",
        "",
    ]
    rows = [(main.scenario.controller.acceleration_source, main, ".")]
    rows += [(name, r, folder) for name, (r, folder) in variants.items()]
    body = []
    design = design_scenario(main.scenario)
    for name, r, folder in rows:
        if r.ok:
            if r is main and main_claims is not None:
                claims = main_claims
            else:
                # a variant differs from the run in its acceleration source only, which
                # its design (the claims' reference) does not: the reference is shared
                same = reference is not None and design_scenario(r.scenario) == design
                claims = evaluate_claims(r, reference if same else None)
            alt = next((c.value for c in claims if c.figure == "Fig. 1"), float("nan"))
            roll = next((c.value for c in claims if c.figure == "Fig. 6"), float("nan"))
            held = f"{sum(c.holds for c in claims)}/{len(claims)}"
            broken = ", ".join(c.label for c in claims if not c.holds) or "none"
        else:
            alt = roll = float("nan")
            held = broken = "n/a"
        kmax = float(r["k_hat_altitude"].max()) if r["k_hat_altitude"].size else float("nan")
        body.append(
            [name, r.status, _fmt(alt), _fmt(roll), _fmt(kmax), held, broken, f"`{folder}`"]
        )
    lines += [
        md_table(
            [
                "source",
                "status",
                "altitude RMSE while d_z acts (m)",
                "roll RMSE (rad)",
                "max k_hat_4",
                "claims shown",
                "claims broken",
                "folder",
            ],
            body,
        ),
        "",
    ]
    if variants:
        name = next(iter(variants))
        precision, every = variant_storage(main.scenario)
        kept = "every signal of its run" if every else "the signals this table reads of its run"
        lines += [
            f"Each variant's folder holds its scenario, its metrics (from the whole run) and "
            f"`result.npz` with {kept} in {precision} (`report.variant_signals`, "
            "`report.variant_precision`), and no figure set: the figure *tracking errors "
            "under each acceleration source* draws them all; "
            f"`quadsmc run {main.scenario.name} --set controller.acceleration_source={name}` "
            "writes one variant's full report.",
            "",
        ]
    return lines


def _step_section(study, dt_default) -> list:
    """The step-size study (`quadsmc.reports.run.step_study`): each headline number at every
    step, its observed order of convergence, its Richardson estimate as dt -> 0 and the
    default step's error against it; the sentences come from those numbers."""
    names = list(study["converged"])
    lines = [
        "## Step-size study",
        "",
        "The scenario rerun with RK4 at several steps. Each headline number's observed "
        "order p comes from its three finest steps (p = log2 of the ratio of successive "
        "differences); its converged value is the Richardson estimate m(h) + (m(h) - "
        "m(2h)) / (2^p - 1) at the finest step h.",
        "",
    ]
    body = []
    for dt, row in sorted(study["values"].items(), reverse=True):
        mark = " (default)" if math.isclose(float(dt), dt_default) else ""
        body.append([f"{float(dt):g}{mark}"] + [_fmt(row[k]) for k in names])
    body.append(["observed order p"] + [_fmt(study["order"][k]) for k in names])
    body.append(["converged (dt -> 0)"] + [_fmt(study["converged"][k]) for k in names])
    body.append(
        ["default step's error (%)"] + [_fmt(100.0 * study["default_error"][k]) for k in names]
    )
    lines += [md_table(["dt (s)"] + names, body), ""]
    errs = study["default_error"]
    target = study["target"]
    worst = max(names, key=lambda k: abs(errs[k]) if np.isfinite(errs[k]) else -1.0)
    off = [k for k in names if np.isfinite(errs[k]) and abs(errs[k]) > target]
    if not off:
        lines.append(
            f"At the default dt = {dt_default:g} s every headline number is within "
            f"{100 * target:g} % of its converged value (largest: "
            f"{100 * abs(errs[worst]):.2g} %, {worst})."
        )
    else:
        lines.append(
            f"At the default dt = {dt_default:g} s {len(off)} of {len(names)} "
            f"headline numbers are more than {100 * target:g} % from their "
            "converged values: " + "; ".join(f"{k} {100 * errs[k]:+.2g} %" for k in off) + "."
        )
    orders = [study["order"][k] for k in names if np.isfinite(study["order"][k])]
    if orders:
        lines.append(
            f"The observed orders range from {min(orders):.2g} to {max(orders):.2g} "
            "(RK4 is of order 4 on smooth right-hand sides; sgn() makes this one "
            "discontinuous)."
        )
    return lines + [""]


__all__ = ["build_report", "assumptions_from_text", "metrics_table"]
