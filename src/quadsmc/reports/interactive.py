"""Interactive Plotly figures for ``report.html`` (see `quadsmc.reports.html`).

One builder, `channel_figure`, makes every time-series plot: a row per channel sharing
the time axis, a legend whose entries toggle a trace (or a controller) in every row, and
buttons that show one channel full-height or all of them. Traces are thinned to at most
`MAX_POINTS` samples (every k-th saved sample) so a report stays a few megabytes;
the PNG figures keep every sample.

>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 11)
>>> fig = channel_figure("demo", {"roll": [("actual", t, np.sin(t), {})]}, {"roll": "rad"})
>>> len(fig.data), fig.data[0].name
(1, 'actual')
"""

from __future__ import annotations

import numpy as np

from quadsmc.vehicle.paper_model import CHANNELS

__all__ = [
    "MAX_POINTS",
    "channel_figure",
    "comparison_figures",
    "result_figures",
    "study_figures",
    "tracking_figure",
]

#: Most samples a trace keeps in the page.
MAX_POINTS = 4000

UNITS = {"roll": "rad", "pitch": "rad", "yaw": "rad", "altitude": "m", "x": "m", "y": "m"}
INPUT_OF = {
    "roll": ("roll_torque", "N m"),
    "pitch": ("pitch_torque", "N m"),
    "yaw": ("yaw_torque", "N m"),
    "altitude": ("thrust", "N"),
}
_DASH = {"line": {"dash": "dash"}}


def _thin(t, y):
    stride = max(1, int(np.ceil(t.size / MAX_POINTS)))
    # float32 halves the embedded data; hover values keep 7 significant digits.
    return (np.asarray(t[::stride], dtype=np.float32), np.asarray(y[::stride], dtype=np.float32))


def _axis(kind, row):
    return f"{kind}axis{row if row > 1 else ''}"


def channel_figure(title, panels, units, *, xlabel="time (s)", height_per_row=170):
    """A figure with a row per channel and channel buttons.

    Parameters
    ----------
    title : str
        Figure title.
    panels : dict of str -> list of (str, ndarray, ndarray, dict)
        For each row (channel name), its traces: legend name, x, y and extra
        ``plotly.graph_objects.Scatter`` properties. Traces sharing a legend name share a
        legend entry, which toggles them in every row.
    units : dict of str -> str
        Unit of each row, shown on its y axis.
    xlabel : str
        Label of the shared x axis.
    height_per_row : int
        Figure height per row, px.

    Returns
    -------
    plotly.graph_objects.Figure

    Examples
    --------
    >>> import numpy as np
    >>> from quadsmc.reports.interactive import channel_figure
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> fig = channel_figure("demo", {"roll": [("actual", t, 0.1 * t, {})],
    ...                               "altitude": [("actual", t, 2.0 * t, {})]},
    ...                      {"roll": "rad", "altitude": "m"}, height_per_row=200)
    >>> fig.layout.height, fig.layout.yaxis.title.text, fig.layout.yaxis2.title.text
    (520, 'roll (rad)', 'altitude (m)')
    >>> [b.label for b in fig.layout.updatemenus[0].buttons]
    ['all', 'roll', 'altitude']
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    rows = [r for r, traces in panels.items() if traces]
    fig = make_subplots(rows=max(1, len(rows)), cols=1, shared_xaxes=True, vertical_spacing=0.03)
    seen, trace_rows, colors = set(), [], {}
    palette = (
        "#1f77b4",
        "#d62728",
        "#2ca02c",
        "#ff7f0e",
        "#9467bd",
        "#8c564b",
        "#e377c2",
        "#7f7f7f",
        "#bcbd22",
        "#17becf",
        "#393b79",
        "#637939",
    )
    for i, r in enumerate(rows, start=1):
        for name, x, y, props in panels[r]:
            x, y = _thin(np.asarray(x), np.asarray(y))
            color = colors.setdefault(name, palette[len(colors) % len(palette)])
            line = {"color": color, "width": 1.3} | props.get("line", {})
            extra = {"mode": "lines"} | {k: v for k, v in props.items() if k != "line"}
            fig.add_trace(
                go.Scatter(
                    x=x,
                    y=y,
                    name=name,
                    legendgroup=name,
                    showlegend=name not in seen,
                    line=line,
                    **extra,
                ),
                row=i,
                col=1,
            )
            seen.add(name)
            trace_rows.append(i)
        fig.update_yaxes(title_text=f"{r} ({units.get(r, '')})".replace(" ()", ""), row=i, col=1)
    n = len(rows)
    fig.update_xaxes(title_text=xlabel, row=n, col=1)
    fig.update_layout(
        title=title,
        height=120 + height_per_row * max(1, n),
        hovermode="x unified",
        template="plotly_white",
        margin={"l": 70, "r": 20, "t": 90, "b": 50},
        legend={"orientation": "h", "y": 1.0, "yanchor": "bottom", "x": 0},
    )
    if n > 1:
        fig.update_layout(
            updatemenus=[
                {
                    "type": "buttons",
                    "direction": "right",
                    "x": 1.0,
                    "xanchor": "right",
                    "y": 1.0,
                    "yanchor": "bottom",
                    "pad": {"b": 28},
                    "buttons": _channel_buttons(fig, rows, trace_rows),
                }
            ]
        )
    return fig


def _channel_buttons(fig, rows, trace_rows):
    n = len(rows)
    domains = {k: list(fig.layout[_axis("y", k)].domain) for k in range(1, n + 1)}
    everything = {}
    for k in range(1, n + 1):
        everything |= {
            f"{_axis('y', k)}.domain": domains[k],
            f"{_axis('y', k)}.visible": True,
            f"{_axis('x', k)}.visible": True,
            f"{_axis('x', k)}.showticklabels": k == n,
        }
    buttons = [
        {
            "label": "all",
            "method": "update",
            "args": [{"visible": [True] * len(trace_rows)}, everything],
        }
    ]
    for i, r in enumerate(rows, start=1):
        lay = {}
        for k in range(1, n + 1):
            lay |= {
                f"{_axis('y', k)}.domain": [0.0, 1.0] if k == i else domains[k],
                f"{_axis('y', k)}.visible": k == i,
                f"{_axis('x', k)}.visible": k == i,
                f"{_axis('x', k)}.showticklabels": k == i,
            }
        buttons.append(
            {
                "label": r,
                "method": "update",
                "args": [{"visible": [tr == i for tr in trace_rows]}, lay],
            }
        )
    return buttons


def _channels(result):
    extra = [c for c in ("x", "y") if f"ref_{c}" in result.signals]
    return [c for c in CHANNELS if c in result.signals] + extra


def result_figures(result, label=""):
    """Captioned interactive figures of one run: tracking, errors, inputs, the controller's
    sliding variables and adaptive gains, V2 and the rotor thrusts (what the run has).

    Parameters
    ----------
    result : Result
        A finished run.
    label : str
        Prefix of each caption.

    Returns
    -------
    list of (str, plotly.graph_objects.Figure)

    Examples
    --------
    >>> import quadsmc
    >>> from quadsmc.reports.interactive import result_figures
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))
    >>> figs = result_figures(r, label="paper")
    >>> [caption for caption, _ in figs][:3]
    ['paper: tracking', 'paper: tracking error (actual - reference)', 'paper: generalised inputs']
    >>> len(figs), len(figs[0][1].data)          # actual and reference on four channels
    (6, 8)
    """
    t, sig = result.t, result.signals
    chans = _channels(result)
    pre = f"{label}: " if label else ""
    out = []

    def add(caption, panels, units):
        if any(panels.values()):
            out.append((pre + caption, channel_figure(pre + caption, panels, units)))

    add("tracking", _tracking_panels(result), UNITS)
    add(
        "tracking error (actual - reference)",
        {c: [("error", t, sig[c] - sig[f"ref_{c}"], {})] for c in chans if f"ref_{c}" in sig},
        UNITS,
    )
    add(
        "generalised inputs",
        {c: [("input", t, sig[INPUT_OF[c][0]], {})] for c in CHANNELS if INPUT_OF[c][0] in sig},
        {c: INPUT_OF[c][1] for c in CHANNELS},
    )
    sliding = {
        c: [(n, t, sig[f"{n}_{c}"], {}) for n in ("s", "sigma") if f"{n}_{c}" in sig]
        or ([("sliding", t, sig[f"sliding_{c}"], {})] if f"sliding_{c}" in sig else [])
        for c in CHANNELS
    }
    add("sliding variables s and sigma", sliding, {})
    add(
        "adaptive gains k_hat",
        {c: [("k_hat", t, sig[f"k_hat_{c}"], {})] for c in CHANNELS if f"k_hat_{c}" in sig},
        {},
    )
    add(
        "Lyapunov function and rotor thrusts",
        {
            "V2": [("V2", t, sig["V2"], {})] if "V2" in sig else [],
            "rotor thrust": [
                (f"rotor {i}", t, sig[f"thrust_{i}"], {})
                for i in range(1, 5)
                if f"thrust_{i}" in sig
            ],
        },
        {"rotor thrust": "N"},
    )
    return out


def _tracking_panels(result):
    t, sig = result.t, result.signals
    return {
        c: [("actual", t, sig[c], {})]
        + ([("reference", t, sig[f"ref_{c}"], _DASH)] if f"ref_{c}" in sig else [])
        for c in _channels(result)
    }


def tracking_figure(result, label=""):
    """The first of `result_figures` alone: ``(caption, figure)`` of each channel against
    its reference (the report's acceleration-source variants show only this).

    Parameters
    ----------
    result : Result
        A finished run.
    label : str
        Prefix of the caption.

    Returns
    -------
    (str, plotly.graph_objects.Figure)
    """
    caption = f"{label}: tracking" if label else "tracking"
    return caption, channel_figure(caption, _tracking_panels(result), UNITS)


def comparison_figures(comp):
    """Interactive figures of a `quadsmc.studies.comparison.Comparison`: every controller's
    tracking, error and input per channel (one legend entry per controller, toggling it in
    every row), or each metric against the swept value.

    Parameters
    ----------
    comp : Comparison
        A finished comparison.

    Returns
    -------
    list of (str, plotly.graph_objects.Figure)

    Examples
    --------
    >>> import quadsmc
    >>> from quadsmc.studies.comparison import compare
    >>> from quadsmc.reports.interactive import comparison_figures
    >>> comp = compare(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]),
    ...                ["asotbsmc", "pid"])
    >>> figs = comparison_figures(comp)
    >>> [caption for caption, _ in figs]
    ['paper: tracking', 'paper: tracking error', 'paper: generalised inputs']
    >>> [trace.name for trace in figs[0][1].data][:3]
    ['asotbsmc', 'pid', 'reference']
    """
    if comp.sweep is not None:
        return _sweep_figures(comp)
    runs = [(name, r) for (name, _), r in comp.results.items() if r.t.size]
    if not runs:
        return []
    first = runs[0][1]
    chans = _channels(first)
    track = {c: [(n, r.t, r[c], {}) for n, r in runs if c in r.signals] for c in chans}
    for c in chans:
        if f"ref_{c}" in first.signals:
            track[c].append(
                (
                    "reference",
                    first.t,
                    first[f"ref_{c}"],
                    {"line": {"dash": "dash", "color": "#000000"}},
                )
            )
    err = {
        c: [(n, r.t, r[c] - r[f"ref_{c}"], {}) for n, r in runs if f"ref_{c}" in r.signals]
        for c in chans
    }
    inp = {
        c: [(n, r.t, r[INPUT_OF[c][0]], {}) for n, r in runs if INPUT_OF[c][0] in r.signals]
        for c in CHANNELS
    }
    name = comp.scenario.name
    return [
        (f"{name}: tracking", channel_figure(f"{name}: tracking", track, UNITS)),
        (f"{name}: tracking error", channel_figure(f"{name}: tracking error", err, UNITS)),
        (
            f"{name}: generalised inputs",
            channel_figure(
                f"{name}: generalised inputs", inp, {c: INPUT_OF[c][1] for c in CHANNELS}
            ),
        ),
    ]


def _sweep_figures(comp, metric="rmse"):
    field, values = comp.sweep
    out = []
    panels = {}
    for c in CHANNELS:
        key = f"{c}.{metric}"
        traces = []
        for n in comp.names:
            rows = [r for r in comp.rows if r.get("controller") == n and key in r]
            if rows:
                traces.append(
                    (
                        n,
                        np.array([float(r["sweep_value"]) for r in rows]),
                        np.array([float(r[key]) for r in rows]),
                        {"mode": "lines+markers"},
                    )
                )
        panels[c] = traces
    title = f"{comp.scenario.name}: {metric} against {field}"
    out.append((title, channel_figure(title, panels, UNITS, xlabel=field)))
    return out


def study_figures(df, metrics, fields):
    """Interactive figures of a Monte Carlo study: each metric's histogram per controller,
    and each metric against each varied field (hover shows the run index).

    Parameters
    ----------
    df : pandas.DataFrame
        The study's runs (`quadsmc.studies.montecarlo.load_study`).
    metrics : sequence of str
        Metric columns, e.g. ``altitude.rmse``.
    fields : sequence of str
        Varied-field columns (``vary.*``).

    Returns
    -------
    list of (str, plotly.graph_objects.Figure)
        The histograms, then one scatter figure per field; empty without a finished run.

    Examples
    --------
    >>> import pandas as pd
    >>> from quadsmc.reports.interactive import study_figures
    >>> df = pd.DataFrame({"controller": ["pid"] * 3, "run": [0, 1, 2], "status": ["ok"] * 3,
    ...                    "vary.plant.mass": [0.6, 0.65, 0.7],
    ...                    "altitude.rmse": [0.01, 0.02, 0.04]})
    >>> figs = study_figures(df, ["altitude.rmse"], ["vary.plant.mass"])
    >>> [caption for caption, _ in figs]
    ['metric distributions', 'metrics against plant.mass']
    >>> figs[0][1].data[0].type, figs[1][1].data[0].mode, len(figs[1][1].data[0].x)
    ('histogram', 'markers', 3)
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    ok = df[df["status"] == "ok"]
    metrics = [m for m in metrics if m in ok]
    if not metrics or ok.empty:
        return []
    hist = make_subplots(rows=len(metrics), cols=1)
    for i, m in enumerate(metrics, start=1):
        for _j, (c, g) in enumerate(ok.groupby("controller", sort=False)):
            hist.add_trace(
                go.Histogram(
                    x=g[m], name=c, legendgroup=c, showlegend=i == 1, opacity=0.6, nbinsx=30
                ),
                row=i,
                col=1,
            )
        hist.update_xaxes(title_text=m, row=i, col=1)
        hist.update_yaxes(title_text="runs", row=i, col=1)
    hist.update_layout(
        barmode="overlay",
        height=140 + 220 * len(metrics),
        template="plotly_white",
        title="metric distributions",
    )
    out = [("metric distributions", hist)]
    for f in fields:
        sc = make_subplots(rows=len(metrics), cols=1, shared_xaxes=True)
        for i, m in enumerate(metrics, start=1):
            for c, g in ok.groupby("controller", sort=False):
                sc.add_trace(
                    go.Scatter(
                        x=g[f],
                        y=g[m],
                        mode="markers",
                        name=c,
                        legendgroup=c,
                        showlegend=i == 1,
                        customdata=g["run"],
                        marker={"size": 7},
                        hovertemplate=f"run %{{customdata}}<br>{f[5:]} = %{{x:.4g}}<br>"
                        f"{m} = %{{y:.4g}}<extra>{c}</extra>",
                    ),
                    row=i,
                    col=1,
                )
            sc.update_yaxes(title_text=m, row=i, col=1)
        sc.update_xaxes(title_text=f[5:], row=len(metrics), col=1)
        sc.update_layout(
            height=140 + 220 * len(metrics),
            template="plotly_white",
            title=f"metrics against {f[5:]}",
        )
        out.append((f"metrics against {f[5:]}", sc))
    return out
