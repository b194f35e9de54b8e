"""Fly a figure-eight on the realistic plant (rigid body, rotor limits and lag, sensor noise,
500 Hz control) with the position loop around the paper's controller.

Run: ``python examples/figure_eight.py [--out DIR]``; writes ``figure_eight.png``.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from _common import out_dir  # noqa: E402

import quadsmc  # noqa: E402
from quadsmc.reports.figures import save_figure  # noqa: E402

out = out_dir(__doc__)
r = quadsmc.simulate(quadsmc.load_scenario("figure-eight"))
assert r.ok, r.message
err = np.hypot(r["x"] - r["ref_x"], r["y"] - r["ref_y"])
print(f"horizontal position error: RMSE {np.sqrt(np.mean(err**2)):.3f} m, max {err.max():.3f} m")

fig, (ax_xy, ax_e) = plt.subplots(
    1, 2, figsize=(9, 3.8), layout="constrained", width_ratios=(1.4, 1)
)
ax_xy.plot(r["ref_x"], r["ref_y"], "k--", lw=1, label="reference")
ax_xy.plot(r["x"], r["y"], lw=1.2, label="flown")
ax_xy.set_aspect("equal")
ax_xy.set_xlabel("x (m)")
ax_xy.set_ylabel("y (m)")
ax_xy.set_title("figure-eight on the realistic plant")
ax_xy.legend(fontsize=8)
ax_e.plot(r.t, err)
ax_e.set_xlabel("time (s)")
ax_e.set_ylabel("horizontal error (m)")
for ax in (ax_xy, ax_e):
    ax.grid(alpha=0.3)
print("wrote", save_figure(fig, out / "figure_eight.png", provenance=r.provenance))
