"""The Monte Carlo study's report: the distribution of each metric, the runs that failed,
what drives the spread, and the worst runs rerun at full rate (`report`).

Reads a store written by `quadsmc.studies.montecarlo.run_study`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from quadsmc.metrics.units import metric_header, metric_unit, value_words
from quadsmc.reports.md_format import md_table
from quadsmc.studies.montecarlo import FAILURE, load_study, regenerate


def _unit(metric: str) -> str:
    """The unit of a study column, or "-" for one the metrics declare none for."""
    try:
        return metric_unit(metric)
    except KeyError:
        return "-"


def _quantiles(ok, metric: str) -> str:
    """Median (5-95 % quantiles) of ``metric`` over the runs ``ok``; the runs whose value
    is a statement (a settling time that never left the band, a reaching time not
    reached: `quadsmc.metrics.units.value_words`) are counted in words, not taken as
    numbers."""
    if metric not in ok:
        return "n/a"
    col = ok[metric]
    if metric.endswith(".reaching_time") and len(col) and col.isna().all():
        # the study keeps no trajectory to tell a controller without a sliding variable
        # from one whose sliding variable never came back
        return "none (no sliding variable, or not reached in any run)"
    said: dict[str, int] = {}
    amounts = []
    for x in col:
        words = value_words(metric, x)
        if words:
            said[words] = said.get(words, 0) + 1
        elif x is not None and np.isfinite(float(x)):
            amounts.append(float(x))
    text = (
        "n/a"
        if not amounts
        else f"{np.median(amounts):.3g} ({np.quantile(amounts, 0.05):.3g}-"
        f"{np.quantile(amounts, 0.95):.3g})"
    )
    if said:
        text += "; " + ", ".join(f"{n} runs {w}" for w, n in said.items())
    return text


def report(out, metrics=("altitude.rmse", "roll.rmse", "altitude.control_tv")) -> str:
    """``report.md`` of a study: success rate, metric quantiles, rank correlations of each
    metric with each varied field, the worst runs; and ``figures/histograms.png``.

    The worst run of each controller (by the first metric) is re-simulated and plotted
    (``figures/worst_runs.png``), and ``report.html`` is written beside ``report.md``.

    Parameters
    ----------
    out : str or Path
        The study's folder (`run_study`); the report is written into it.
    metrics : sequence of str
        Columns of `load_study` to summarise (``"<channel>.<metric>"``); the first ranks
        the worst runs.

    Returns
    -------
    str
        The text of ``report.md``.

    Examples
    --------
    >>> import tempfile, quadsmc
    >>> from quadsmc.studies.montecarlo import Study, parse_vary, run_study
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> study = Study(s, (parse_vary("plant.mass=±10%"),), runs=4, controllers=("pid",),
    ...               seed=1, chunk=4)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> out = tmp.name
    >>> run_study(study, out, progress=False)
    {'chunks_run': 1, 'chunks_total': 1}
    >>> from quadsmc.reports.montecarlo import report
    >>> text = report(out, metrics=("altitude.rmse",))
    >>> text.splitlines()[0]
    '# Monte Carlo study of `paper`'
    >>> "| pid | 4 | 100.0 % |" in text
    True
    >>> import pathlib
    >>> sorted(p.name for p in pathlib.Path(out).glob("*.*"))
    ['report.html', 'report.md', 'study.json']
    >>> tmp.cleanup()
    """
    from scipy.stats import spearmanr

    from quadsmc.reports.figures import save_figure
    from quadsmc.reports.figures.footer import _footer
    from quadsmc.sim.result import atomic_write_text

    out = Path(out)
    df = load_study(out)
    meta = json.loads((out / "study.json").read_text())
    cfg = meta["config"]
    fields = [c for c in df.columns if c.startswith("vary.")]
    from quadsmc.scenario.model import Scenario, describe_mismatch

    plant_fields = [v["field"] for v in cfg["vary"] if v["field"].startswith("plant.")]
    nominal = describe_mismatch(Scenario.from_dict(cfg["scenario"]))
    lines = [
        f"# Monte Carlo study of `{cfg['scenario']['name']}`",
        "",
        f"{cfg['runs']} runs per controller, seed {cfg['seed']}; varied: "
        + ", ".join(_described(v) for v in cfg["vary"])
        + f". Metrics over {_window_text(cfg)}. Failure: {FAILURE}. Nominally {nominal}"
        + (
            "; each run's vehicle differs from it by its sampled "
            + ", ".join(f"`{f}`" for f in plant_fields)
            + " (the design model stays nominal)"
            if plant_fields
            else ""
        )
        + ".",
        "",
    ]
    body = []
    for c, g in df.groupby("controller", sort=False):
        ok = g[g["status"] == "ok"]
        body.append(
            [c, len(g), f"{100 * len(ok) / len(g):.1f} %"] + [_quantiles(ok, m) for m in metrics]
        )
    lines += [
        md_table(
            ["controller", "runs", "success rate"]
            + [f"{m} ({_unit(m)}): median (5-95 %)" for m in metrics],
            body,
        ),
        "",
        "## Sensitivity (Spearman rank correlation of metric with varied field)",
        "",
    ]
    body = []
    for c, g in df.groupby("controller", sort=False):
        ok = g[g["status"] == "ok"]
        for m in metrics:
            if m not in ok or len(ok) < 3:
                continue
            rho = [spearmanr(ok[f], ok[m]).statistic for f in fields]
            body.append([c, m] + [f"{r:+.2f}" for r in rho])
    lines.append(md_table(["controller", "metric"] + [f[5:] for f in fields], body))
    lines += [
        "",
        "## Worst runs (regenerate with `quadsmc.studies.montecarlo.regenerate(DIR, "
        "controller, run)`)",
        "",
    ]
    for c, g in df.groupby("controller", sort=False):
        ok = g[g["status"] == "ok"]
        if metrics[0] in ok and len(ok):
            worst = ok.sort_values(metrics[0], ascending=False).head(3)
            for _, r in worst.iterrows():
                vals = ", ".join(f"{f[5:]} = {r[f]:.4g}" for f in fields)
                lines.append(
                    f"- {c} run {int(r['run'])}: {metrics[0]} = {r[metrics[0]]:.3g} ({vals})"
                )
        for _, r in g[g["status"] != "ok"].head(3).iterrows():
            lines.append(f"- {c} run {int(r['run'])} failed: {r['message']}")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 2.6 * len(metrics)), layout="constrained")
    axes = fig.subplots(len(metrics), 1, squeeze=False)[:, 0]
    for ax, m in zip(axes, metrics):
        for c, g in df.groupby("controller", sort=False):
            v = g.loc[g["status"] == "ok", m].dropna() if m in g else []
            if len(v):
                ax.hist(v, bins=30, alpha=0.6, label=c)
        ax.set_xlabel(metric_header(m))
        ax.set_ylabel("runs")
        # plain tick values: an offset ("1e-6+1.425e-2") hides what the runs measured
        ax.ticklabel_format(axis="x", useOffset=False)
        if ax.get_legend_handles_labels()[0]:  # a column with no number has no histogram
            ax.legend(fontsize=7)
    axes[0].set_title(f"Monte Carlo: {cfg['scenario']['name']}, {cfg['runs']} runs")
    _footer(
        fig,
        scenario=cfg["scenario"]["name"],
        extra=f"seed {cfg['seed']}, {cfg['runs']} runs per controller",
    )
    save_figure(fig, out / "figures" / "histograms.png", provenance=meta.get("provenance"))
    lines += ["", "![histograms](figures/histograms.png)", ""]
    worst = _worst_runs_figure(out, df, metrics[0])
    if worst:
        lines += [
            "The worst run of each controller (by " + metrics[0] + "), re-simulated "
            "from the study seed:",
            "",
            f"![worst runs]({worst})",
            "",
        ]
    text = "\n".join(lines) + "\n"
    atomic_write_text(out / "report.md", text)
    from quadsmc.reports.html import write_html_report
    from quadsmc.reports.interactive import study_figures

    write_html_report(
        out / "report.html",
        text,
        study_figures(df, metrics, fields),
        title=f"quadsmc Monte Carlo {cfg['scenario']['name']}",
        provenance=meta.get("provenance"),
    )
    return text


def _worst_runs_figure(out, df, metric):
    """Re-simulate each controller's worst run (trajectories are not stored) and plot its
    altitude and roll tracking errors; returns the figure's relative path or None."""
    from matplotlib.figure import Figure

    from quadsmc.reports.figures import save_figure
    from quadsmc.reports.figures.footer import _footer
    from quadsmc.sim.engine import simulate

    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    drawn = False
    for c, g in df.groupby("controller", sort=False):
        ok = g[g["status"] == "ok"]
        if metric not in ok or not len(ok):
            continue
        i = int(ok.sort_values(metric, ascending=False).iloc[0]["run"])
        r = simulate(regenerate(out, c, i))
        for ax, ch in zip(axes, ("altitude", "roll")):
            ax.plot(r.t, r[ch] - r[f"ref_{ch}"], lw=1.0, label=f"{c} run {i}")
        drawn = True
    if not drawn:
        return None
    axes[0].set_ylabel("altitude error (m)")
    axes[1].set_ylabel("roll error (rad)")
    axes[1].set_xlabel("time t (s)")
    axes[0].legend(fontsize=7)
    axes[0].set_title(f"Worst runs by {metric_header(metric)}")
    _footer(fig, r)
    save_figure(fig, Path(out) / "figures" / "worst_runs.png", provenance=r.provenance)
    return "figures/worst_runs.png"


__all__ = ["report"]


def _described(vary: dict) -> str:
    """One varied field in words: ``plant.mass`` within ±20 % of its value, uniform on
    [a, b], or normal with mean and standard deviation."""
    f, a, b = f"`{vary['field']}`", vary["a"], vary["b"]
    if vary["kind"] == "relative":
        return f"{f} uniform within ±{100 * a:g} % of its scenario value"
    if vary["kind"] == "normal":
        return f"{f} normal (mean {a:g}, standard deviation {b:g})"
    return f"{f} uniform on [{a:g}, {b:g}]"


def _window_text(cfg: dict) -> str:
    """The window the study's metrics are taken over, in words."""
    w = cfg.get("window") or cfg["scenario"].get("report", {}).get("metrics_window")
    if w:
        return f"[{w[0]:g}, {w[1]:g}] s"
    solver = cfg["scenario"].get("solver", {})
    return f"the whole run (to {solver.get('t_final', float('nan')):g} s)"
