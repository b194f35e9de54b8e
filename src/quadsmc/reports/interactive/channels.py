"""The one builder of every interactive time-series plot, `channel_figure`: a row per
channel sharing the time axis, legend entries that toggle a trace in every row, buttons
that show one channel full-height, traces thinned to `MAX_POINTS` samples; and the rows a
result has, with their units and generalised inputs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from quadsmc.vehicle.paper_model import CHANNEL_UNITS, CHANNELS, INPUT_NAMES, INPUT_UNITS

if TYPE_CHECKING:
    import plotly.graph_objects as go

#: Most samples a trace keeps in the page.
MAX_POINTS = 4000

#: Each channel's unit (declared once, `quadsmc.vehicle.paper_model.CHANNEL_UNITS`).
UNITS = dict(CHANNEL_UNITS)
#: Each controlled channel's generalised input and its unit.
INPUT_OF = {c: (name, INPUT_UNITS[name]) for c, name in zip(CHANNELS, INPUT_NAMES)}


def _thin(t, y):
    stride = max(1, int(np.ceil(t.size / MAX_POINTS)))
    # float32 halves the embedded data; hover values keep 7 significant digits.
    return (np.asarray(t[::stride], dtype=np.float32), np.asarray(y[::stride], dtype=np.float32))


def _axis(kind, row):
    return f"{kind}axis{row if row > 1 else ''}"


def channel_figure(
    title: str,
    panels: Mapping[str, Sequence[tuple[str, ArrayLike, ArrayLike, dict]]],
    units: Mapping[str, str],
    *,
    xlabel: str = "time (s)",
    height_per_row: int = 170,
) -> go.Figure:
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
    # plotly is heavy and needed only when a figure is built, not on import
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    rows = [r for r, traces in panels.items() if traces]
    fig = make_subplots(rows=max(1, len(rows)), cols=1, shared_xaxes=True, vertical_spacing=0.03)
    seen, trace_rows = set(), []
    colors: dict[str, str] = {}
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
    everything: dict = {}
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
        lay: dict = {}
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
