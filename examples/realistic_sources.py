"""The trade-off table of docs/realistic.md: paper-realistic under each acceleration source
and each response of eq. (42) to the thrust bounds, measured on this commit.

    python examples/realistic_sources.py          # prints the Markdown table

Columns: the run's status and where it ended; altitude and roll RMSE while the roll
sinusoid runs at 10 m (10-20 s) and back at 0 m (37-40 s); the RMS error of the
acceleration the controller used against the true one at 10-20 s (noise and lag
together: what the source costs against assumption A1); the largest k_hat_4; how soon the
thrust leaves its bounds after d_z ends (30 s); the thrust's total variation over 31-40 s.
"""

from __future__ import annotations

import numpy as np

import quadsmc
from quadsmc.metrics.rotors import thrust_leaves_bounds_after, thrust_variation

RUNS = (
    ("observer", "freeze", []),
    ("observer", "integrate", []),
    ("observer", "freeze", ["controller.adaptation_law=leakage"]),
    ("measured", "freeze", []),
    ("measured", "integrate", []),
    ("nominal", "freeze", []),
    ("estimated", "freeze", []),
    ("estimated", "freeze", ["controller.differentiator_lipschitz=[1000, 1000, 1000, 500]"]),
    (
        "accelerometer",
        "freeze",
        [
            "sensors.accelerometer=true",
            "sensors.accelerometer_noise=[0.1, 0.1, 0.1]",
            "controller.differentiator_lipschitz=[1000, 1000, 1000, 500]",
        ],
    ),
)


def _rmse(r, name, a, b):
    m = (r.t >= a) & (r.t < b)
    if r.t[-1] < b - 1e-9:
        return float("nan")
    return float(np.sqrt(np.mean((r[name][m] - r[f"ref_{name}"][m]) ** 2)))


def _accel_error(r, a=10.0, b=20.0):
    """RMS of the used minus the true channel acceleration (altitude, roll) on [a, b)."""
    m = (r.t >= a) & (r.t < b)
    out = []
    for ch in ("altitude", "roll"):
        true = np.gradient(r[f"{ch}_rate"], r.t)  # the vehicle's true rate
        out.append(float(np.sqrt(np.mean((r[f"accel_used_{ch}"][m] - true[m]) ** 2))))
    return out


def row(source, saturation, extra):
    sc = quadsmc.load_scenario(
        "paper-realistic",
        [
            f"controller.acceleration_source={source}",
            f"controller.adaptation_saturation={saturation}",
            *extra,
        ],
    )
    r = quadsmc.simulate(sc)
    ez, er = _accel_error(r)
    note = " (Lipschitz 1000)" if any("lipschitz" in e for e in extra) else ""
    if any("leakage" in e for e in extra):
        note = ", `leakage` law (E11)"
    return [
        f"`{source}`{note}",
        f"`{saturation}`",
        r.status if r.ok else f"{r.status} at {r.t[-1]:.1f} s",
        f"{1e3 * _rmse(r, 'altitude', 10, 20):.2f} mm",
        f"{_rmse(r, 'roll', 10, 20):.2e}",
        f"{100 * _rmse(r, 'altitude', 37, 40):.1f} cm",
        f"{ez:.3g} / {er:.3g}",
        f"{np.max(r['k_hat_altitude']):.0f}",
        f"{thrust_leaves_bounds_after(r, 30.0):.3f} s" if r.ok else "-",
        f"{thrust_variation(r, (31.0, 40.0)):.0f}" if r.ok else "-",
    ]


HEADER = [
    "source",
    "eq. (42) at bounds",
    "status",
    "altitude RMSE 10-20 s",
    "roll RMSE 10-20 s (rad)",
    "altitude RMSE 37-40 s",
    "acceleration error 10-20 s, z / roll (m/s^2, rad/s^2)",
    "largest k_hat_4",
    "thrust off its bounds after 30 s",
    "thrust variation 31-40 s (N/s)",
]


if __name__ == "__main__":
    rows = [row(*r) for r in RUNS]
    print("| " + " | ".join(HEADER) + " |")
    print("|" + "---|" * len(HEADER))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print(f"\nquadsmc {quadsmc.__version__}")
