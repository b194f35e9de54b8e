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
"""

from __future__ import annotations

import math
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from quadsmc.vehicle.paper_model import CHANNELS

# ------------------------------------------------------------------ style
#: One colour per controlled channel (roll, pitch, yaw, altitude), used everywhere.
CHANNEL_COLORS = {"roll": "#1f77b4", "pitch": "#ff7f0e", "yaw": "#2ca02c", "altitude": "#d62728"}
#: One colour per rotor.
ROTOR_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")
#: One colour per acceleration source (eq. (34), erratum E8); other keys cycle.
SOURCE_COLORS = {"measured": "#1f77b4", "nominal": "#d62728", "estimated": "#2ca02c"}
_CYCLE = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
    "#ff7f0e",
)
REF_COLOR = "#000000"  # references: black, dashed
DESIRED_COLOR = "#555555"  # virtual control mu: grey, dash-dot
ERROR_COLOR = "#444444"
DIST_COLOR = "#f4a582"  # disturbance interval shading / disturbance signal
DIST_LINE_COLOR = "#6a51a3"  # the disturbance signal itself (twin axes): purple
HOVER_COLOR = "#7f7f7f"
DIVERGED_COLOR = "#b2182b"

_REF_STYLE = dict(color=REF_COLOR, ls="--", lw=1.1)
_LW = 1.4
_FONT = 9
_LEGEND = dict(fontsize=_FONT - 1, framealpha=0.9)

_TIME_LABEL = "time $t$ (s)"
_SYMBOL = {"roll": r"\phi", "pitch": r"\theta", "yaw": r"\psi", "altitude": "z"}
_INDEX = {c: i + 1 for i, c in enumerate(CHANNELS)}
_POS_UNIT = {"roll": "rad", "pitch": "rad", "yaw": "rad", "altitude": "m"}
_RATE_UNIT = {"roll": "rad/s", "pitch": "rad/s", "yaw": "rad/s", "altitude": "m/s"}
_ACC_UNIT = {"roll": "rad/s$^2$", "pitch": "rad/s$^2$", "yaw": "rad/s$^2$", "altitude": "m/s$^2$"}
# k_hat multiplies sgn(sigma) inside g u' (eqs. 40-42), whose terms are jerks.
_JERK_UNIT = {"roll": "rad/s$^3$", "pitch": "rad/s$^3$", "yaw": "rad/s$^3$", "altitude": "m/s$^3$"}


# ------------------------------------------------------------------ small helpers
def _new_figure(nrows=1, ncols=1, *, figsize=(7.0, 4.2), sharex=True, height_ratios=None):
    """A constrained-layout figure whose bottom strip is kept free for the footer."""
    fig = Figure(figsize=figsize, layout="constrained")
    fig.get_layout_engine().set(rect=(0.0, 0.035, 1.0, 0.965), h_pad=0.03, w_pad=0.03)
    gs = {"height_ratios": height_ratios} if height_ratios is not None else None
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False, gridspec_kw=gs)
    axes = list(axes.ravel())
    for ax in axes:
        ax.tick_params(labelsize=_FONT)
        ax.grid(True, which="major", alpha=0.35, lw=0.6)
    return fig, axes


def _short_commit(commit) -> str:
    commit = str(commit or "unknown")
    if commit == "unknown":
        return commit
    sha, _, rest = commit.partition("-")
    return sha[:7] + (f"-{rest}" if rest else "")


def _prov_value(result, key, fallback):
    prov = getattr(result, "provenance", None) or {}
    value = prov.get(key)
    if value in (None, ""):
        try:
            value = fallback()
        except Exception:  # pragma: no cover - provenance never blocks a figure
            value = "unknown"
    return value


def _version(result=None) -> str:
    from quadsmc.core.provenance import package_version

    return str(_prov_value(result, "version", package_version))


def _commit(result=None) -> str:
    from quadsmc.core.provenance import git_commit

    return _short_commit(_prov_value(result, "git_commit", git_commit))


def _scenario_name(result) -> str:
    scen = getattr(result, "scenario", None)
    name = getattr(scen, "name", None)
    if name is None:
        name = (getattr(result, "provenance", None) or {}).get("scenario", "?")
    return str(name)


def acceleration_source(result) -> str:
    """The acceleration source of eq. (34) that produced ``result`` (``'n/a'`` for a
    controller without one)."""
    ctrl = getattr(getattr(result, "scenario", None), "controller", None)
    return str(getattr(ctrl, "acceleration_source", "n/a"))


def _status(result) -> str:
    return str(getattr(result, "status", "ok") or "ok")


def _footer(fig, result=None, *, scenario=None, source=None, extra=None):
    """Small provenance line at the bottom-left of ``fig``."""
    parts = [
        f"scenario: {scenario if scenario is not None else _scenario_name(result)}",
        f"quadsmc {_version(result)}",
        f"commit {_commit(result)}",
    ]
    src = (
        source
        if source is not None
        else (acceleration_source(result) if result is not None else None)
    )
    if src is not None:
        parts.append(f"acceleration source: {src}")
    if result is not None:
        parts.append(f"status: {_status(result)}")
    if extra:
        parts.append(str(extra))
    fig.text(
        0.005, 0.006, "  ·  ".join(parts), fontsize=6.5, color="#555555", ha="left", va="bottom"
    )


def _has(result, name) -> bool:
    try:
        return name in result.signals
    except AttributeError:  # pragma: no cover
        return False


def _time(result) -> np.ndarray:
    t = np.asarray(getattr(result, "t", np.zeros(0)), dtype=float).ravel()
    return t


def _sig(result, name):
    """Signal ``name`` as a float array aligned with ``result.t`` (truncated or padded
    with NaN to its length), or ``None`` when the result has no such signal."""
    if not _has(result, name):
        return None
    y = np.asarray(result.signals[name], dtype=float).ravel()
    n = _time(result).size
    if y.size >= n:
        return y[:n]
    return np.concatenate([y, np.full(n - y.size, np.nan)])


def _error(result, channel):
    """Tracking error e = y - y_d of eq. (26); from the states when no diagnostic exists."""
    e = _sig(result, f"e_{channel}")
    if e is None:
        y, r = _sig(result, channel), _sig(result, f"ref_{channel}")
        if y is not None and r is not None:
            e = y - r
    return e


def _finite(t, y, positive=False):
    """(t, y) without non-finite samples (and without y <= 0 when ``positive``)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    m = np.isfinite(t) & np.isfinite(y)
    if positive:
        m &= y > 0
    return t[m], y[m]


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


def _enough(result) -> bool:
    t = _time(result)
    return int(np.count_nonzero(np.isfinite(t))) >= 2


def _time_limits(result):
    """The scenario's intended interval, so a truncated run shows where it stopped."""
    t = _time(result)
    tf = t[np.isfinite(t)]
    lo, hi = (float(tf.min()), float(tf.max())) if tf.size else (0.0, 1.0)
    solver = getattr(getattr(result, "scenario", None), "solver", None)
    t0 = getattr(solver, "t_start", None)
    t1 = getattr(solver, "t_final", None)
    if t0 is not None and t1 is not None and math.isfinite(t0) and math.isfinite(t1) and t1 > t0:
        lo, hi = min(lo, float(t0)), max(hi, float(t1))
    if hi <= lo:
        hi = lo + 1.0
    return lo, hi


def disturbance_intervals(result, channel="altitude", *, merge_gap=None) -> list:
    """Time intervals ``[(t0, t1), ...]`` where ``dist_{channel}`` is non-zero.

    Isolated zero samples (a sinusoidal disturbance crossing zero) do not split an
    interval: gaps up to ``merge_gap`` seconds (default: three sample intervals) merge.
    """
    t = _time(result)
    d = _sig(result, f"dist_{channel}")
    if d is None or t.size == 0:
        return []
    on = np.isfinite(d) & (np.abs(d) > 0) & np.isfinite(t)
    if not on.any():
        return []
    if merge_gap is None:
        dt = np.diff(t[np.isfinite(t)])
        merge_gap = 3.0 * float(np.median(dt)) if dt.size else 0.0
    idx = np.flatnonzero(on)
    breaks = np.flatnonzero(np.diff(t[idx]) > merge_gap + 1e-12)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]])
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]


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
    legend_loc="upper right",
    xlim=True,
):
    """Title, time limits, divergence mark, legends and footer."""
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


# ------------------------------------------------------------------ paper figures
def fig_altitude(result, *, show_error=True, shade=True) -> Figure:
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
        legend_loc="upper right",
    )


def fig_k_hat_altitude(result, *, shade=True) -> Figure:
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


def fig_attitude_torques(result, *, shade=True) -> Figure:
    """Fig. 3: the attitude control inputs (roll, pitch, yaw torques), three stacked axes."""
    title = "Fig. 3 — Attitude control inputs"
    if not _enough(result):
        return _no_data_figure(result, title, "torque (N m)")
    t = _time(result)
    fig, axes = _new_figure(3, 1, figsize=(7.0, 6.0))
    for ax, c in zip(axes, ("roll", "pitch", "yaw")):
        name = f"{c}_torque"
        sym = {"roll": r"\tau_\phi", "pitch": r"\tau_\theta", "yaw": r"\tau_\psi"}[c]
        if not _plot(ax, t, _sig(result, name), color=CHANNEL_COLORS[c], label=f"${sym}$ ({c})"):
            _missing(ax, [name])
        ax.set_ylabel(f"${sym}$ (N m)", fontsize=_FONT)
    handle = _shade(axes, disturbance_intervals(result)) if shade else None
    return _finish(fig, axes, result, title=title, shade_handle=handle)


def fig_thrust(result, *, shade=True) -> Figure:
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


def fig_pitch_yaw(result, *, shade=False) -> Figure:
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


def fig_roll(result, *, show_error=True, shade=False) -> Figure:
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


def fig_k_hat_attitude(result, *, shade=False) -> Figure:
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


def fig_angular_rates(result, *, channels=("pitch", "yaw"), shade=False) -> Figure:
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


# ------------------------------------------------------------------ extra figures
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


def fig_sliding_surfaces(result, *, shade=True) -> Figure:
    """First-layer sliding surfaces s_i = z1 + eta * integral(z1) (eq. 32), per channel."""
    return _per_channel(
        result, "s", "Sliding surfaces $s_i$ (eq. 32)", _RATE_UNIT, "s", shade=shade
    )


def fig_second_layer(result, *, linthresh=None, shade=True) -> Figure:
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


def fig_tracking_errors(result, *, shade=True) -> Figure:
    """Tracking errors e_i = y_i - y_id (eq. 26), per channel."""
    return _per_channel(result, "e", "Tracking errors $e_i$ (eq. 26)", _POS_UNIT, "e", shade=shade)


def fig_lyapunov(result, *, shade=True) -> Figure:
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


def negative_thrust_fraction(result) -> float:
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


def fig_rotor_thrusts(result, *, shade=True) -> Figure:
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


# ------------------------------------------------------------------ multi-result figures
def fig_source_comparison(
    results,
    *,
    channels=("altitude", "roll"),
    absolute=True,
    shade=True,
    title="Acceleration source comparison: tracking errors",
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


def fig_errata(results) -> Figure:
    """Tracking errors of the corrected controller and of each printed form of the paper
    (`quadsmc.reports.errata`): ``results`` maps a form's name to its Result."""
    return fig_source_comparison(
        results,
        channels=("altitude", "roll", "pitch"),
        title="The paper as printed: tracking errors",
    )


def fig_step_study(
    dts,
    errors,
    *,
    orders=(1, 4),
    scenario=None,
    ylabel="difference to the finest step (norm)",
    title="Step-size study: convergence",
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
        name, source = _scenario_name(scenario), acceleration_source(scenario)
    else:  # a Scenario
        name = str(getattr(scenario, "name", "?"))
        source = str(getattr(getattr(scenario, "controller", None), "acceleration_source", "n/a"))
    _footer(fig, scenario if hasattr(scenario, "scenario") else None, scenario=name, source=source)
    return fig


# ------------------------------------------------------------------ registry and saving
PAPER_FIGURES = OrderedDict(
    [
        (
            "fig1",
            (
                fig_altitude,
                "fig01_altitude",
                "Fig. 1: Time responses of quadrotor height trajectory tracking "
                "(disturbance interval shaded; lower panel: tracking error).",
            ),
        ),
        (
            "fig2",
            (
                fig_k_hat_altitude,
                "fig02_k_hat_altitude",
                "Fig. 2: Time response of k_4 estimation (k_hat_4 of eq. 42, with d_z of "
                "eq. 63 on the right axis).",
            ),
        ),
        (
            "fig3",
            (
                fig_attitude_torques,
                "fig03_attitude_inputs",
                "Fig. 3: The control inputs for attitude control (roll, pitch, yaw torques).",
            ),
        ),
        (
            "fig4",
            (
                fig_thrust,
                "fig04_thrust",
                "Fig. 4: Control signal for height control (total thrust; dashed: m g).",
            ),
        ),
        (
            "fig5",
            (
                fig_pitch_yaw,
                "fig05_pitch_yaw",
                "Fig. 5: Time response of the Pitch and Yaw angle (with references).",
            ),
        ),
        (
            "fig6",
            (
                fig_roll,
                "fig06_roll",
                "Fig. 6: Time response of the Roll angle (with reference; lower panel: "
                "tracking error).",
            ),
        ),
        (
            "fig7",
            (
                fig_k_hat_attitude,
                "fig07_k_hat_attitude",
                "Fig. 7: The estimated parameters k_hat_1, k_hat_2 and k_hat_3 (eq. 42).",
            ),
        ),
        (
            "fig8",
            (
                fig_angular_rates,
                "fig08_angular_rates",
                "Fig. 8: Time response of the angular velocities for Yaw and Pitch angles "
                "(desired value: virtual control mu of eq. 28; dashed: reference rate).",
            ),
        ),
        (
            "sliding_surfaces",
            (
                fig_sliding_surfaces,
                "extra_sliding_surfaces",
                "Extra: first-layer sliding surfaces s_i (eq. 32) per channel.",
            ),
        ),
        (
            "second_layer",
            (
                fig_second_layer,
                "extra_second_layer",
                "Extra: second-layer terminal sliding surfaces sigma_i (eq. 35), "
                "symmetric-log scale.",
            ),
        ),
        (
            "lyapunov",
            (
                fig_lyapunov,
                "extra_lyapunov",
                "Extra: Lyapunov function V2 = V1 + V3 (eq. 47), log scale.",
            ),
        ),
        (
            "tracking_errors",
            (
                fig_tracking_errors,
                "extra_tracking_errors",
                "Extra: tracking errors e_i (eq. 26) per channel.",
            ),
        ),
        (
            "rotor_thrusts",
            (
                fig_rotor_thrusts,
                "extra_rotor_thrusts",
                "Extra: per-rotor thrusts f_1..f_4 with the fraction of time any is "
                "negative (erratum E17).",
            ),
        ),
    ]
)
"""key -> (function(result) -> Figure, filename stem, caption): the paper's eight figures
(``fig1`` ... ``fig8``) then the single-result extras, in presentation order."""

#: Figures that show a controller's internals: key -> a signal they need. A controller
#: without it (a baseline has no k_hat, no sigma, no V2) gets no such figure.
REQUIRED_SIGNALS = {
    "fig2": "k_hat_altitude",
    "fig7": "k_hat_roll",
    "fig8": "mu_pitch",
    "sliding_surfaces": "s_roll",
    "second_layer": "sigma_roll",
    "lyapunov": "V2",
}


def available_figures(result) -> list:
    """Keys of `PAPER_FIGURES` whose signals ``result`` has, in presentation order."""
    return [
        k for k in PAPER_FIGURES if k not in REQUIRED_SIGNALS or _has(result, REQUIRED_SIGNALS[k])
    ]


_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


def save_figure(fig, path, *, dpi=150, provenance=None) -> Path:
    """Write ``fig`` atomically to ``path`` (a temporary file in the same directory, then
    ``os.replace``). The format follows the suffix: ``.png`` (default; ``dpi`` dots per
    inch, 150 unless given), ``.svg`` or ``.pdf``. ``provenance`` (a dict: scenario, seed,
    version, commit, ...) is embedded in a PNG's text chunks, so the file alone says what
    made it. Returns the path written."""
    from quadsmc.sim.result import atomic_write

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in _FORMATS:
        raise ValueError(
            f"save_figure: unsupported file type {path.suffix!r} for {path}; "
            f"use one of {', '.join(_FORMATS)}"
        )
    fmt = _FORMATS[suffix]
    kw = {"format": fmt, "dpi": dpi, "facecolor": "white"}
    if fmt == "svg":
        kw["metadata"] = {"Date": None}  # reproducible bytes
    elif fmt == "pdf":
        kw["metadata"] = {"CreationDate": None}
    elif provenance:
        import json

        kw["metadata"] = {
            "Software": f"quadsmc {provenance.get('version', '')}".strip(),
            "Description": json.dumps(provenance, default=str, sort_keys=True),
        }
    atomic_write(path, lambda tmp: fig.savefig(tmp, **kw))
    return path


def _figure_provenance(result) -> dict:
    prov = dict(getattr(result, "provenance", {}) or {})
    keep = ("scenario", "seed", "version", "git_commit", "created_utc", "method", "dt", "status")
    out = {k: prov[k] for k in keep if k in prov}
    scen = getattr(result, "scenario", None)
    if scen is not None and hasattr(scen, "to_dict"):
        out["parameters"] = scen.to_dict()
    return out


def save_paper_figures(result, out_dir, *, formats=("png",), keys=None) -> list:
    """Build every figure of `PAPER_FIGURES` (or those in ``keys``) for ``result``
    and save each as ``out_dir/<stem>.<format>``; returns the paths written."""
    out = Path(out_dir)
    written = []
    for key, (fn, stem, _caption) in PAPER_FIGURES.items():
        if keys is not None and key not in keys:
            continue
        fig = fn(result)
        for fmt in formats:
            written.append(
                save_figure(
                    fig, out / f"{stem}.{fmt.lstrip('.')}", provenance=_figure_provenance(result)
                )
            )
    return written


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
