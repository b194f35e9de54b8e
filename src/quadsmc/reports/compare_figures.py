"""Figures of a comparison (`quadsmc.studies.comparison.Comparison`): overlays of every
controller's tracking, error and control per channel, a zoom on the controls that shows
chattering, bar charts of the main metrics, and metric-versus-sweep-value curves.

Styles are fixed per controller name, so a controller has the same colour in every figure:
the proposed controller is black and drawn on top, its ablations grey shades, the baselines
distinct colours.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from quadsmc.reports.figures import (
    _FONT,
    _LEGEND,
    _POS_UNIT,
    _SYMBOL,
    _TIME_LABEL,
    _footer,
    _new_figure,
    _plot,
)
from quadsmc.studies.comparison import ABLATIONS, BASELINES, PROPOSED, as_float, rows_for
from quadsmc.vehicle.paper_model import CHANNELS, INPUT_NAMES

_BASELINE_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#e377c2", "#9467bd", "#8c564b")
_ABLATION_STYLES = (("#7f7f7f", "--"), ("#bcbd22", "--"), ("#17becf", "-."), ("#a0a0a0", ":"))
_INPUT_UNIT = {"roll": "N m", "pitch": "N m", "yaw": "N m", "altitude": "N"}
_INPUT_SYMBOL = {
    "roll": r"\tau_\phi",
    "pitch": r"\tau_\theta",
    "yaw": r"\tau_\psi",
    "altitude": "T",
}


def style(name: str) -> dict:
    """Line style of a comparison entry (the same in every figure)."""
    if name == PROPOSED:
        return dict(color="#000000", lw=1.8, ls="-", zorder=5)
    if name in ABLATIONS:
        c, ls = _ABLATION_STYLES[list(ABLATIONS).index(name) % len(_ABLATION_STYLES)]
        return dict(color=c, lw=1.2, ls=ls, zorder=3)
    i = BASELINES.index(name) if name in BASELINES else hash(name)
    return dict(color=_BASELINE_COLORS[i % len(_BASELINE_COLORS)], lw=1.1, ls="-", zorder=2)


def _footer_for(fig, comp, extra=None):
    _footer(fig, None, scenario=comp.scenario.name, extra=extra)


#: More controllers than this and an overlay draws two columns (`fig_overlay`).
OVERLAY_MAX_TRACES = 6


def overlay_groups(names) -> list[tuple[str, list[str]]]:
    """The columns of an overlay: one when few controllers are compared; else the proposed
    controller with its ablations, and the baselines with the proposed one beside them (so
    every column has the reference it is read against)."""
    names = list(names)
    if len(names) <= OVERLAY_MAX_TRACES:
        return [("", names)]
    own = [n for n in names if n == PROPOSED or n in ABLATIONS]
    others = [n for n in names if n not in own]
    if not own or not others:
        return [("", names)]
    lead = [PROPOSED] if PROPOSED in names else own[:1]
    return [("proposed and ablations", own), ("baselines", lead + others)]


def fig_overlay(comp, channel, value=None) -> Figure:
    """Three panels for ``channel``: output with its reference, tracking error, control;
    in two columns (`overlay_groups`) when more than `OVERLAY_MAX_TRACES` controllers are
    compared, so no panel tangles a dozen traces."""
    groups = overlay_groups(comp.names)
    fig, axes = _new_figure(
        3, len(groups), figsize=(7.5 if len(groups) == 1 else 12.0, 7.0), sharex=True
    )
    sym, unit = _SYMBOL[channel], _POS_UNIT[channel]
    thresh = _linthresh(comp, channel, value)
    for col, (heading, names) in enumerate(groups):
        column = axes[col :: len(groups)]
        ref_drawn = False
        for name in names:
            res = comp.result(name, value)
            t = res.t
            st = style(name)
            if not ref_drawn:
                _plot(
                    column[0],
                    t,
                    res[f"ref_{channel}"],
                    color="#000000",
                    ls=(0, (4, 3)),
                    lw=1.0,
                    label="reference",
                    zorder=6,
                )
                ref_drawn = True
            _plot(column[0], t, res[channel], label=name, **st)
            _plot(column[1], t, res[channel] - res[f"ref_{channel}"], **st)
            _plot(column[2], t, res[INPUT_NAMES[CHANNELS.index(channel)]], **st)
        column[0].set_ylabel(f"${sym}$ ({unit})", fontsize=_FONT)
        column[1].set_ylabel(f"$e = {sym} - {sym}_d$ ({unit})", fontsize=_FONT)
        column[1].set_yscale("symlog", linthresh=thresh)
        column[2].set_ylabel(f"${_INPUT_SYMBOL[channel]}$ ({_INPUT_UNIT[channel]})", fontsize=_FONT)
        column[2].set_xlabel(_TIME_LABEL, fontsize=_FONT)
        if heading:
            # above the column, titled by it: inside, the legend would hide the reference
            column[0].legend(
                loc="lower center",
                bbox_to_anchor=(0.5, 1.0),
                ncols=3,
                title=heading,
                fontsize=_FONT - 2,
                frameon=False,
            )
    what = f"Comparison — {channel}: tracking, error and control"
    if len(groups) == 1:
        axes[0].set_title(what, fontsize=_FONT + 2)
        fig.legend(*axes[0].get_legend_handles_labels(), loc="outside right upper", **_LEGEND)
    else:
        fig.suptitle(what, fontsize=_FONT + 2)
    _footer_for(fig, comp, _value_text(comp, value))
    return fig


def _linthresh(comp, channel, value) -> float:
    """Linear range of the symlog error axis: a tenth of the smallest RMSE over the
    controllers, so every controller's error is readable."""
    vals = [as_float(r.get(f"{channel}.rmse")) for r in rows_for(comp.rows, value)]
    vals = [v for v in vals if math.isfinite(v) and v > 0]
    return max(min(vals) / 10.0, 1e-9) if vals else 1e-3


def _value_text(comp, value):
    return None if comp.sweep is None else f"{comp.sweep[0]} = {value}"


def zoom_window(comp, width=0.5) -> tuple:
    """A window of ``width`` s where the controllers chatter most: centred in the
    scenario's first disturbance interval that lies in the run, else mid-run."""
    sv = comp.scenario.solver
    for d in comp.scenario.disturbances:
        t0, t1 = max(d.t_start, sv.t_start), min(d.t_end, sv.t_final)
        if t1 > t0 and d.kind != "rate_sine":
            mid = 0.5 * (t0 + t1)
            return mid - width / 2, mid + width / 2
    mid = 0.5 * (sv.t_start + sv.t_final)
    return mid - width / 2, mid + width / 2


def fig_control_zoom(comp, value=None, window=None) -> Figure:
    """The roll torque and the thrust of every controller over a short window: the
    switching of sgn-based controllers shows as a band, a continuous control as a line."""
    lo, hi = window or zoom_window(comp)
    fig, axes = _new_figure(2, 1, figsize=(7.5, 5.5))
    for ax, channel in zip(axes, ("roll", "altitude")):
        for name in comp.names:
            res = comp.result(name, value)
            m = (res.t >= lo) & (res.t <= hi)
            _plot(
                ax,
                res.t[m],
                res[INPUT_NAMES[CHANNELS.index(channel)]][m],
                label=name,
                **style(name),
            )
        ax.set_ylabel(f"${_INPUT_SYMBOL[channel]}$ ({_INPUT_UNIT[channel]})", fontsize=_FONT)
        ax.set_xlim(lo, hi)
    axes[-1].set_xlabel(_TIME_LABEL, fontsize=_FONT)
    axes[0].set_title(
        f"Comparison — control signals, zoom on {lo:g}-{hi:g} s (chattering)", fontsize=_FONT + 2
    )
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside right upper", **_LEGEND)
    _footer_for(fig, comp, _value_text(comp, value))
    return fig


#: Bar-chart panels: (column, label, log scale).
BAR_METRICS = (
    ("altitude.rmse", "altitude RMSE (m)", True),
    ("roll.rmse", "roll RMSE (rad)", True),
    ("altitude.control_tv", "thrust total variation (N)", True),
    ("roll.control_tv", "roll torque total variation (N m)", True),
    ("altitude.hf_power", "thrust power above cut-off (N$^2$)", True),
    ("vehicle.peak_rotor_thrust", "peak rotor thrust (N)", False),
)


def fig_metric_bars(comp, value=None) -> Figure:
    """Horizontal bars of the main metrics, one panel each (diverged runs left empty)."""
    panels = [p for p in BAR_METRICS if any(p[0] in r for r in comp.rows)]
    ncols = 2
    nrows = max(1, math.ceil(len(panels) / ncols))
    fig, axes = _new_figure(nrows, ncols, figsize=(8.0, 2.2 + 1.9 * nrows), sharex=False)
    rows = rows_for(comp.rows, value)
    names = [r["controller"] for r in rows]
    for ax, (col, label, log) in zip(axes, panels):
        vals = np.array([as_float(r.get(col)) for r in rows])
        ok = np.isfinite(vals) & ((vals > 0) if log else True)
        y = np.arange(len(names))
        ax.barh(y[ok], vals[ok], color=[style(n)["color"] for n, k in zip(names, ok) if k])
        ax.set_yticks(y, names, fontsize=_FONT - 2)
        ax.invert_yaxis()
        if log and ok.any():
            ax.set_xscale("log")
        ax.set_xlabel(label, fontsize=_FONT)
        for yi, _v, k in zip(y, vals, ok):
            if not k:
                ax.text(
                    0.01,
                    yi,
                    "n/a",
                    transform=ax.get_yaxis_transform(),
                    va="center",
                    fontsize=_FONT - 2,
                    color="#b2182b",
                )
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    axes[0].set_title("Comparison — main metrics (lower is better)", fontsize=_FONT + 2, loc="left")
    _footer_for(fig, comp, _value_text(comp, value))
    return fig


def fig_sweep(comp, columns=("altitude.rmse", "roll.rmse", "altitude.control_tv")) -> Figure:
    """Metrics against the swept field's value, one line per controller."""
    fld, values = comp.sweep
    x = np.array([float(v) for v in values])
    fig, axes = _new_figure(len(columns), 1, figsize=(7.5, 2.4 * len(columns) + 0.8))
    for ax, col in zip(axes, columns):
        for name in comp.names:
            ys = [
                as_float(
                    next(
                        r for r in comp.rows if r["controller"] == name and r["sweep_value"] == v
                    ).get(col)
                )
                for v in values
            ]
            ax.plot(x, ys, marker="o", ms=3, label=name, **style(name))
        ax.set_yscale("log")
        ax.set_ylabel(col, fontsize=_FONT)
    axes[-1].set_xlabel(fld, fontsize=_FONT)
    axes[0].set_title(f"Comparison — metrics against {fld}", fontsize=_FONT + 2)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside right upper", **_LEGEND)
    _footer_for(fig, comp)
    return fig
