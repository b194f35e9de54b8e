"""What the claims measure on a run: tracking errors over a window, the input's chattering
against the same design switching in u, and the sliding band of the theory (the
uncertainty's rate D_i, the band's feed of eq. (42), the first layer's bound); and the
windows, from the scenario (its d_z interval, the start of the calm part).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, cast

import numpy as np

from quadsmc.metrics.formulas import hf_power, window_mask

if TYPE_CHECKING:
    from quadsmc.controllers import ASOTBSMC
    from quadsmc.scenario.model import Scenario
    from quadsmc.sim.result import Result

#: Moving-average length that separates the input's "high frequency" part, s.
SMOOTHING_S = 0.025
#: Samples next to a disturbance's switching instant left out of its rate, D_i.
_JUMP_SAMPLES = 2


def _rmse(result, signal, ref, window):
    m = window_mask(result.t, window)
    return float(np.sqrt(np.mean((result[signal][m] - result[ref][m]) ** 2)))


def _rms(result, signal, window):
    m = window_mask(result.t, window)
    return float(np.sqrt(np.mean(result[signal][m] ** 2)))


def chattering_ratio(
    t: np.ndarray, u: np.ndarray, full_range: float, smoothing: float = SMOOTHING_S
) -> float:
    """RMS of what a moving average of length ``smoothing`` (s) removes from ``u``, relative
    to ``full_range`` (the input's range over the run): about 0 for a smooth input, of order
    0.1-1 for a chattering one. A relative total variation would mislead for an input that
    is almost constant, whose variation is all numerical ripple of negligible amplitude."""
    dt = float(np.median(np.diff(t)))
    n = max(3, int(round(smoothing / dt)) | 1)
    if u.size <= 2 * n or full_range <= 0:
        return float("nan")
    smooth = np.convolve(u, np.ones(n) / n, mode="same")
    hf = (u - smooth)[n:-n]
    return float(np.sqrt(np.mean(hf * hf)) / full_range)


def chattering_against(
    result: Result, switching: Result, channels: Iterable[str], window: tuple[float, float]
) -> float:
    """The largest ratio, over ``channels``, of the input's power above the cutoff
    (`quadsmc.metrics.hf_power`, Welch) in ``window`` to that of ``switching`` (the same
    design switching in u itself); channels on which ``switching`` has no power above the
    cutoff beyond rounding (it does not switch there) are left out; 0 when none is left."""
    m = window_mask(result.t, window)
    ms = window_mask(switching.t, window)
    ratios = []
    for c in channels:
        ref = hf_power(switching.t[ms], switching[c][ms]).power
        scale = float(np.ptp(switching[c][ms])) or 1.0
        if ref > (1e-6 * scale) ** 2:
            ratios.append(hf_power(result.t[m], result[c][m]).power / ref)
    return max(ratios, default=0.0)


def _disturbance_rate(result, channel, window) -> float:
    """D_i: the largest rate of the channel's uncertainty and disturbance, Delta f_i + d_i,
    over ``window`` (finite differences of the recorded signal, the samples next to a
    switching instant of a disturbance left out: a jump has no finite rate)."""
    t = result.t
    d = result[f"dist_{channel}"]
    ok = window_mask(t, window)
    ok = ok[:-1] & ok[1:]
    for term in result.scenario.disturbances:
        for edge in (term.t_start, term.t_end):
            if math.isfinite(edge):
                k = int(np.searchsorted(t, edge))
                ok[max(k - _JUMP_SAMPLES, 0) : k + _JUMP_SAMPLES] = False
    if not ok.any():
        return 0.0
    return float(np.max(np.abs(np.diff(d) / np.diff(t))[ok]))


def adaptation_feed(result: Result, channel: str, window: tuple[float, float]) -> float:
    """What eq. (42) can add to k_hat_i over ``window`` while sigma_i stays in the sliding
    band of the controller's step h (`controller_step`): v_i h (max k_hat_i + D_i)
    (t1 - t0) (module docstring)."""
    i = ("roll", "pitch", "yaw", "altitude").index(channel)
    ctrl = cast("ASOTBSMC", result.scenario.controller)  # the one with k_hat
    k = result[f"k_hat_{channel}"][window_mask(result.t, window)]
    return (
        ctrl.adaptation_rate[i]
        * controller_step(result.scenario)
        * (float(k.max()) + _disturbance_rate(result, channel, window))
        * (window[1] - window[0])
    )


def controller_step(scenario: Scenario) -> float:
    """The step h at which the controller's sgn() and states advance, s: the RK4 step, or
    with sampled control (``[control] rate``) its sample period."""
    every, _ = scenario.control.steps(scenario.solver.dt)
    return scenario.solver.dt * max(1, every)


def _ratio(a, b) -> float:
    """a / b, with 0 / 0 = 0 (no growth where nothing feeds it) and a / 0 = inf."""
    if b > 0:
        return a / b
    return 0.0 if a <= 0 else float("inf")


def rate_error_ratio(result: Result, channel: str, window: tuple[float, float]) -> float:
    """RMS of z1 = x2 - mu over ``window`` relative to 2 h (k_hat + D) / eta: once sigma is in
    its band B = h (k_hat + D) and s in its own, s' = sigma - beta phi(s) stays within 2 B,
    and z1' = -eta z1 + s' (eq. 33) keeps |z1| within 2 B / eta."""
    i = ("roll", "pitch", "yaw", "altitude").index(channel)
    m = window_mask(result.t, window)
    band = controller_step(result.scenario) * (
        float(result[f"k_hat_{channel}"][m].max()) + _disturbance_rate(result, channel, window)
    )
    bound = 2.0 * band / cast("ASOTBSMC", result.scenario.controller).eta[i]
    return _rms(result, f"z1_{channel}", window) / bound if bound > 0 else float("inf")


def _growth(result, channel, window):
    k = result[f"k_hat_{channel}"][window_mask(result.t, window)]
    return float(k[-1] - k[0])


def disturbance_interval(
    scenario: Scenario, channel: str = "altitude"
) -> tuple[float, float] | None:
    """[t0, t1) spanning the scenario's disturbance terms on ``channel`` with a finite
    interval and a nonzero amplitude (the paper's d_z: (20.0, 30.0)), or None.

    Examples
    --------
    >>> import quadsmc
    >>> disturbance_interval(quadsmc.load_scenario("paper"))
    (20.0, 30.0)
    >>> disturbance_interval(quadsmc.load_scenario("no_disturbance")) is None
    True
    """
    spans = [
        (d.t_start, d.t_end)
        for d in scenario.disturbances
        if d.channel == channel
        and d.amplitude != 0
        and np.isfinite(d.t_start)
        and np.isfinite(d.t_end)
    ]
    if not spans:
        return None
    return min(s for s, _ in spans), max(e for _, e in spans)


def calm_start(scenario: Scenario) -> float:
    """Start of the claims' calm windows, s: the first reference or disturbance event after
    the start (the initial reaching is over by then in the paper scenario: sigma reaches in
    about 3 s, s within eq. (36)'s 3.7 s after), else a quarter of the run."""
    t0, t1 = scenario.solver.t_start, scenario.solver.t_final
    events = [r.t_start for r in scenario.reference if r.kind != "constant"]
    events += [d.t_start for d in scenario.disturbances if d.amplitude != 0]
    events = [e for e in events if math.isfinite(e) and t0 + 1.0 < e < t1]
    return min(events) if events else t0 + 0.25 * (t1 - t0)
