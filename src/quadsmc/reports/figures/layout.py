"""How a figure is laid out and finished: the constrained-layout figure with room for the
footer, drawing the finite part of a signal, notes, disturbance shading, the title, time
limits, divergence mark and legends, and the figure that says why there is no data."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from quadsmc.reports.figures.footer import _footer, _status
from quadsmc.reports.figures.signals import _finite, _time, _time_limits
from quadsmc.reports.figures.style import (
    _FONT,
    _LEGEND,
    _LW,
    _TIME_LABEL,
    DIST_COLOR,
    DIVERGED_COLOR,
)


def _new_figure(nrows=1, ncols=1, *, figsize=(7.0, 4.2), sharex=True, height_ratios=None):
    """A constrained-layout figure whose bottom strip is kept free for the footer."""
    fig = Figure(figsize=figsize, layout="constrained")
    engine: Any = fig.get_layout_engine()  # constrained: set() takes its own keywords
    engine.set(rect=(0.0, 0.035, 1.0, 0.965), h_pad=0.03, w_pad=0.03)
    gs = {"height_ratios": height_ratios} if height_ratios is not None else None
    grid = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False, gridspec_kw=gs)
    axes = list(grid.ravel())
    for ax in axes:
        ax.tick_params(labelsize=_FONT)
        ax.grid(True, which="major", alpha=0.35, lw=0.6)
    return fig, axes


def _plot(ax, t, y, *, positive=False, **kw) -> bool:
    """Plot the finite part of y(t); returns whether anything was drawn."""
    if y is None:
        return False
    tt, yy = _finite(t, y, positive=positive)
    if tt.size == 0:
        return False
    kw.setdefault("lw", _LW)
    ax.plot(tt, yy, **kw)
    return True


def _note(ax, text, *, color="#555555", loc="center"):
    pos = {
        "center": (0.5, 0.5, "center", "center"),
        "upper left": (0.015, 0.97, "left", "top"),
        "lower right": (0.985, 0.03, "right", "bottom"),
        "upper right": (0.985, 0.97, "right", "top"),
        "lower left": (0.015, 0.03, "left", "bottom"),
    }[loc]
    ax.text(
        pos[0],
        pos[1],
        text,
        transform=ax.transAxes,
        ha=pos[2],
        va=pos[3],
        fontsize=_FONT - 1,
        color=color,
        bbox=dict(boxstyle="round,pad=0.3", fc="white", ec="#bbbbbb", alpha=0.9),
    )


def _shade(axes, intervals, label=r"disturbance $d_z$ active"):
    """Shade the disturbance intervals on every axes; returns a legend handle or None."""
    if not intervals:
        return None
    for ax in axes:
        for t0, t1 in intervals:
            ax.axvspan(t0, t1, color=DIST_COLOR, alpha=0.22, lw=0, zorder=0)
    return Patch(facecolor=DIST_COLOR, alpha=0.45, label=label)


def _finish(
    fig,
    axes,
    result,
    *,
    title,
    legend_axes=None,
    shade_handle=None,
    legend_loc="best",
    xlim=True,
):
    """Title, time limits, divergence mark, legends and footer. A legend goes where it hides
    the least data (``best``: a few tenths of a second per figure; tests/reports/
    test_figure_checks.py holds every figure's legends to covering almost none)."""
    axes[0].set_title(title, fontsize=_FONT + 2)
    axes[-1].set_xlabel(_TIME_LABEL, fontsize=_FONT)
    if xlim:
        lo, hi = _time_limits(result)
        for ax in axes:
            ax.set_xlim(lo, hi)
    if _status(result) != "ok":
        t = _time(result)
        tf = t[np.isfinite(t)]
        if tf.size:
            for ax in axes:
                ax.axvline(tf[-1], color=DIVERGED_COLOR, ls=":", lw=1.2)
        msg = getattr(result, "message", "") or _status(result)
        _note(axes[0], f"run {msg}", color=DIVERGED_COLOR, loc="lower left")
    for ax in legend_axes if legend_axes is not None else axes:
        handles, labels = ax.get_legend_handles_labels()
        if shade_handle is not None and ax is (legend_axes or axes)[0]:
            handles.append(shade_handle)
            labels.append(shade_handle.get_label())
        if handles:
            ax.legend(handles, labels, loc=legend_loc, **_LEGEND)
    _footer(fig, result)
    return fig


def _no_data_figure(result, title, ylabel, reason=None):
    """A figure that says why there is nothing to plot (e.g. fewer than two samples)."""
    fig, axes = _new_figure()
    ax = axes[0]
    ax.set_ylabel(ylabel, fontsize=_FONT)
    n = int(_time(result).size)
    text = reason or f"not enough data to plot: {n} saved sample{'s' if n != 1 else ''}"
    msg = getattr(result, "message", "")
    if msg:
        text += f"\n{msg}"
    _note(ax, text)
    ax.set_title(title, fontsize=_FONT + 2)
    ax.set_xlabel(_TIME_LABEL, fontsize=_FONT)
    lo, hi = _time_limits(result)
    ax.set_xlim(lo, hi)
    _footer(fig, result)
    return fig


def _missing(ax, names):
    _note(ax, "signal not available in this result: " + ", ".join(names))
