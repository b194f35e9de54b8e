"""The interactive figures of one run: `result_figures` (tracking, errors, inputs, the
controller's sliding variables and adaptive gains, V2 and the rotor thrusts) and
`tracking_figure` alone."""

from __future__ import annotations

from typing import TYPE_CHECKING

from quadsmc.reports.interactive.channels import INPUT_OF, UNITS, _channels, channel_figure
from quadsmc.vehicle.paper_model import CHANNELS

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from quadsmc.sim.result import Result

_DASH = {"line": {"dash": "dash"}}


def result_figures(result: Result, label: str = "") -> list[tuple[str, go.Figure]]:
    """Captioned interactive figures of one run: tracking, errors, inputs, the controller's
    sliding variables and adaptive gains, V2 and the rotor thrusts (what the run has).

    Parameters
    ----------
    result : Result
        A finished run.
    label : str
        Prefix of each caption.

    Returns
    -------
    list of (str, plotly.graph_objects.Figure)

    Examples
    --------
    >>> import quadsmc
    >>> from quadsmc.reports.interactive import result_figures
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))
    >>> figs = result_figures(r, label="paper")
    >>> [caption for caption, _ in figs][:3]
    ['paper: tracking', 'paper: tracking error (actual - reference)', 'paper: generalised inputs']
    >>> len(figs), len(figs[0][1].data)          # actual and reference on four channels
    (6, 8)
    """
    t, sig = result.t, result.signals
    chans = _channels(result)
    pre = f"{label}: " if label else ""
    out = []

    def add(caption, panels, units):
        if any(panels.values()):
            fig = channel_figure(pre + caption, panels, units)
            _shade_disturbances(fig, result)
            out.append((pre + caption, fig))

    add("tracking", _tracking_panels(result), UNITS)
    add(
        "tracking error (actual - reference)",
        {c: [("error", t, sig[c] - sig[f"ref_{c}"], {})] for c in chans if f"ref_{c}" in sig},
        UNITS,
    )
    add(
        "generalised inputs",
        # a row per input, named as it is (thrust in N, not "altitude (N)")
        {
            INPUT_OF[c][0]: [("input", t, sig[INPUT_OF[c][0]], {})]
            for c in CHANNELS
            if INPUT_OF[c][0] in sig
        },
        dict(INPUT_OF.values()),
    )
    sliding: dict[str, list] = {
        c: [(n, t, sig[f"{n}_{c}"], {}) for n in ("s", "sigma") if f"{n}_{c}" in sig]
        or ([("sliding", t, sig[f"sliding_{c}"], {})] if f"sliding_{c}" in sig else [])
        for c in CHANNELS
    }
    add("sliding variables s and sigma", sliding, {})
    add(
        "adaptive gains k_hat",
        {c: [("k_hat", t, sig[f"k_hat_{c}"], {})] for c in CHANNELS if f"k_hat_{c}" in sig},
        {},
    )
    add(
        "Lyapunov function and rotor thrusts",
        {
            "V2": [("V2", t, sig["V2"], {})] if "V2" in sig else [],
            "rotor thrust": [
                (f"rotor {i}", t, sig[f"thrust_{i}"], {})
                for i in range(1, 5)
                if f"thrust_{i}" in sig
            ],
        },
        {"rotor thrust": "N"},
    )
    return out


def _tracking_panels(result):
    t, sig = result.t, result.signals
    return {
        c: [("actual", t, sig[c], {})]
        + ([("reference", t, sig[f"ref_{c}"], _DASH)] if f"ref_{c}" in sig else [])
        for c in _channels(result)
    }


def tracking_figure(result: Result, label: str = "") -> tuple[str, go.Figure]:
    """The first of `result_figures` alone: ``(caption, figure)`` of each channel against
    its reference (the report's acceleration-source variants show only this).

    Parameters
    ----------
    result : Result
        A finished run.
    label : str
        Prefix of the caption.

    Returns
    -------
    (str, plotly.graph_objects.Figure)
    """
    caption = f"{label}: tracking" if label else "tracking"
    return caption, channel_figure(caption, _tracking_panels(result), UNITS)


def _shade_disturbances(fig: go.Figure, result: Result) -> None:
    """Shade, in every row of ``fig``, the interval of each disturbance that acts over part
    of the run (the paper's d_z of eq. (63) from 20 s to 30 s, a gust), labelled with its
    channel; a term acting over the whole run (the rate_sine uncertainties of eq. (62))
    is not shaded."""
    if not result.t.size:
        return
    t0, t1 = float(result.t[0]), float(result.t[-1])
    for d in result.scenario.disturbances:
        a, b = max(float(d.t_start), t0), min(float(d.t_end), t1)
        if not d.amplitude or b <= a or (a <= t0 and b >= t1):
            continue
        fig.add_vrect(
            x0=a,
            x1=b,
            fillcolor="#999999",
            opacity=0.12,
            line_width=0,
            annotation_text=f"{d.channel} disturbance ({d.kind})",
            annotation_position="top left",
            annotation_font_size=10,
            row="all",
            col=1,
        )
