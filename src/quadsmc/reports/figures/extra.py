"""The single-result diagnostics the paper lacks: sliding surfaces, second-layer
surfaces, tracking errors per channel, the Lyapunov functions and the rotor thrusts."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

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
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    return _finish(fig, axes, result, title=title, shade_handle=handle, legend_loc="center right")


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
