"""The paper's claims (NOTES item 19) as measurable statements about a result.

Each claim returns the number that decides it, the threshold, and whether this run shows it.
Windows come from the scenario (the altitude disturbance's interval, the roll reference's
interval), so the same claims apply to variants of the paper scenario.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .metrics import window_mask

#: Thresholds of the acceptance checks (issue "The paper, end to end").
ALTITUDE_RMSE_MAX = 0.05  # m, while d_z acts
ROLL_RMSE_MAX = 0.005  # rad, over the roll manoeuvre
ATTITUDE_RMSE_MAX = 0.005  # rad, pitch and yaw after the initial transient
RATE_RMSE_MAX = 0.01  # rad/s, rate minus its desired value mu (eq. 28)
CHATTER_MAX = 0.01  # RMS of the input's high-frequency part / the input's range
K_DRIFT_MAX = 0.05  # relative growth of k_hat_1..3 over the last quarter of the run
SMOOTHING_S = 0.025  # moving-average length that separates "high frequency", s


@dataclass(frozen=True)
class Claim:
    figure: str
    statement: str
    measure: str
    value: float
    threshold: str
    holds: bool


def _interval(terms, channel):
    spans = [(d.t_start, d.t_end) for d in terms if d.channel == channel and d.amplitude != 0
             and np.isfinite(d.t_start) and np.isfinite(d.t_end)]
    if not spans:
        return None
    return min(s for s, _ in spans), max(e for _, e in spans)


def _rmse(result, signal, ref, window):
    m = window_mask(result.t, window)
    return float(np.sqrt(np.mean((result[signal][m] - result[ref][m]) ** 2)))


def chattering_ratio(t, u, full_range, smoothing=SMOOTHING_S) -> float:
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


def evaluate_claims(result) -> list:
    """Check each caption claim of the paper on ``result`` (see module docstring).

    Claims about internals a controller does not have (k_hat, mu for a PID) are left out,
    so a baseline is judged on the claims that apply to it."""
    s = result.scenario
    adaptive = "k_hat_altitude" in result.signals
    backstepping = "z1_pitch" in result.signals
    t_end = float(result.t[-1])
    claims = []
    dist = _interval(s.disturbances, "altitude")
    roll_ref = [r for r in s.reference if r.channel == "roll" and r.kind == "sinusoid"]
    settle = min(5.0, 0.25 * t_end)

    if dist and dist[1] <= t_end:
        rm = _rmse(result, "altitude", "ref_altitude", dist)
        claims.append(Claim("Fig. 1", "altitude tracking is robust to the disturbance d_z",
                            f"altitude RMSE over {dist[0]:g}-{dist[1]:g} s (m)", rm,
                            f"<= {ALTITUDE_RMSE_MAX}", rm <= ALTITUDE_RMSE_MAX))
        if adaptive:
            k = result["k_hat_altitude"][window_mask(result.t, dist)]
            growth = float(k[-1] - k[0])
            claims.append(Claim("Fig. 2", "k_hat_4 grows while the disturbance acts",
                                f"k_hat_4({dist[1]:g} s) - k_hat_4({dist[0]:g} s)", growth,
                                "> 0", growth > 0))
        late = (dist[0] + 0.25 * (dist[1] - dist[0]), dist[1])
        early = (dist[0], late[0])
        e_late = float(np.max(np.abs(result["e_altitude"][window_mask(result.t, late)])))
        e_early = float(np.max(np.abs(result["e_altitude"][window_mask(result.t, early)])))
        claims.append(Claim("Fig. 2", "the disturbance is then compensated (the error after "
                            "adaptation is below the error at onset)",
                            f"max|e_z| over {late[0]:g}-{late[1]:g} s / over "
                            f"{early[0]:g}-{early[1]:g} s", e_late / max(e_early, 1e-15),
                            "< 1", e_late < e_early))
    calm = (settle, t_end)
    for fig, channels in (("Fig. 3", ("roll_torque", "pitch_torque", "yaw_torque")),
                          ("Fig. 4", ("thrust",))):
        m = window_mask(result.t, calm)
        worst = max(chattering_ratio(result.t[m], result[c][m], float(np.ptp(result[c])))
                    for c in channels)
        claims.append(Claim(fig, "the control input is free of chattering",
                            f"largest RMS of the input's part above ~{1 / SMOOTHING_S:g} Hz "
                            f"relative to its range ({', '.join(channels)}; "
                            f"{calm[0]:g}-{calm[1]:g} s)", worst,
                            f"<= {CHATTER_MAX}", worst <= CHATTER_MAX))
    worst_att = max(_rmse(result, c, f"ref_{c}", calm) for c in ("pitch", "yaw"))
    claims.append(Claim("Fig. 5", "pitch and yaw converge and track their references",
                        f"largest RMSE of pitch, yaw over {calm[0]:g}-{calm[1]:g} s (rad)",
                        worst_att, f"<= {ATTITUDE_RMSE_MAX}", worst_att <= ATTITUDE_RMSE_MAX))
    if roll_ref:
        w = (roll_ref[0].t_start + 3.0, min(roll_ref[0].t_end, t_end))
        if w[1] > w[0]:
            rm = _rmse(result, "roll", "ref_roll", w)
            claims.append(Claim("Fig. 6", "roll tracks its sinusoidal reference",
                                f"roll RMSE over {w[0]:g}-{w[1]:g} s (rad)", rm,
                                f"<= {ROLL_RMSE_MAX}", rm <= ROLL_RMSE_MAX))
    last = (0.75 * t_end, t_end)
    m = window_mask(result.t, last)
    if adaptive:
        drift = max(float((result[f"k_hat_{c}"][m][-1] - result[f"k_hat_{c}"][m][0])
                          / max(result[f"k_hat_{c}"][m][0], 1e-12))
                    for c in ("roll", "pitch", "yaw"))
        claims.append(Claim("Fig. 7", "k_hat_1..3 settle (bounded estimates)",
                            f"largest relative growth of k_hat_1..3 over {last[0]:g}-{last[1]:g}"
                            " s", drift, f"<= {K_DRIFT_MAX}", drift <= K_DRIFT_MAX))
    if not backstepping:
        return claims
    worst_rate = max(float(np.sqrt(np.mean(result[f"z1_{c}"][window_mask(result.t, calm)] ** 2)))
                     for c in ("pitch", "yaw"))
    claims.append(Claim("Fig. 8", "pitch and yaw rates track their desired values mu (eq. 28)",
                        f"largest RMSE of rate - mu for pitch, yaw over {calm[0]:g}-{calm[1]:g} s"
                        " (rad/s)", worst_rate, f"<= {RATE_RMSE_MAX}",
                        worst_rate <= RATE_RMSE_MAX))
    return claims
