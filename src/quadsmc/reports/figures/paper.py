"""The paper's Figs. 1-8 (Section 5), each from one result."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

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
    _FONT,
    _INDEX,
    _JERK_UNIT,
    _LEGEND,
    _POS_UNIT,
    _RATE_UNIT,
    _REF_STYLE,
    _SYMBOL,
    CHANNEL_COLORS,
    DESIRED_COLOR,
    DIST_LINE_COLOR,
    ERROR_COLOR,
    HOVER_COLOR,
    REF_COLOR,
)

if TYPE_CHECKING:
    from quadsmc.sim.result import Result


def fig_altitude(result: Result, *, show_error: bool = True, shade: bool = True) -> Figure:
    """Fig. 1: altitude z and its reference z_d; a lower panel shows the tracking error
    e_4 = z - z_d of eq. (26). The disturbance interval (d_z != 0) is shaded."""
    title = "Fig. 1 — Altitude tracking"
    if not _enough(result):
        return _no_data_figure(result, title, "altitude $z$ (m)")
    t = _time(result)
    if show_error:
        fig, axes = _new_figure(2, 1, figsize=(7.0, 5.0), height_ratios=(3, 1.3))
    else:
        fig, axes = _new_figure(1, 1)
    ax = axes[0]
    drew = _plot(
        ax, t, _sig(result, "altitude"), color=CHANNEL_COLORS["altitude"], label="altitude $z$"
    )
    drew |= _plot(ax, t, _sig(result, "ref_altitude"), label="reference $z_d$", **_REF_STYLE)
    if not drew:
        _missing(ax, ["altitude", "ref_altitude"])
    ax.set_ylabel("altitude $z$ (m)", fontsize=_FONT)
    if show_error:
        ax_e = axes[1]
        if not _plot(
            ax_e, t, _error(result, "altitude"), color=ERROR_COLOR, lw=1.1, label="$e_4 = z - z_d$"
        ):
            _missing(ax_e, ["e_altitude"])
        ax_e.axhline(0.0, color="k", lw=0.6)
        ax_e.set_ylabel("error $e_4$ (m)", fontsize=_FONT)
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    return _finish(
        fig,
        axes,
        result,
        title=title,
        legend_axes=axes[:1],
        shade_handle=handle,
    )


def fig_k_hat_altitude(result: Result, *, shade: bool = True) -> Figure:
    """Fig. 2: the adaptive gain k_hat_4 of eq. (42), with the disturbance d_z (eq. 63)
    on a twin axis."""
    title = r"Fig. 2 — Estimated gain $\hat{k}_4$ (altitude)"
    ylabel = r"$\hat{k}_4$ (" + _JERK_UNIT["altitude"] + ")"
    if not _enough(result):
        return _no_data_figure(result, title, ylabel)
    t = _time(result)
    fig, axes = _new_figure()
    ax = axes[0]
    if not _plot(
        ax,
        t,
        _sig(result, "k_hat_altitude"),
        color=CHANNEL_COLORS["altitude"],
        label=r"$\hat{k}_4$",
    ):
        _missing(ax, ["k_hat_altitude"])
    ax.set_ylabel(ylabel, fontsize=_FONT, color=CHANNEL_COLORS["altitude"])
    ax2 = ax.twinx()
    ax2.tick_params(labelsize=_FONT)
    d = _sig(result, "dist_altitude")
    _plot(
        ax2,
        t,
        d,
        color=DIST_LINE_COLOR,
        lw=0.9,
        alpha=0.8,
        ls="-",
        label=r"disturbance $d_z$ (right axis)",
    )
    ax2.set_ylabel(r"disturbance $d_z$ (m/s$^2$)", fontsize=_FONT, color=DIST_LINE_COLOR)
    handle = _shade([ax], disturbance_intervals(result)) if shade else None
    _finish(fig, [ax], result, title=title, legend_axes=[], xlim=True)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    hs, ls_ = h1 + h2, l1 + l2
    if handle is not None:
        hs.append(handle)
        ls_.append(handle.get_label())
    if hs:
        ax.legend(hs, ls_, loc="upper left", **_LEGEND)
    return fig


def fig_attitude_torques(result: Result, *, shade: bool = True) -> Figure:
    """Fig. 3: the attitude control inputs (roll, pitch, yaw torques), three stacked axes."""
    title = "Fig. 3 — Attitude control inputs"
    if not _enough(result):
        return _no_data_figure(result, title, "torque (N m)")
    t = _time(result)
    fig, axes = _new_figure(3, 1, figsize=(7.0, 6.0))
    for ax, c in zip(axes, ("roll", "pitch", "yaw")):
        name = f"{c}_torque"
        sym = {"roll": r"\tau_\phi", "pitch": r"\tau_\theta", "yaw": r"\tau_\psi"}[c]
        if not _plot(ax, t, _sig(result, name), color=CHANNEL_COLORS[c]):
            _missing(ax, [name])
        ax.set_ylabel(f"${sym}$ {c} (N m)", fontsize=_FONT)
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    # each row's label names its torque; the one legend entry (the shading) goes above
    # the plots, where it hides no peak (the roll torque's at 30 s sat under it)
    _finish(fig, axes, result, title=title, legend_axes=[])
    if handle is not None:
        fig.legend([handle], [handle.get_label()], loc="outside upper right", **_LEGEND)
    return fig


def fig_thrust(result: Result, *, shade: bool = True) -> Figure:
    """Fig. 4: the altitude control input (total thrust u), with the hover thrust m g."""
    title = "Fig. 4 — Altitude control input (total thrust)"
    if not _enough(result):
        return _no_data_figure(result, title, "thrust $u$ (N)")
    t = _time(result)
    fig, axes = _new_figure()
    ax = axes[0]
    u = _sig(result, "thrust")
    if not _plot(ax, t, u, color=CHANNEL_COLORS["altitude"], label="total thrust $u$"):
        _missing(ax, ["thrust"])
    plant: Any = getattr(getattr(result, "scenario", None), "plant", None)
    try:
        mg = float(plant.mass) * float(plant.gravity)
    except (AttributeError, TypeError, ValueError):
        mg = None
    if mg is not None and math.isfinite(mg):
        ax.axhline(mg, color=HOVER_COLOR, ls="--", lw=1.1, label=f"hover thrust $mg$ = {mg:.2f} N")
    ax.axhline(0.0, color="k", lw=0.6)
    if u is not None:
        fu = u[np.isfinite(u)]
        if fu.size:
            frac = float(np.mean(fu < 0))
            if frac > 0:
                _note(
                    ax,
                    f"$u < 0$ (impossible for fixed-pitch rotors) "
                    f"for {100 * frac:.1f} % of the time; min {fu.min():.2f} N",
                    loc="lower right",
                )
    ax.set_ylabel("thrust $u$ (N)", fontsize=_FONT)
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    return _finish(fig, axes, result, title=title, shade_handle=handle, legend_loc="upper left")


def _angle_panel(ax, result, t, c):
    sym = _SYMBOL[c]
    drew = _plot(ax, t, _sig(result, c), color=CHANNEL_COLORS[c], label=f"{c} ${sym}$")
    drew |= _plot(ax, t, _sig(result, f"ref_{c}"), label=f"reference ${sym}_d$", **_REF_STYLE)
    if not drew:
        _missing(ax, [c, f"ref_{c}"])
    ax.set_ylabel(f"{c} ${sym}$ ({_POS_UNIT[c]})", fontsize=_FONT)


def fig_pitch_yaw(result: Result, *, shade: bool = False) -> Figure:
    """Fig. 5: pitch and yaw angles with their references (two stacked axes)."""
    title = "Fig. 5 — Pitch and yaw angles"
    if not _enough(result):
        return _no_data_figure(result, title, "angle (rad)")
    t = _time(result)
    fig, axes = _new_figure(2, 1, figsize=(7.0, 5.0))
    for ax, c in zip(axes, ("pitch", "yaw")):
        _angle_panel(ax, result, t, c)
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    return _finish(fig, axes, result, title=title, shade_handle=handle)


def fig_roll(result: Result, *, show_error: bool = True, shade: bool = False) -> Figure:
    """Fig. 6: roll angle and its reference; a lower panel shows e_1 = phi - phi_d."""
    title = "Fig. 6 — Roll angle"
    if not _enough(result):
        return _no_data_figure(result, title, r"roll $\phi$ (rad)")
    t = _time(result)
    if show_error:
        fig, axes = _new_figure(2, 1, figsize=(7.0, 5.0), height_ratios=(3, 1.3))
    else:
        fig, axes = _new_figure()
    _angle_panel(axes[0], result, t, "roll")
    if show_error:
        ax_e = axes[1]
        if not _plot(
            ax_e,
            t,
            _error(result, "roll"),
            color=ERROR_COLOR,
            lw=1.1,
            label=r"$e_1 = \phi - \phi_d$",
        ):
            _missing(ax_e, ["e_roll"])
        ax_e.axhline(0.0, color="k", lw=0.6)
        ax_e.set_ylabel(r"error $e_1$ (rad)", fontsize=_FONT)
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    return _finish(fig, axes, result, title=title, legend_axes=axes[:1], shade_handle=handle)


def fig_k_hat_attitude(result: Result, *, shade: bool = False) -> Figure:
    """Fig. 7: the adaptive gains k_hat_1, k_hat_2, k_hat_3 (eq. 42), one axes each."""
    title = r"Fig. 7 — Estimated gains $\hat{k}_1$, $\hat{k}_2$, $\hat{k}_3$"
    if not _enough(result):
        return _no_data_figure(result, title, r"$\hat{k}$ (rad/s$^3$)")
    t = _time(result)
    fig, axes = _new_figure(3, 1, figsize=(7.0, 6.0))
    for ax, c in zip(axes, ("roll", "pitch", "yaw")):
        i = _INDEX[c]
        if not _plot(
            ax,
            t,
            _sig(result, f"k_hat_{c}"),
            color=CHANNEL_COLORS[c],
            label=rf"$\hat{{k}}_{i}$ ({c})",
        ):
            _missing(ax, [f"k_hat_{c}"])
        ax.set_ylabel(rf"$\hat{{k}}_{i}$ ({_JERK_UNIT[c]})", fontsize=_FONT)
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    return _finish(fig, axes, result, title=title, shade_handle=handle, legend_loc="lower right")


def fig_angular_rates(
    result: Result, *, channels: Sequence[str] = ("pitch", "yaw"), shade: bool = False
) -> Figure:
    """Fig. 8: angular velocities of pitch and yaw with their desired values: the virtual
    control mu of eq. (28) (the rate the backstepping asks for) and the reference rate
    r' (``ref_{c}_d1``)."""
    title = "Fig. 8 — Angular velocities (" + " and ".join(channels) + ")"
    if not _enough(result):
        return _no_data_figure(result, title, "angular rate (rad/s)")
    t = _time(result)
    fig, axes = _new_figure(len(channels), 1, figsize=(7.0, 2.5 * len(channels) + 0.6))
    for ax, c in zip(axes, channels):
        sym = _SYMBOL[c]
        drew = _plot(
            ax,
            t,
            _sig(result, f"{c}_rate"),
            color=CHANNEL_COLORS[c],
            label=rf"$\dot{{{sym}}}$ (measured)",
        )
        drew |= _plot(
            ax,
            t,
            _sig(result, f"mu_{c}"),
            color=DESIRED_COLOR,
            ls="-.",
            lw=1.2,
            label=rf"desired $\mu_{_INDEX[c]}$ (eq. 28)",
        )
        drew |= _plot(
            ax,
            t,
            _sig(result, f"ref_{c}_d1"),
            label=rf"reference rate $\dot{{{sym}}}_d$",
            color=REF_COLOR,
            ls="--",
            lw=0.9,
        )
        if not drew:
            _missing(ax, [f"{c}_rate", f"mu_{c}"])
        ax.set_ylabel(rf"$\dot{{{sym}}}$ ({_RATE_UNIT[c]})", fontsize=_FONT)
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    return _finish(fig, axes, result, title=title, shade_handle=handle)
