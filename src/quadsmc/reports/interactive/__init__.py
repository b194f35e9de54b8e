"""Interactive Plotly figures for ``report.html`` (see `quadsmc.reports.html`).

One builder, `channel_figure`, makes every time-series plot: a row per channel sharing
the time axis, a legend whose entries toggle a trace (or a controller) in every row, and
buttons that show one channel full-height or all of them. Traces are thinned to at most
`MAX_POINTS` samples (every k-th saved sample) so a report stays a few megabytes;
the PNG figures keep every sample.

The builder and the channel rows are in `quadsmc.reports.interactive.channels`; the
figures of one run, of a comparison and of a Monte Carlo study in
`quadsmc.reports.interactive.result`, `quadsmc.reports.interactive.comparison` and
`quadsmc.reports.interactive.study`, all reachable from here.

>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 11)
>>> fig = channel_figure("demo", {"roll": [("actual", t, np.sin(t), {})]}, {"roll": "rad"})
>>> len(fig.data), fig.data[0].name
(1, 'actual')
"""

from __future__ import annotations

from quadsmc.reports.interactive.channels import INPUT_OF as INPUT_OF
from quadsmc.reports.interactive.channels import MAX_POINTS, channel_figure
from quadsmc.reports.interactive.channels import UNITS as UNITS
from quadsmc.reports.interactive.channels import _axis as _axis
from quadsmc.reports.interactive.channels import _channel_buttons as _channel_buttons
from quadsmc.reports.interactive.channels import _channels as _channels
from quadsmc.reports.interactive.channels import _thin as _thin
from quadsmc.reports.interactive.comparison import _sweep_figures as _sweep_figures
from quadsmc.reports.interactive.comparison import comparison_figures
from quadsmc.reports.interactive.result import _DASH as _DASH
from quadsmc.reports.interactive.result import _tracking_panels as _tracking_panels
from quadsmc.reports.interactive.result import result_figures, tracking_figure
from quadsmc.reports.interactive.study import study_figures

__all__ = [
    "MAX_POINTS",
    "channel_figure",
    "comparison_figures",
    "result_figures",
    "study_figures",
    "tracking_figure",
]
