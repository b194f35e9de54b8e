"""Metrics: pure functions of a result and a time window, gathered per channel.

Each concept has its module; this one assembles them into a run's metrics
(`channel_metrics`, `flat_metrics`, whose keys `METRICS` and `VEHICLE_METRICS` are the JSON
and table contract) and keeps every name of the metrics importable from here:

- `quadsmc.metrics.windows`: the half-open window of the samples (`window_mask`);
- `quadsmc.metrics.tracking`: the tracking metrics (`tracking_metrics`, `position_metrics`);
- `quadsmc.metrics.effort`: the control-effort metrics (`hf_power`, `sign_changes_per_s`);
- `quadsmc.metrics.reaching`: the reaching times of the sliding variables;
- `quadsmc.metrics.rotors`: the rotor thrusts (`vehicle_metrics`).

Integrals use the trapezoidal rule over the saved samples; the total variations are sums
over consecutive saved samples, so they depend on ``solver.save_every`` (the paper scenario
saves at 500 Hz).

Besides the tracking metrics, the *comparison metrics* (`COMPARISON_METRICS`) put
controllers side by side on what a sliding-mode design trades for robustness: the
high-frequency power of the control (`hf_power`), how often its rate switches sign
(`sign_changes_per_s`), how long the sliding variable takes to come back to the
surface after each transient (`reaching_times`), and the rotor thrusts the inputs
demand (`vehicle_metrics`).

`quadsmc.metrics.compiled` is the compiled twin of `channel_metrics` and `flat_metrics`
for the Monte Carlo fast path; tests/metrics/test_fastmetrics.py holds the two equal.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from quadsmc.metrics.effort import _ROUNDING as _ROUNDING
from quadsmc.metrics.effort import (
    HF_CUTOFF_HZ,
    SIGN_REL_TOL,
    WELCH_SEGMENT_S,
    HFPower,
    hf_power,
    sign_changes_per_s,
    welch_psd,
)
from quadsmc.metrics.reaching import _CONTROLLED as _CONTROLLED
from quadsmc.metrics.reaching import (
    REACHING_FLOOR,
    REACHING_REL_BAND,
    channel_reaching_times,
    reaching_times,
    sliding_signal,
    transient_instants,
)
from quadsmc.metrics.reaching import _all_instants as _all_instants
from quadsmc.metrics.reaching import _reaching_setup as _reaching_setup
from quadsmc.metrics.rotors import (
    VEHICLE_METRICS,
    min_rotor_thrust,
    peak_rotor_thrust,
    vehicle_metrics,
)
from quadsmc.metrics.rotors import _rotor_thrusts as _rotor_thrusts
from quadsmc.metrics.tracking import (
    SETTLING_FLOOR,
    TRACKING_METRICS,
    position_metrics,
    tracking_metrics,
)
from quadsmc.metrics.windows import WINDOW_EDGE_S, window_mask
from quadsmc.metrics.windows import _trapz as _trapz
from quadsmc.metrics.windows import _uniform_step as _uniform_step
from quadsmc.vehicle.paper_model import CHANNELS, INPUT_NAMES

if TYPE_CHECKING:
    from quadsmc.sim.result import Result

#: Comparison metrics per channel, added by `channel_metrics`.
CHANNEL_COMPARISON_METRICS = (
    "hf_power",
    "hf_power_fraction",
    "udot_sign_changes_per_s",
    "reaching_time",
)
#: Every comparison metric (per channel, then of the vehicle).
COMPARISON_METRICS = CHANNEL_COMPARISON_METRICS + VEHICLE_METRICS
#: The keys of each channel's dict in `channel_metrics` (its JSON contract).
METRICS = TRACKING_METRICS + CHANNEL_COMPARISON_METRICS


def channel_metrics(
    result: Result, window: tuple[float, float] | None = None
) -> dict[str, dict[str, float]]:
    """``{channel: {metric: value}}`` for roll, pitch, yaw and altitude over ``window``.

    Each channel has the keys of `METRICS`: those of `tracking_metrics` and

    ``hf_power``, ``hf_power_fraction``
        `hf_power` of the channel's input above `HF_CUTOFF_HZ`, (N m)^2 or N^2.
    ``udot_sign_changes_per_s``
        `sign_changes_per_s` of du/dt, 1/s, du/dt being the forward difference of the
        saved input for every controller (so it depends on ``solver.save_every``), with
        rounding-level rates of a constant input ignored.
    ``reaching_time``
        The largest of `channel_reaching_times` (s): the worst case, so a controller
        is not credited for its easy transients; NaN when any transient in the window is
        not followed by a reach (a controller whose sliding variable is still off the band
        at the next transient has no finite worst case; a transient just before the
        window's end can give NaN too), when there is no transient in the window, or when
        the controller has no sliding variable.

    Parameters
    ----------
    result : Result
        A run (`quadsmc.simulate`).
    window : (float, float), optional
        ``(t0, t1)``, s, with at least two saved samples; the whole run by default.

    Returns
    -------
    dict of str -> dict of str -> float
        Channel -> metric -> value, in the units given above and in `tracking_metrics`.

    Raises
    ------
    ValueError
        A window with ``t0 >= t1`` or fewer than two samples.

    Examples
    --------
    >>> import quadsmc
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=2"]))
    >>> m = quadsmc.channel_metrics(r, (0.0, 2.0))
    >>> list(m)
    ['roll', 'pitch', 'yaw', 'altitude']
    >>> m["roll"]["max_abs_error"], round(m["roll"]["rmse"], 4)   # from roll(0) = 0.1 rad
    (0.1, 0.0531)
    """
    t = result.t
    window = window or (float(t[0]), float(t[-1]))
    m = window_mask(t, window)
    tw = t[m]
    idx, tk = _reaching_setup(result, window)
    out = {}
    for i, c in enumerate(CHANNELS):
        u = result[INPUT_NAMES[i]][m]
        # One estimator of du/dt for every controller, so the rate metrics compare them:
        # the forward difference of the recorded input, i.e. the rate the plant's input
        # had over each saved interval (a central difference would cancel an alternation
        # at the sampling rate; the proposed controller's analytic u' at the samples is a
        # sample of a switching signal and is not used here).
        step = _uniform_step(tw)
        rate = np.diff(u) / step
        out[c] = tracking_metrics(
            tw, result[c][m], result[f"ref_{c}"][m], u, rate, settling_floor=SETTLING_FLOOR[c]
        )
        hf = hf_power(tw, u)
        out[c]["hf_power"] = hf.power
        out[c]["hf_power_fraction"] = hf.fraction
        abs_tol = _ROUNDING * float(np.max(np.abs(u))) / step
        out[c]["udot_sign_changes_per_s"] = sign_changes_per_s(tw[:-1], rate, abs_tol=abs_tol)
        sliding = sliding_signal(result, c)
        if sliding is None or tk.size == 0:
            out[c]["reaching_time"] = float("nan")
        else:
            out[c]["reaching_time"] = float(np.max(reaching_times(t[idx], sliding[idx], tk)))
    return out


def flat_metrics(result: Result, window: tuple[float, float] | None = None) -> dict[str, float]:
    """Every channel and vehicle metric of ``result`` as one flat row:
    ``{"altitude.rmse": ..., "vehicle.peak_rotor_thrust": ...}`` (tables, Parquet).

    Parameters
    ----------
    result : Result
        A run.
    window : (float, float), optional
        ``(t0, t1)``, s; the whole run by default.

    Returns
    -------
    dict of str -> float
        ``"<channel>.<metric>"`` of `channel_metrics`, then ``"vehicle.<metric>"`` of
        `vehicle_metrics`, in their units.

    Examples
    --------
    >>> import quadsmc
    >>> from quadsmc.metrics import flat_metrics
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=2"]))
    >>> row = flat_metrics(r)
    >>> len(row), list(row)[:2], list(row)[-1]
    (58, ['roll.rmse', 'roll.iae'], 'vehicle.min_rotor_thrust')
    """
    row = {f"{c}.{k}": v for c, m in channel_metrics(result, window).items() for k, v in m.items()}
    row.update({f"vehicle.{k}": v for k, v in vehicle_metrics(result, window).items()})
    return row


def jsonable(obj: Any) -> Any:
    """Replace NaN/inf by None (JSON has no NaN) and numpy scalars by floats."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


__all__ = [
    "CHANNEL_COMPARISON_METRICS",
    "COMPARISON_METRICS",
    "HF_CUTOFF_HZ",
    "METRICS",
    "REACHING_FLOOR",
    "REACHING_REL_BAND",
    "SETTLING_FLOOR",
    "SIGN_REL_TOL",
    "TRACKING_METRICS",
    "VEHICLE_METRICS",
    "WELCH_SEGMENT_S",
    "WINDOW_EDGE_S",
    "HFPower",
    "channel_metrics",
    "channel_reaching_times",
    "flat_metrics",
    "hf_power",
    "jsonable",
    "min_rotor_thrust",
    "peak_rotor_thrust",
    "position_metrics",
    "reaching_times",
    "sign_changes_per_s",
    "sliding_signal",
    "tracking_metrics",
    "transient_instants",
    "vehicle_metrics",
    "welch_psd",
    "window_mask",
]
