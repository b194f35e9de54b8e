"""Publication figures: the paper's Figs. 1-8 (Section 5) and the diagnostics it lacks.

Every figure function takes a `quadsmc.sim.result.Result` (or, for the comparison and
step-size figures, several results or a table of numbers) and returns a
`matplotlib.figure.Figure`. Figures are built on ``matplotlib.figure.Figure``
directly: nothing is registered with pyplot, nothing is shown, and no global state changes,
so they are safe in scripts, tests and notebooks alike.

Each figure carries a small provenance footer (scenario, package version, git commit,
acceleration source of eq. (34), run status). A diverged or truncated result gives a figure
of what was computed, with the point of divergence marked; one with fewer than two samples
gives a figure with a note instead of a plot. Non-finite samples are never plotted.

>>> import quadsmc
>>> from quadsmc.reports.figures import PAPER_FIGURES, save_figure
>>> r = quadsmc.simulate(quadsmc.load_scenario("paper"))          # doctest: +SKIP
>>> for key, (fn, stem, caption) in PAPER_FIGURES.items():        # doctest: +SKIP
...     save_figure(fn(r), f"out/{stem}.png")

``PAPER_FIGURES`` maps a key to ``(function, filename stem, caption)``: ``fig1`` ... ``fig8``
reproduce the paper's figures (captions quoted from the paper), the remaining keys are
extra single-result diagnostics.

The figures live in one module per family, all reachable from here (and, for 0.x scripts,
from ``quadsmc.figures``): `quadsmc.reports.figures.paper` (Figs. 1-8),
`quadsmc.reports.figures.extra` (the diagnostics), `quadsmc.reports.figures.multi`
(several results, the step-size study), `quadsmc.reports.figures.registry`
(`PAPER_FIGURES`) and `quadsmc.reports.figures.saving`; their shared look is in
`quadsmc.reports.figures.style`, what they read of a result in
`quadsmc.reports.figures.signals`, and their layout and footer in
`quadsmc.reports.figures.layout` and `quadsmc.reports.figures.footer`.
"""

from __future__ import annotations

from quadsmc.reports.figures.extra import _auto_linthresh as _auto_linthresh
from quadsmc.reports.figures.extra import _per_channel as _per_channel
from quadsmc.reports.figures.extra import (
    fig_lyapunov,
    fig_position,
    fig_rotor_thrusts,
    fig_second_layer,
    fig_sliding_surfaces,
    fig_tracking_errors,
    negative_thrust_fraction,
)
from quadsmc.reports.figures.footer import _commit as _commit
from quadsmc.reports.figures.footer import _footer as _footer
from quadsmc.reports.figures.footer import _prov_value as _prov_value
from quadsmc.reports.figures.footer import _scenario_name as _scenario_name
from quadsmc.reports.figures.footer import _short_commit as _short_commit
from quadsmc.reports.figures.footer import _status as _status
from quadsmc.reports.figures.footer import _version as _version
from quadsmc.reports.figures.footer import acceleration_source
from quadsmc.reports.figures.layout import _finish as _finish
from quadsmc.reports.figures.layout import _missing as _missing
from quadsmc.reports.figures.layout import _new_figure as _new_figure
from quadsmc.reports.figures.layout import _no_data_figure as _no_data_figure
from quadsmc.reports.figures.layout import _note as _note
from quadsmc.reports.figures.layout import _plot as _plot
from quadsmc.reports.figures.layout import _shade as _shade
from quadsmc.reports.figures.multi import fig_errata as fig_errata
from quadsmc.reports.figures.multi import fig_source_comparison, fig_step_study
from quadsmc.reports.figures.paper import _angle_panel as _angle_panel
from quadsmc.reports.figures.paper import (
    fig_altitude,
    fig_angular_rates,
    fig_attitude_torques,
    fig_k_hat_altitude,
    fig_k_hat_attitude,
    fig_pitch_yaw,
    fig_roll,
    fig_thrust,
)
from quadsmc.reports.figures.registry import PAPER_FIGURES
from quadsmc.reports.figures.registry import REQUIRED_SIGNALS as REQUIRED_SIGNALS
from quadsmc.reports.figures.registry import available_figures as available_figures
from quadsmc.reports.figures.saving import _FORMATS as _FORMATS
from quadsmc.reports.figures.saving import _figure_provenance as _figure_provenance
from quadsmc.reports.figures.saving import save_figure, save_paper_figures
from quadsmc.reports.figures.signals import _enough as _enough
from quadsmc.reports.figures.signals import _error as _error
from quadsmc.reports.figures.signals import _finite as _finite
from quadsmc.reports.figures.signals import _has as _has
from quadsmc.reports.figures.signals import _sig as _sig
from quadsmc.reports.figures.signals import _time as _time
from quadsmc.reports.figures.signals import _time_limits as _time_limits
from quadsmc.reports.figures.signals import disturbance_intervals
from quadsmc.reports.figures.style import _ACC_UNIT as _ACC_UNIT
from quadsmc.reports.figures.style import _CYCLE as _CYCLE
from quadsmc.reports.figures.style import _FONT as _FONT
from quadsmc.reports.figures.style import _INDEX as _INDEX
from quadsmc.reports.figures.style import _JERK_UNIT as _JERK_UNIT
from quadsmc.reports.figures.style import _LEGEND as _LEGEND
from quadsmc.reports.figures.style import _LW as _LW
from quadsmc.reports.figures.style import _POS_UNIT as _POS_UNIT
from quadsmc.reports.figures.style import _RATE_UNIT as _RATE_UNIT
from quadsmc.reports.figures.style import _REF_STYLE as _REF_STYLE
from quadsmc.reports.figures.style import _SYMBOL as _SYMBOL
from quadsmc.reports.figures.style import _TIME_LABEL as _TIME_LABEL
from quadsmc.reports.figures.style import CHANNEL_COLORS
from quadsmc.reports.figures.style import DESIRED_COLOR as DESIRED_COLOR
from quadsmc.reports.figures.style import DIST_COLOR as DIST_COLOR
from quadsmc.reports.figures.style import DIST_LINE_COLOR as DIST_LINE_COLOR
from quadsmc.reports.figures.style import DIVERGED_COLOR as DIVERGED_COLOR
from quadsmc.reports.figures.style import ERROR_COLOR as ERROR_COLOR
from quadsmc.reports.figures.style import HOVER_COLOR as HOVER_COLOR
from quadsmc.reports.figures.style import REF_COLOR as REF_COLOR
from quadsmc.reports.figures.style import ROTOR_COLORS as ROTOR_COLORS
from quadsmc.reports.figures.style import SOURCE_COLORS as SOURCE_COLORS

__all__ = [
    "CHANNEL_COLORS",
    "PAPER_FIGURES",
    "acceleration_source",
    "disturbance_intervals",
    "fig_altitude",
    "fig_angular_rates",
    "fig_attitude_torques",
    "fig_k_hat_altitude",
    "fig_k_hat_attitude",
    "fig_lyapunov",
    "fig_pitch_yaw",
    "fig_roll",
    "fig_position",
    "fig_rotor_thrusts",
    "fig_second_layer",
    "fig_sliding_surfaces",
    "fig_source_comparison",
    "fig_step_study",
    "fig_thrust",
    "fig_tracking_errors",
    "negative_thrust_fraction",
    "save_figure",
    "save_paper_figures",
]
