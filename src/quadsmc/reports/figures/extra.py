"""The single-result diagnostics the paper lacks: sliding surfaces, second-layer
surfaces, tracking errors per channel, the Lyapunov functions and the rotor thrusts."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from quadsmc.reports.figures.footer import _footer
from quadsmc.reports.figures.layout import (
    _finish,
    _missing,
    _new_figure,
    _no_data_figure,
    _note,
    _plot,
    _shade,
)
from quadsmc.reports.figures.signals import _enough, _error, _sig, _time, disturbance_intervals
from quadsmc.reports.figures.style import (
    _ACC_UNIT,
    _FONT,
    _INDEX,
    _POS_UNIT,
    _RATE_UNIT,
    CHANNEL_COLORS,
    DIVERGED_COLOR,
    ROTOR_COLORS,
)
from quadsmc.vehicle.paper_model import CHANNELS

if TYPE_CHECKING:
    from quadsmc.sim.result import Result


def _per_channel(
    result,
    field,
    title,
    unit_of,
    symbol,
    *,
    yscale="linear",
    linthresh=None,
    shade=True,
    zero_line=True,
    figsize=(7.0, 7.5),
):
    if not _enough(result):
        return _no_data_figure(result, title, f"{symbol}")
    t = _time(result)
    fig, axes = _new_figure(len(CHANNELS), 1, figsize=figsize)
    for ax, c in zip(axes, CHANNELS):
        i = _INDEX[c]
        y = _error(result, c) if field == "e" else _sig(result, f"{field}_{c}")
        if yscale == "symlog" and y is not None:
            thr = linthresh if linthresh is not None else _auto_linthresh(y)
            ax.set_yscale("symlog", linthresh=thr)
        if not _plot(ax, t, y, color=CHANNEL_COLORS[c], lw=1.1, label=f"${symbol}_{i}$ ({c})"):
            _missing(ax, [f"{field}_{c}"])
        if zero_line:
            ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel(f"${symbol}_{i}$ ({unit_of[c]})", fontsize=_FONT)
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    return _finish(fig, axes, result, title=title, shade_handle=handle)


def _auto_linthresh(y) -> float:
    a = np.abs(np.asarray(y, dtype=float))
    a = a[np.isfinite(a) & (a > 0)]
    if a.size == 0:
        return 1.0
    peak = float(a.max())
    thr = max(float(np.percentile(a, 20)), peak * 1e-6, 1e-12)
    thr = 10.0 ** math.floor(math.log10(thr))
    return min(thr, peak) if peak > 0 else 1.0


def fig_sliding_surfaces(result: Result, *, shade: bool = True) -> Figure:
    """First-layer sliding surfaces s_i = z1 + eta * integral(z1) (eq. 32), per channel."""
    return _per_channel(
        result, "s", "Sliding surfaces $s_i$ (eq. 32)", _RATE_UNIT, "s", shade=shade
    )


def fig_second_layer(
    result: Result, *, linthresh: float | None = None, shade: bool = True
) -> Figure:
    """Second-layer terminal surfaces sigma_i = s' + beta |s|^gamma sgn(s) (eq. 35), per
    channel, on a symmetric-log y scale (``linthresh`` automatic unless given)."""
    return _per_channel(
        result,
        "sigma",
        r"Second-layer terminal surfaces $\sigma_i$ (eq. 35)",
        _ACC_UNIT,
        r"\sigma",
        yscale="symlog",
        linthresh=linthresh,
        shade=shade,
    )


def fig_tracking_errors(result: Result, *, shade: bool = True) -> Figure:
    """Tracking errors e_i = y_i - y_id (eq. 26), per channel."""
    return _per_channel(result, "e", "Tracking errors $e_i$ (eq. 26)", _POS_UNIT, "e", shade=shade)


def fig_lyapunov(result: Result, *, shade: bool = True) -> Figure:
    """The Lyapunov function V2 = V1 + V3 of eq. (47) with V1 (eq. 27) and V3 (the
    sigma / k_tilde part), log y scale (non-positive samples are not drawn)."""
    title = "Lyapunov functions $V_1$, $V_2$, $V_3$ (eqs. 27, 47)"
    ylabel = "$V$ (mixed units)"
    if not _enough(result):
        return _no_data_figure(result, title, ylabel)
    t = _time(result)
    fig, axes = _new_figure()
    ax = axes[0]
    ax.set_yscale("log")
    drew = _plot(
        ax,
        t,
        _sig(result, "V2"),
        positive=True,
        color="#000000",
        lw=1.6,
        label="$V_2 = V_1 + V_3$ (eq. 47)",
    )
    drew |= _plot(
        ax,
        t,
        _sig(result, "V1"),
        positive=True,
        color="#1f77b4",
        lw=1.1,
        label=r"$V_1 = \frac{1}{2}\sum(\zeta_i^2 + e_i^2)$",
    )
    drew |= _plot(
        ax,
        t,
        _sig(result, "V3"),
        positive=True,
        color="#d62728",
        lw=1.1,
        ls="--",
        label=r"$V_3 = \frac{1}{2}\sum(\sigma_i^2 + \tilde{k}_i^2/\Gamma_i)$",
    )
    if not drew:
        _missing(ax, ["V1", "V2", "V3"])
    ax.grid(True, which="minor", alpha=0.15, lw=0.4)
    ax.set_ylabel(ylabel, fontsize=_FONT)
    ctrl = getattr(getattr(result, "scenario", None), "controller", None)
    bound = getattr(ctrl, "lyapunov_bound", None)
    if bound is not None:
        gam = getattr(ctrl, "lyapunov_gamma", None)
        txt = (
            r"$\tilde{k}_i = \hat{k}_i - k_i^*$, $k^*$ = "
            + "("
            + ", ".join(f"{b:g}" for b in bound)
            + ")"
        )
        if gam is not None:
            txt += r", $\Gamma$ = (" + ", ".join(f"{g:g}" for g in gam) + ")"
        _note(ax, txt, loc="lower left")
    intervals = disturbance_intervals(result)
    _mark_disturbance_edges(ax, t, _sig(result, "V2"), intervals)
    handle = _shade(axes, intervals) if shade else None
    return _finish(fig, axes, result, title=title, shade_handle=handle, legend_loc="center right")


def _mark_disturbance_edges(ax, t, v2, intervals, settle=1.0) -> None:
    """At each edge of a disturbance interval, V2's jump: the largest V2 over the next
    ``settle`` seconds against its value just before. A disturbance switching on or off
    pushes the sliding variables off their band until k_hat adapts (eq. 42), so V2 rises
    there; the label gives by how much, from the run."""
    if v2 is None or t.size < 2:
        return
    for t0, t1 in intervals:
        for edge, word in ((t0, "on"), (t1, "off")):
            before = np.flatnonzero(t < edge)
            after = np.flatnonzero((t >= edge) & (t < edge + settle))
            if not before.size or not after.size:
                continue
            v_before = float(v2[before[-1]])
            k = after[int(np.argmax(v2[after]))]
            if not (v_before > 0 and np.isfinite(v2[k])):
                continue
            ax.annotate(
                f"$d_z$ {word} at {edge:.4g} s:\n$V_2$ x{float(v2[k]) / v_before:.3g} "
                f"within {settle:g} s",
                xy=(float(t[k]), float(v2[k])),
                xytext=(8, -42),  # below the curve: above it is the title
                textcoords="offset points",
                fontsize=_FONT - 2,
                color="#444444",
                arrowprops=dict(arrowstyle="->", color="#777777", lw=0.8),
            )


def negative_thrust_fraction(result: Result) -> float:
    """Fraction of the saved samples at which any rotor thrust is negative (NaN when the
    result has no finite rotor thrusts)."""
    cols = [_sig(result, f"thrust_{j}") for j in range(1, 5)]
    cols = [c for c in cols if c is not None]
    if not cols:
        return float("nan")
    f = np.column_stack(cols)
    ok = np.all(np.isfinite(f), axis=1)
    if not ok.any():
        return float("nan")
    return float(np.mean(np.any(f[ok] < 0, axis=1)))


def fig_rotor_thrusts(result: Result, *, shade: bool = True) -> Figure:
    """Per-rotor thrusts f_1..f_4 (eq. 10) with a zero line; a fixed-pitch rotor cannot
    push down, so the fraction of time any f_i < 0 is annotated (erratum E17)."""
    title = "Rotor thrusts $f_1 \\ldots f_4$"
    if not _enough(result):
        return _no_data_figure(result, title, "rotor thrust $f_i$ (N)")
    t = _time(result)
    fig, axes = _new_figure()
    ax = axes[0]
    drew = False
    for j in range(1, 5):
        f = _sig(result, f"thrust_{j}")
        lab = f"$f_{j}$"
        if f is not None and np.isfinite(f).any():
            lab += f" ({100 * float(np.mean(f[np.isfinite(f)] < 0)):.1f} % < 0)"
        drew |= _plot(ax, t, f, color=ROTOR_COLORS[j - 1], lw=1.0, label=lab)
    if not drew:
        _missing(ax, [f"thrust_{j}" for j in range(1, 5)])
    ax.axhline(0.0, color="k", lw=1.0)
    frac = negative_thrust_fraction(result)
    if math.isfinite(frac):
        color = DIVERGED_COLOR if frac > 0 else "#333333"
        _note(
            ax,
            f"some rotor thrust < 0 (physically impossible) during {100 * frac:.1f} % of the time",
            color=color,
            loc="lower right",
        )
    ax.set_ylabel("rotor thrust $f_i$ (N)", fontsize=_FONT)
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    return _finish(fig, axes, result, title=title, shade_handle=handle, legend_loc="upper left")


def fig_position(result: Result) -> Figure:
    """The horizontal path: the top view (y against x, with the reference path and its
    waypoints where the scenario has them) and x, y against time. The paper controls
    attitude and altitude only: without ``[position]`` the vehicle drifts, and the note
    gives how far (from the run's numbers)."""
    title = "Horizontal position: path seen from above, x and y against time"
    if not _enough(result):
        return _no_data_figure(result, title, "position (m)")
    t = _time(result)
    fig = Figure(figsize=(9.0, 4.6), layout="constrained")
    engine: Any = fig.get_layout_engine()  # constrained: set() takes its own keywords
    engine.set(rect=(0.0, 0.035, 1.0, 0.965), h_pad=0.03, w_pad=0.03)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.3))
    top = fig.add_subplot(grid[:, 0])
    ax_x = fig.add_subplot(grid[0, 1])
    ax_y = fig.add_subplot(grid[1, 1], sharex=ax_x)
    x, y = _sig(result, "x"), _sig(result, "y")
    rx, ry = _sig(result, "ref_x"), _sig(result, "ref_y")
    if x is None or y is None:
        _missing(top, ["x", "y"])
        return _finish(fig, [top], result, title=title, xlim=False)
    has_ref = rx is not None and ry is not None
    if has_ref:
        top.plot(rx, ry, color="#000000", ls=(0, (4, 3)), lw=1.0, label="reference path")
        marks = {
            term.channel: term.waypoints
            for term in result.scenario.reference
            if term.channel in ("x", "y") and getattr(term, "waypoints", None)
        }
        if "x" in marks and "y" in marks and len(marks["x"]) == len(marks["y"]):
            top.plot(marks["x"], marks["y"], "o", color="#000000", ms=4, label="waypoints")
    top.plot(x, y, color=CHANNEL_COLORS["roll"], lw=1.3, label="flown path")
    top.plot(x[0], y[0], "^", color="#2ca02c", ms=7, label=f"start ({t[0]:g} s)")
    top.plot(x[-1], y[-1], "s", color=DIVERGED_COLOR, ms=6, label=f"end ({t[-1]:g} s)")
    top.set_xlabel("x (m)", fontsize=_FONT)
    top.set_ylabel("y (m)", fontsize=_FONT)
    top.set_aspect("equal", adjustable="datalim")
    top.legend(loc="upper left", fontsize=_FONT - 2, framealpha=0.85)
    for ax, sig, ref, name in ((ax_x, x, rx, "x"), (ax_y, y, ry, "y")):
        ax.plot(t, sig, color=CHANNEL_COLORS["roll"], lw=1.2, label=name)
        if ref is not None:
            ax.plot(t, ref, color="#000000", ls=(0, (4, 3)), lw=1.0, label=f"{name} reference")
        ax.set_ylabel(f"{name} (m)", fontsize=_FONT)
        ax.grid(True, alpha=0.35, lw=0.6)
        ax.tick_params(labelsize=_FONT)
    top.grid(True, alpha=0.35, lw=0.6)
    top.tick_params(labelsize=_FONT)
    ax_x.tick_params(labelbottom=False)
    ax_y.set_xlabel("time (s)", fontsize=_FONT)
    ax_x.set_xlim(t[0], t[-1])
    drift = float(np.max(np.hypot(x - x[0], y - y[0])))
    if not getattr(result.scenario.position, "enabled", False):
        _note(
            top,
            f"no position loop\n(the paper's design):\ndrift up to {drift:.3g} m;\nat {t[-1]:g} s"
            f"\nx = {x[-1]:.3g} m\ny = {y[-1]:.3g} m",
            loc="lower right",
        )
    elif has_ref:
        miss = float(np.max(np.hypot(x - rx, y - ry)))
        _note(ax_x, f"largest distance from the reference path: {miss:.3g} m", loc="upper left")
    top.set_title(title, fontsize=_FONT + 1, loc="left")
    _footer(fig, result)
    return fig
