"""Why the controller works: the sliding variables s and sigma reach zero, the adaptive gain
settles, and the Lyapunov function V2 of eq. (47) decreases (roll channel, from its initial offset).

Run: ``python examples/why_it_works.py [--out DIR]``; writes ``why_it_works.png``.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from _common import out_dir  # noqa: E402

import quadsmc  # noqa: E402
from quadsmc.reports.figures import save_figure  # noqa: E402

out = out_dir(__doc__)
# Without disturbances every transient is a reaching phase the proof describes.
scenario = quadsmc.load_scenario(
    "paper", [f"disturbance.{i}.amplitude=0" for i in range(4)] + ["solver.t_final=6"]
)
r = quadsmc.simulate(scenario)
assert r.ok, r.message

fig, axes = plt.subplots(4, 1, figsize=(7, 8), sharex=True, layout="constrained")
axes[0].plot(r.t, r["s_roll"])
axes[0].set_ylabel("s_phi (eq. 29)")
axes[1].plot(r.t, r["sigma_roll"])
axes[1].set_ylabel("sigma_phi (eq. 33)")
axes[2].plot(r.t, r["k_hat_roll"])
axes[2].set_ylabel("k_hat_phi (eq. 42)")
axes[3].plot(r.t, r["V2"])
axes[3].set_ylabel("V2 (eq. 47)")
axes[3].set_xlabel("time (s)")
axes[0].set_title("Sliding variables, adaptive gain and Lyapunov function (no disturbance)")
for ax in axes:
    ax.grid(alpha=0.3)
print(
    f"|sigma_phi| at the end: {abs(r['sigma_altitude'][-1]):.2e}; "
    f"V2 from {r['V2'][0]:.3g} to {r['V2'][-1]:.3g}"
)
print("wrote", save_figure(fig, out / "why_it_works.png", provenance=r.provenance))
