"""Files of a comparison: ``metrics.csv`` (every metric), ``table.md`` (the main ones),
``metrics.json`` (rows with each run's provenance), ``figures/`` and ``report.md`` (rankings
and, in words, where the proposed controller is better, equal or worse than each
baseline). Every file is written atomically."""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
from pathlib import Path

from quadsmc.core.provenance import provenance
from quadsmc.metrics.formulas import HF_CUTOFF_HZ, jsonable
from quadsmc.metrics.reaching import sliding_signal, transient_instants
from quadsmc.metrics.units import metric_header, metric_unit, value_words
from quadsmc.reports.compare_figures import (
    fig_control_zoom,
    fig_metric_bars,
    fig_overlay,
    fig_sweep,
)
from quadsmc.reports.figures import save_figure
from quadsmc.reports.md_format import md_table
from quadsmc.scenario.model import describe_mismatch
from quadsmc.sim.result import atomic_write_text
from quadsmc.studies.comparison import (
    ABLATIONS,
    EQUAL_RATIO,
    MAIN_METRICS,
    PROPOSED,
    as_float,
    metric_columns,
    ranking,
    rows_for,
    verdict,
)
from quadsmc.vehicle.paper_model import CHANNELS

_METRIC_WORDS = {
    "rmse": "RMSE",
    "itae": "ITAE",
    "max_abs_error": "largest error",
    "control_energy": "control energy",
    "control_tv": "control total variation",
    "hf_power": f"control power above {HF_CUTOFF_HZ:g} Hz",
    "udot_sign_changes_per_s": "sign changes of du/dt",
}

#: Columns of the verdicts, in reading order: (column, words, unit): every main metric
#: of every channel (MAIN_METRICS), then the peak rotor thrust. Reaching times are left
#: out: each controller's sliding variable is a different quantity.
VERDICT_COLUMNS = tuple(
    (f"{c}.{m}", f"{c} {_METRIC_WORDS[m]}", metric_unit(f"{c}.{m}"))
    for c in CHANNELS
    for m in MAIN_METRICS
) + (("vehicle.peak_rotor_thrust", "peak rotor thrust", metric_unit("peak_rotor_thrust")),)

#: Markdown table columns per channel.
TABLE_METRICS = (
    "rmse",
    "max_abs_error",
    "itae",
    "control_energy",
    "control_tv",
    "hf_power",
    "udot_sign_changes_per_s",
    "reaching_time",
)


def _fmt(v) -> str:
    v = as_float(v)
    if not math.isfinite(v):
        return "n/a"
    if v == 0:
        return "0"
    return f"{v:.3g}" if 1e-3 <= abs(v) < 1e4 else f"{v:.2e}"


def provenance_line(comp, command="") -> str:
    """Who made a comparison file: version, commit, scenario, seed, command."""
    prov = provenance(comp.scenario)
    return (
        f"made by quadsmc {prov['version']} at commit {prov['git_commit']} on "
        f"{prov['created_utc']} from scenario {comp.scenario.name!r} (seed "
        f"{comp.scenario.seed})"
        + (f" with `{command}`" if command else "")
        + "; every run's parameters are in metrics.json"
    )


def csv_text(rows, header="") -> str:
    """The rows as CSV; ``header`` becomes a first line starting with ``#`` (read with
    ``pandas.read_csv(path, comment="#")``)."""
    cols = ["controller", "sweep_value", "status", "gains"] + metric_columns(rows)
    buf = io.StringIO()
    if header:
        buf.write(f"# {header}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(
            [
                ""
                if r.get(c) is None
                else (repr(float(r[c])) if isinstance(r.get(c), float) else r[c])
                for c in cols
            ]
        )
    return buf.getvalue()


def _cell(comp, row, channel, metric, value) -> str:
    """One metric of one controller in words where its value is a statement: a reaching
    time of NaN says why (no sliding variable, no transient in the window, or not
    reached); a settling time of 0 that the error never left the band."""
    key = f"{channel}.{metric}"
    if row.get(key) is None:
        return _fmt(None)
    words = value_words(metric, row[key])
    if metric == "reaching_time" and words == value_words(metric, float("nan")):
        res = comp.results.get((row["controller"], value))
        if res is not None and sliding_signal(res, channel) is None:
            return "no sliding variable"
        if res is not None and transient_instants(res, comp.window).size == 0:
            return "no transient in the window"
    return words or _fmt(row[key])


def markdown_tables(comp, value=None) -> str:
    """The comparison's Markdown tables at sweep ``value``: per channel, a row per
    controller and a column per metric of `TABLE_METRICS` (with its unit), then the
    extreme rotor thrusts."""
    rows = rows_for(comp.rows, value)
    out = []
    for c in CHANNELS:
        cols = [m for m in TABLE_METRICS if any(f"{c}.{m}" in r for r in rows)]
        out.append(f"**{c}** (window {comp.window[0]:g}-{comp.window[1]:g} s)\n")
        head = ["controller"] + [metric_header(m, c) for m in cols]
        if not cols:  # every run diverged: its status is the only column
            head.append("status")
        body = [
            [r["controller"]]
            + (
                [_cell(comp, r, c, m, value) for m in cols]
                if r["status"] == "ok"
                else [f"diverged: {r['message']}"] + [""] * (len(head) - 2)
            )
            for r in rows
        ]
        out += [md_table(head, body), ""]
    vcols = [
        k
        for k in ("peak_rotor_thrust", "min_rotor_thrust")
        if any(f"vehicle.{k}" in r for r in rows)
    ]
    if vcols:
        out.append("**rotors**\n")
        out.append(
            md_table(
                ["controller"] + [metric_header(k) for k in vcols],
                [[r["controller"]] + [_fmt(r.get(f"vehicle.{k}")) for k in vcols] for r in rows],
            )
        )
        out.append("")
    return "\n".join(out)


def verdicts(comp, value=None) -> dict:
    """Baseline name -> {"better"|"equal"|"worse"|"n/a": [(words, ours, theirs, unit)]}."""
    rows = {r["controller"]: r for r in rows_for(comp.rows, value)}
    ours = rows.get(PROPOSED)
    out: dict = {}
    if ours is None:
        return out
    for name, r in rows.items():
        if name == PROPOSED:
            continue
        groups: dict = {"better": [], "equal": [], "worse": [], "n/a": []}
        for col, words, unit in VERDICT_COLUMNS:
            a, b = as_float(ours.get(col)), as_float(r.get(col))
            groups[verdict(a, b)].append((words, a, b, unit))
        out[name] = groups
    return out


def _verdict_text(name, groups, diverged) -> str:
    if diverged:
        return f"- **{name}** diverged ({diverged}); the proposed controller did not."
    if not any(groups[w] for w in ("better", "equal", "worse")):
        return f"- **{name}**: no metric is comparable."
    parts = []
    for word in ("better", "equal", "worse"):
        items = groups[word]
        if items:
            listed = "; ".join(f"{w} {_fmt(a)} vs {_fmt(b)} {u}" for w, a, b, u in items)
            parts.append(f"*{word}* on {listed}")
    return f"- **{name}**: the proposed controller is " + "; ".join(parts) + "."


def report_text(comp, command, figures) -> str:
    sc = comp.scenario
    lines = [
        f"# Comparison on scenario `{sc.name}`",
        "",
        f"{sc.description}",
        "",
        f"_{provenance_line(comp, command)}._",
        "",
        f"Metrics window: [{comp.window[0]:g}, {comp.window[1]:g}) s;"
        f" every controller on the same compiled RK4 engine (dt = {sc.solver.dt:g} s,"
        f" sgn evaluated {sc.solver.sign_evaluation}), the same plant, reference,"
        f" disturbances and initial state; {describe_mismatch(sc)}"
        + (
            f" (the swept field {comp.sweep[0]} changes it per column)"
            if comp.sweep and comp.sweep[0].startswith(("plant.", "model."))
            else ""
        )
        + ".",
        "",
    ]
    lines += [
        "## Controllers",
        "",
        "`asotbsmc` runs as the paper assumes (A1): it reads the plant's true channel "
        "accelerations, which contain the disturbance. No baseline gets that "
        "information; `asotbsmc_estimated` is the proposed controller with its "
        "acceleration from the robust exact differentiator of the measured rates, "
        "i.e. from the same states the baselines use. Compare the baselines with both.",
        "",
    ]
    body = []
    for name in comp.names:
        ctrl = comp.result(name, _first(comp)).scenario.controller
        what = ABLATIONS[name][1] if name in ABLATIONS else ctrl.title
        body.append([name, what, comp.sources[name]])
    lines += [md_table(["controller", "what", "gains"], body), ""]
    values = comp.sweep[1] if comp.sweep else (None,)
    for v in values:
        head = "" if v is None else f" — {comp.sweep[0]} = {v}"
        lines += [f"## Metrics{head}", "", markdown_tables(comp, v)]
        lines += _ranking_lines(comp, v)
        lines += [
            f"### Where the proposed controller is better, equal, worse{head}",
            "",
            f"Lower is better for every number; *equal* means within a factor "
            f"{EQUAL_RATIO:g}. Numbers: proposed vs the other controller.",
            "",
        ]
        rows = {r["controller"]: r for r in rows_for(comp.rows, v)}
        if PROPOSED not in rows:
            lines += [
                "The proposed controller is not in this comparison, so there are no verdicts.",
                "",
            ]
            continue
        if rows[PROPOSED]["status"] != "ok":
            lines += [
                f"The proposed controller diverged ({rows[PROPOSED]['message']}), so "
                "there are no verdicts.",
                "",
            ]
            continue
        lines += _summary_lines(comp, v)
        for name, groups in verdicts(comp, v).items():
            r = rows[name]
            lines.append(_verdict_text(name, groups, r["message"] if r["status"] != "ok" else ""))
        lines.append("")
    lines += ["## Figures", ""] + [f"![{cap}]({path})" for path, cap in figures] + [""]
    lines += [
        "## Notes",
        "",
        "- Every RK4 step is saved for the comparison, so total variations, the power "
        f"above {HF_CUTOFF_HZ:g} Hz and the sign changes of du/dt (a forward difference "
        "of the saved input, the same estimator for every controller) see the "
        "switching at the step rate.",
        "- Reaching times (tables only) use each controller's own sliding variable "
        "(sigma for the proposed one, s for first-order ones; none for PID and "
        "backstepping): they are different quantities, so no verdict uses them.",
        "- First-order sliding-mode controllers switch in u itself; the proposed one "
        "switches in du/dt, so its u is continuous.",
        "",
    ]
    return "\n".join(lines)


def _summary_lines(comp, value) -> list:
    """Counts of better / equal / worse per other controller, over VERDICT_COLUMNS."""
    ver = verdicts(comp, value)
    if not ver:
        return []
    body = [
        [
            name,
            len(g["better"]),
            len(g["equal"]),
            len(g["worse"]),
            ", ".join(w for w, *_ in g["worse"]) or "-",
        ]
        for name, g in ver.items()
    ]
    head = ["against", "better", "equal", "worse", "proposed is worse on"]
    return [md_table(head, body), ""]


def _first(comp):
    return comp.sweep[1][0] if comp.sweep else None


def _ranking_lines(comp, value) -> list:
    rows = [r for r in rows_for(comp.rows, value)]
    lines = ["### Ranking per metric (best first)", ""]
    for col, words, unit in VERDICT_COLUMNS:
        if not any(col in r for r in rows):
            continue
        order = ranking(rows, col)
        vals = {r["controller"]: r.get(col) for r in rows}
        lines.append(
            f"- {words} ({unit}): " + ", ".join(f"{n} ({_fmt(vals.get(n))})" for n in order)
        )
    lines.append("")
    return lines


def write_comparison(comp, out, *, command="", formats=("png",), log=None, progress=None) -> list:
    """Write every file of ``comp`` into ``out``; returns the paths written. ``progress``
    (`quadsmc.core.progress.Progress`) counts each figure and the report pages."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # report.md, written last, marks the folder complete: a previous comparison's goes
    # first, with its figures (another sweep's), so an interrupted rewrite never looks whole
    for name in ("report.md", "report.html"):
        (out / name).unlink(missing_ok=True)
    shutil.rmtree(out / "figures", ignore_errors=True)
    written = []

    def put(name, text):
        atomic_write_text(out / name, text)
        written.append(out / name)

    line = provenance_line(comp, command)
    put("metrics.csv", csv_text(comp.rows, line))
    put("table.md", f"_{line}._\n\n" + markdown_tables(comp, _first(comp)))
    runs = []
    for (name, v), res in comp.results.items():
        runs.append(
            {
                "controller": name,
                "sweep_value": v,
                "status": res.status,
                "message": res.message,
                "gains_source": comp.sources[name],
                "scenario": res.scenario.to_dict(),
                "wall_time_s": res.provenance.get("wall_time_s"),
            }
        )
    meta = {
        "command": command,
        "scenario": comp.scenario.name,
        "seed": comp.scenario.seed,
        "window": list(comp.window),
        "sweep": list(comp.sweep) if comp.sweep else None,
        "provenance": provenance(comp.scenario),
        "rows": comp.rows,
        "runs": runs,
    }
    put("metrics.json", json.dumps(jsonable(meta), indent=1, default=str))
    figs = []
    prov = provenance(comp.scenario) | {"command": command}

    n_figs = len(CHANNELS) + 2 if comp.sweep is None else 1 + len(comp.sweep[1])
    if progress is not None:
        progress.grow(n_figs + 1)

    def fig(f, stem, caption):
        if progress is not None:
            progress.advance(what=stem)
        for ext in formats:
            p = save_figure(f, out / "figures" / f"{stem}.{ext}", provenance=prov)
            written.append(p)
        figs.append((f"figures/{stem}.{formats[0]}", caption))

    if comp.sweep is None:
        for c in CHANNELS:
            if log:
                log(f"figure: overlay {c}")
            fig(fig_overlay(comp, c), f"overlay_{c}", f"{c}: tracking, error and control")
        fig(fig_control_zoom(comp), "control_zoom", "control signals, zoom (chattering)")
        fig(fig_metric_bars(comp), "metric_bars", "main metrics")
    else:
        fig(fig_sweep(comp), "sweep", f"metrics against {comp.sweep[0]}")
        for v in comp.sweep[1]:
            fig(fig_metric_bars(comp, v), f"metric_bars_{v}", f"main metrics at {v}")
    text = report_text(comp, command, figs)
    from quadsmc.reports.html import write_html_report
    from quadsmc.reports.interactive import comparison_figures

    written.append(
        write_html_report(
            out / "report.html",
            text,
            comparison_figures(comp),
            title=f"quadsmc compare {comp.scenario.name}",
            provenance=prov,
        )
    )
    put("report.md", text)  # last: the folder is complete
    if progress is not None:
        progress.advance(what="report")
    return written
