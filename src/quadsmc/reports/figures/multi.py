"""Figures of several results or of a table of numbers: the tracking errors of runs that
differ in their acceleration source (or printed form), and a step-size study's log-log
convergence curve."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, cast

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from quadsmc.reports.figures.footer import _footer, _scenario_name, _status, acceleration_source
from quadsmc.reports.figures.layout import _new_figure, _note, _plot, _shade
from quadsmc.reports.figures.signals import (
    _enough,
    _error,
    _time,
    _time_limits,
    disturbance_intervals,
)
from quadsmc.reports.figures.style import (
    _CYCLE,
    _FONT,
    _INDEX,
    _LEGEND,
    _POS_UNIT,
    _TIME_LABEL,
    SOURCE_COLORS,
)

if TYPE_CHECKING:
    from quadsmc.scenario.model import Scenario
    from quadsmc.sim.result import Result


def fig_source_comparison(
    results: Mapping[str, Result],
    *,
    channels: Sequence[str] = ("altitude", "roll"),
    absolute: bool = True,
    shade: bool = True,
    title: str = "Acceleration source comparison: tracking errors",
) -> Figure:
    """Tracking errors of several runs that differ in the acceleration source of eq. (34)
    (erratum E8), or in anything else: ``results`` maps a name (measured, nominal,
    estimated, ...) to a Result. With ``absolute`` (default) |e| is drawn on a log scale,
    since the runs differ by orders of magnitude; otherwise e on a linear scale."""
    results = OrderedDict(results)
    first = next(iter(results.values()), None)
    fig, axes = _new_figure(len(channels), 1, figsize=(7.0, 2.6 * len(channels) + 0.6))
    any_data = False
    for ax, c in zip(axes, channels):
        i = _INDEX.get(c, "")
        if absolute:
            ax.set_yscale("log")
        for k, (name, res) in enumerate(results.items()):
            color = SOURCE_COLORS.get(name, _CYCLE[k % len(_CYCLE)])
            label = str(name)
            if _status(res) != "ok":
                tt = _time(res)
                tt = tt[np.isfinite(tt)]
                label += f" (diverged at {tt[-1]:.2f} s)" if tt.size else " (diverged)"
            if not _enough(res):
                ax.plot([], [], color=color, label=label + " — no data")
                continue
            e = _error(res, c)
            if e is not None and absolute:
                e = np.abs(e)
            # Later lines thinner and on top, so coinciding curves all stay visible.
            lw = max(2.2 - 0.6 * k, 0.8)
            if _plot(
                ax,
                _time(res),
                e,
                positive=absolute,
                color=color,
                lw=lw,
                alpha=0.9,
                zorder=2 + k,
                label=label,
            ):
                any_data = True
            else:
                ax.plot([], [], color=color, label=label + " — no data")
        unit = _POS_UNIT.get(c, "")
        ax.set_ylabel((f"$|e_{i}|$" if absolute else f"$e_{i}$") + f" {c} ({unit})", fontsize=_FONT)
        if not absolute:
            ax.axhline(0.0, color="k", lw=0.6)
    if not results or not any_data:
        _note(axes[0], "no data to compare")
    if absolute:
        for ax in axes:
            ax.grid(True, which="minor", alpha=0.15, lw=0.4)
    handle = None
    if shade and first is not None and _enough(first):
        handle = _shade(axes, disturbance_intervals(first))
    axes[0].set_title(title, fontsize=_FONT + 2)
    axes[-1].set_xlabel(_TIME_LABEL, fontsize=_FONT)
    if first is not None:
        lo, hi = _time_limits(first)
        for ax in axes:
            ax.set_xlim(lo, hi)
    handles, labels = axes[0].get_legend_handles_labels()
    if handle is not None:
        handles.append(handle)
        labels.append(handle.get_label())
    if handles:
        axes[0].legend(handles, labels, loc="upper right", **_LEGEND)
    _footer(
        fig,
        first,
        scenario=_scenario_name(first) if first is not None else "?",
        source=", ".join(map(str, results)) or "none",
    )
    return fig


def fig_errata(results: Mapping[str, Result]) -> Figure:
    """Tracking errors of the corrected controller and of each printed form of the paper
    (`quadsmc.reports.errata`): ``results`` maps a form's name to its Result."""
    return fig_source_comparison(
        results,
        channels=("altitude", "roll", "pitch"),
        title="The paper as printed: tracking errors",
    )


def fig_step_study(
    dts: ArrayLike,
    errors: Mapping[str, ArrayLike],
    *,
    orders: Sequence[float] = (1, 4),
    scenario: str | Scenario | Result | None = None,
    ylabel: str = "difference to the finest step (norm)",
    title: str = "Step-size study: convergence",
) -> Figure:
    """Log-log convergence curve of a step-size study: step size ``dts`` (s) against a
    difference norm, one line per quantity of ``errors`` (name -> sequence as long as
    ``dts``). The legend gives each line's fitted slope (observed order); dotted guide
    lines show the slopes in ``orders``. ``scenario`` (a name, Scenario or Result) goes
    into the footer."""
    dts = np.asarray(dts, dtype=float).ravel()
    fig, axes = _new_figure(figsize=(6.4, 4.6), sharex=False)
    ax = axes[0]
    ax.set_xscale("log")
    ax.set_yscale("log")
    anchor = None
    for k, (name, vals) in enumerate(OrderedDict(errors).items()):
        y = np.asarray(vals, dtype=float).ravel()
        n = min(y.size, dts.size)
        x, y = dts[:n], y[:n]
        m = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
        x, y = x[m], y[m]
        if x.size == 0:
            continue
        order = np.argsort(x)
        x, y = x[order], y[order]
        label = str(name)
        if x.size >= 2 and np.ptp(np.log(x)) > 0:
            slope = float(np.polyfit(np.log(x), np.log(y), 1)[0])
            label += f" (slope {slope:.2f})"
        ax.plot(x, y, marker="o", ms=4, lw=1.3, color=_CYCLE[k % len(_CYCLE)], label=label)
        if anchor is None:
            anchor = (x, y)
    if anchor is None:
        _note(ax, "no positive, finite differences to plot")
    else:
        x, y = anchor
        if x.size >= 2:
            styles = (":", "-.", (0, (5, 2)), (0, (1, 3)))
            for q, p in enumerate(orders):
                guide = y[-1] * (x / x[-1]) ** p
                ax.plot(
                    x,
                    guide,
                    color="#888888",
                    ls=styles[q % len(styles)],
                    lw=1.0,
                    label=rf"slope {p} guide ($\propto \Delta t^{{{p}}}$)",
                )
    ax.grid(True, which="minor", alpha=0.15, lw=0.4)
    ax.set_xlabel(r"step size $\Delta t$ (s)", fontsize=_FONT)
    ax.set_ylabel(ylabel, fontsize=_FONT)
    ax.set_title(title, fontsize=_FONT + 2)
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="lower right", **_LEGEND)
    if scenario is None or isinstance(scenario, str):
        name, source = scenario or "n/a", None
    elif hasattr(scenario, "scenario"):  # a Result
        name, source = _scenario_name(scenario), acceleration_source(cast("Result", scenario))
    else:  # a Scenario
        name = str(getattr(scenario, "name", "?"))
        source = str(getattr(getattr(scenario, "controller", None), "acceleration_source", "n/a"))
    _footer(fig, scenario if hasattr(scenario, "scenario") else None, scenario=name, source=source)
    return fig
