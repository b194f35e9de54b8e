"""Assemble ``report.md``: assumptions, metrics, claims, source comparison, step study."""

from __future__ import annotations

import math
import re

import numpy as np

from quadsmc.metrics.formulas import channel_metrics, position_metrics, window_mask
from quadsmc.scenario.model import describe_mismatch
from quadsmc.studies.claims import adaptation_feed, disturbance_interval, evaluate_claims

UNITS = {"roll": "rad", "pitch": "rad", "yaw": "rad", "altitude": "m"}


def md_cell(value) -> str:
    """One Markdown table cell: a ``|`` escaped (it would end the cell), no line break."""
    return str(value).replace("|", "\\|").replace("\n", " ")


def md_table(head, rows) -> str:
    """A Markdown table of ``head`` (column titles) and ``rows`` (lists of cells, each as
    long as ``head``), every cell through `md_cell`.

    Examples
    --------
    >>> print(md_table(["a", "b"], [["1", "max|e|"]]))
    | a | b |
    |---|---|
    | 1 | max\\|e\\| |
    """
    head = list(head)
    lines = ["| " + " | ".join(md_cell(h) for h in head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        row = list(row)
        if len(row) != len(head):
            raise ValueError(f"table row has {len(row)} cells for {len(head)} columns: {row!r}")
        lines.append("| " + " | ".join(md_cell(c) for c in row) + " |")
    return "\n".join(lines)


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        a = abs(v)
        if a != 0 and (a < 1e-3 or a >= 1e5):
            return f"{v:.3e}"
        return f"{v:.4g}"
    return str(v)


def assumptions_from_text(text: str) -> list:
    """The ``# ASSUMPTION:`` comment blocks of a scenario file, each with the lines it
    documents (up to the next blank line or comment block)."""
    out = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        m = re.search(r"#\s*ASSUMPTION:?\s*(.*)", line)
        if m and line.startswith("#"):
            words = [m.group(1)]
            i += 1
            while i < len(lines) and lines[i].strip().startswith("#"):
                words.append(lines[i].strip().lstrip("#").strip())
                i += 1
            out.append(" ".join(w for w in words if w))
            continue
        if m:  # trailing comment on a setting line
            out.append(f"`{line.split('#')[0].strip()}`: {m.group(1)}")
        i += 1
    return out


def without_section(text: str, section: str) -> str:
    """``text`` (TOML) without the lines of table ``[section]`` (up to the next table)."""
    out, skipping = [], False
    for line in text.splitlines():
        head = re.match(r"\s*\[\[?\s*([A-Za-z0-9_.]+)\s*\]\]?", line)
        if head:
            skipping = head.group(1) == section
        if not skipping:
            out.append(line)
    return "\n".join(out)


def _ratio_words(a, b, what) -> str:
    """``b`` against ``a`` in words computed from the numbers: "3.2 times", "0.41 times"
    or "equal to"."""
    if not (np.isfinite(a) and np.isfinite(b)) or a == 0:
        return f"{what} {_fmt(b)} against {_fmt(a)}"
    r = b / a
    if abs(r - 1.0) < 0.005:
        return f"{what} equal to the paper model's ({_fmt(b)})"
    return f"{what} {r:.3g} times the paper model's ({_fmt(b)} against {_fmt(a)})"


#: A rotor's thrust counts as at a limit within this fraction of its range (idle k w_min^2
#: to full k w_max^2) from it: a lagging motor approaches a limit its command sits at
#: exponentially and never reaches it exactly.
SATURATION_BAND = 0.05


def saturation(result, window) -> dict | None:
    """Per rotor, the percentage of the samples of ``window`` at which its recorded thrust
    (averaged over the saved interval) is within `SATURATION_BAND` of its range from the
    idle limit k w_min^2 or from the full limit k w_max^2 of ``[actuators]``:
    ``{"idle": [4], "full": [4]}``; None on a vehicle without rotor limits."""
    s = result.scenario
    act = s.actuators
    if not act.limited:
        return None
    k = s.plant.thrust_factor
    lo, hi = k * act.min_rotor_speed**2, k * act.max_rotor_speed**2
    m = window_mask(result.t, window)
    thr = np.column_stack([result[f"thrust_{j}"][m] for j in range(1, 5)])
    band = SATURATION_BAND * (hi - lo)
    return {
        "idle": (100.0 * np.mean(thr <= lo + band, axis=0)).tolist(),
        "full": (100.0 * np.mean(thr >= hi - band, axis=0)).tolist(),
    }


def _span(values) -> str:
    lo, hi = min(values), max(values)
    return f"{lo:.0f} %" if round(lo) == round(hi) else f"{lo:.0f}-{hi:.0f} %"


def realistic_section(main, real, folder, text, main_text="") -> list:
    """Markdown lines comparing the run with its realistic counterpart (the same manoeuvre
    on a realistic vehicle), with the numbers that change and sentences computed from them;
    ``text`` and ``main_text`` are the two scenarios' TOML, so only the counterpart's added
    assumptions are listed."""
    rs = real.scenario
    lines = [
        f"## The realistic counterpart: `{rs.name}`",
        "",
        f"{rs.description}. Its full report, figures and data are in "
        f"[`{folder}/`]({folder}/report.md). What it adds to the paper's model:",
        "",
    ]
    lines += [
        f"- {a}"
        for a in assumptions_from_text(without_section(text, "reference"))
        if a not in assumptions_from_text(main_text)
    ]
    lines.append("")
    if not real.ok:
        return lines + [f"It **diverged**: {real.message}.", ""]
    t0, t1 = main.scenario.solver.t_start, min(main.scenario.solver.t_final, rs.solver.t_final)
    d0, d1 = disturbance_interval(main.scenario) or (t1, t1)
    windows = {"before d_z": (t0, d0), "while d_z acts": (d0, d1), "after d_z": (d1, t1)}
    windows = {k: w for k, w in windows.items() if w[1] - w[0] > 1e-9}

    def measure(r):
        row = {}
        for name, w in windows.items():
            m = channel_metrics(r, w)
            row[f"altitude RMSE {name}, [{w[0]:g}, {w[1]:g}) s (m)"] = m["altitude"]["rmse"]
            row[f"largest altitude error {name} (m)"] = m["altitude"]["max_abs_error"]
            row[f"roll RMSE {name} (rad)"] = m["roll"]["rmse"]
            if "k_hat_altitude" in r.signals:
                k = r["k_hat_altitude"][window_mask(r.t, w)]
                row[f"growth of k_hat_4 {name}"] = float(k[-1] - k[0])
        thr = np.column_stack([r[f"thrust_{j}"] for j in range(1, 5)])
        row["smallest rotor thrust (N)"] = float(thr.min())
        row["largest rotor thrust (N)"] = float(thr.max())
        return row

    a, b = measure(main), measure(real)
    lines += [
        md_table(
            ["measure", "paper's model", "realistic"], [[k, _fmt(a[k]), _fmt(b[k])] for k in a]
        ),
        "",
    ]
    sat = {name: saturation(real, w) for name, w in windows.items()}
    if any(v is not None for v in sat.values()):
        lines += [
            f"Time each rotor's thrust spends at its limits (within "
            f"{100 * SATURATION_BAND:g} % of its range from idle k w_min^2 or full "
            "k w_max^2), % of the window:",
            "",
        ]
        lines += [
            md_table(
                ["window"]
                + [f"rotor {j} idle" for j in range(1, 5)]
                + [f"rotor {j} full" for j in range(1, 5)],
                [
                    [name] + [f"{x:.1f}" for x in v["idle"]] + [f"{x:.1f}" for x in v["full"]]
                    for name, v in sat.items()
                    if v is not None
                ],
            ),
            "",
        ]
    words = []
    for name, w in windows.items():
        key = f"altitude RMSE {name}, [{w[0]:g}, {w[1]:g}) s (m)"
        words.append(_ratio_words(a[key], b[key], f"{name}, the altitude RMSE is"))
        v = sat.get(name)
        if v is not None:
            if max(v["idle"]) == 0 and max(v["full"]) == 0:
                words.append(f"{name}, no rotor comes near a limit")
            else:
                words.append(
                    f"{name}, the rotors are near idle for {_span(v['idle'])} and "
                    f"near full for {_span(v['full'])} of the time"
                )
        if "k_hat_altitude" in real.signals:
            grow = b[f"growth of k_hat_4 {name}"]
            feed = adaptation_feed(real, "altitude", w)
            if grow > feed:
                times = f"{grow / feed:.3g} times" if feed > 0 else "more than"
                words.append(
                    f"{name}, k_hat_4 grows by {_fmt(grow)}, {times} what sliding "
                    "feeds eq. (42) (sigma_4 is off its sliding band: the gain "
                    "winds up)"
                )
            else:
                words.append(
                    f"{name}, k_hat_4 grows by {_fmt(grow)}, within what sliding "
                    f"feeds eq. (42) ({_fmt(feed)})"
                )
        key = f"roll RMSE {name} (rad)"
        words.append(_ratio_words(a[key], b[key], f"{name}, the roll RMSE is"))
    lines += ["In numbers: " + "; ".join(words) + ".", ""]
    return lines


def metrics_table(
    metrics: dict,
    names=(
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
    return md_table(
        ["channel"] + list(names),
        [[f"{c} ({UNITS.get(c, '')})"] + [_fmt(metrics[c][n]) for n in names] for c in metrics],
    )


def claims_section(result, reference=None) -> tuple[str, list]:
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
    result,
    *,
    metrics,
    windows,
    figures,
    variants=None,
    step_study=None,
    cross_check=None,
    scenario_text="",
    command="",
    realistic=None,
    reference=None,
) -> str:
    """Markdown text of the report for ``result`` and its companions; ``reference``: the
    corrected design's runs for its claims (`quadsmc.studies.claims.reference_runs`)."""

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
        "- full configuration: `scenario.toml`; data: `result.npz`, `result.csv`, "
        "`result.mat`; metrics: `metrics.json`",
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

    if result.ok:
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
        "Errors in rad or m; `control_energy` is the integral of u^2 (torques in N m, "
        "thrust in N, so the altitude channel includes the hover thrust); `control_tv` "
        "and `control_rate_tv` are total variations of u and du/dt over the saved "
        f"samples ({1 / (s.solver.dt * s.solver.save_every):g} Hz).",
        "",
    ]

    if variants:
        lines += _variants_section(result, variants, reference)
    if realistic:
        real, folder, text = realistic
        lines += realistic_section(result, real, folder, text, main_text=scenario_text)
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
                [[k, _fmt(v)] for k, v in cross_check["differences"].items()],
            ),
            "",
        ]
    if figures:
        lines += ["## Figures", ""]
        for caption, path in figures:
            lines += [f"**{caption}**", "", f"![{caption}]({path})", ""]
    return "\n".join(lines) + "\n"


def _variants_section(main, variants, reference=None) -> list:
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
    for name, r, folder in rows:
        if r.ok:
            claims = evaluate_claims(r, reference if r is main else None)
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
