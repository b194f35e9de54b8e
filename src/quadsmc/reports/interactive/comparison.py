"""The interactive figures of a `quadsmc.studies.comparison.Comparison`: every
controller's tracking, error and input per channel, or each metric against the swept
value."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from quadsmc.reports.interactive.channels import INPUT_OF, UNITS, _channels, channel_figure
from quadsmc.vehicle.paper_model import CHANNELS

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from quadsmc.studies.comparison import Comparison


def comparison_figures(comp: Comparison) -> list[tuple[str, go.Figure]]:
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
    track: dict[str, list] = {
        c: [(n, r.t, r[c], {}) for n, r in runs if c in r.signals] for c in chans
    }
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
    err: dict[str, list] = {
        c: [(n, r.t, r[c] - r[f"ref_{c}"], {}) for n, r in runs if f"ref_{c}" in r.signals]
        for c in chans
    }
    inp: dict[str, list] = {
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
