"""Reproduce the paper's altitude and roll tracking (Figs. 1 and 5) in a few lines.

Run: ``python examples/reproduce_paper.py [--out DIR]``; writes ``reproduce_paper.png``.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from _common import out_dir  # noqa: E402

import quadsmc  # noqa: E402
from quadsmc.reports.figures import save_figure  # noqa: E402

out = out_dir(__doc__)
result = quadsmc.simulate(quadsmc.load_scenario("paper"))
assert result.ok, result.message
metrics = quadsmc.channel_metrics(result, (20.0, 30.0))
print(
    f"altitude RMSE 20-30 s: {metrics['altitude']['rmse']:.4f} m; "
    f"roll RMSE: {metrics['roll']['rmse']:.2e} rad"
)

fig, (ax_z, ax_phi) = plt.subplots(2, 1, figsize=(7, 5), sharex=True, layout="constrained")
ax_z.plot(result.t, result["altitude"], label="altitude z")
ax_z.plot(result.t, result["ref_altitude"], "--", label="reference")
ax_z.set_ylabel("altitude (m)")
ax_z.set_title("quadsmc reproduces the paper: altitude (Fig. 1) and roll (Fig. 5)")
ax_phi.plot(result.t, result["roll"], label="roll phi")
ax_phi.plot(result.t, result["ref_roll"], "--", label="reference")
ax_phi.set_ylabel("roll (rad)")
ax_phi.set_xlabel("time (s)")
for ax in (ax_z, ax_phi):
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
print("wrote", save_figure(fig, out / "reproduce_paper.png", provenance=result.provenance))
