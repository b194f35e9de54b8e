"""The interactive figures of a Monte Carlo study: each metric's histogram per controller
and each metric against each varied field."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd
    import plotly.graph_objects as go


def study_figures(
    df: pd.DataFrame, metrics: Sequence[str], fields: Sequence[str]
) -> list[tuple[str, go.Figure]]:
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
    # plotly is heavy and needed only when a figure is built, not on import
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
