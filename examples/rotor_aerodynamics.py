"""What each rotor aerodynamics option changes (docs/realistic.md, "Rotor drag and blade
flapping"): `gust` (hover in lateral wind) and `figure-eight` (the position loop at up to
0.9 m/s) on the realistic vehicle, with each option of `quadsmc.vehicle.aerodynamics`
turned on alone, measured on this commit.

    python examples/rotor_aerodynamics.py          # prints the Markdown tables

The coefficients are `quadsmc.reports.realistic.AERODYNAMICS`'s (RotorPy's Hummingbird
rotor drag; a 0.01 rad per m/s disc tilt with hubs 5 cm above the centre of mass).
"""

from __future__ import annotations

import numpy as np

import quadsmc
from quadsmc.metrics.formulas import channel_metrics
from quadsmc.reports.realistic import AERODYNAMICS

OPTIONS = {"none": []} | {
    ", ".join(on): [f"dynamics.{x}" for x in on] for field, on in AERODYNAMICS.items()
}
OPTIONS["all three"] = [o for v in list(OPTIONS.values())[1:] for o in v]


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def table(name: str, window: tuple) -> list[str]:
    runs = quadsmc.simulate_batch(
        [quadsmc.load_scenario(name, extra) for extra in OPTIONS.values()]
    )
    m = (runs[0].t >= window[0]) & (runs[0].t < window[1])
    lines = [
        f"`{name}`, [{window[0]:g}, {window[1]:g}) s:",
        "",
        "| option | status | altitude RMSE (m) | roll RMSE (rad) | pitch RMSE (rad) "
        "| horizontal error RMS (m) | mean rotor thrust (N) |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, r in zip(OPTIONS, runs):
        c = channel_metrics(r, window)
        # gust has no position loop: its horizontal error is the drift from the start
        ref = {a: r[f"ref_{a}"][m] if f"ref_{a}" in r.signals else 0.0 for a in "xy"}
        horizontal = np.hypot(r["x"][m] - ref["x"], r["y"][m] - ref["y"])
        thrust = sum(r[f"thrust_{j}"][m] for j in range(1, 5)) / 4
        lines.append(
            f"| {label} | {r.status} | {c['altitude']['rmse']:.4g} | {c['roll']['rmse']:.3e} "
            f"| {c['pitch']['rmse']:.3e} | {_rms(horizontal):.4g} | {np.mean(thrust):.4g} |"
        )
    return lines + [""]


if __name__ == "__main__":
    for name, window in (("gust", (4.0, 20.0)), ("figure-eight", (5.0, 50.0))):
        print("\n".join(table(name, window)))
