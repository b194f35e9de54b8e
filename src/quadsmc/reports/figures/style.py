"""The figures' shared look: one colour per channel, rotor and acceleration source, the
line styles, font sizes, axis labels and units of every figure of `quadsmc.reports.figures`
(and of `quadsmc.reports.compare_figures` and `quadsmc.reports.animate`)."""

from __future__ import annotations

from quadsmc.vehicle.paper_model import CHANNEL_UNITS, CHANNELS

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
# the channels' units, declared once (paper_model.CHANNEL_UNITS), per second^k in LaTeX
_POS_UNIT = {c: CHANNEL_UNITS[c] for c in CHANNELS}
_RATE_UNIT = {c: f"{CHANNEL_UNITS[c]}/s" for c in CHANNELS}
_ACC_UNIT = {c: f"{CHANNEL_UNITS[c]}/s$^2$" for c in CHANNELS}
# k_hat multiplies sgn(sigma) inside g u' (eqs. 40-42), whose terms are jerks.
_JERK_UNIT = {c: f"{CHANNEL_UNITS[c]}/s$^3$" for c in CHANNELS}
