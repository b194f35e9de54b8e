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
fig.get_layout_engine().set(rect=(0.0, 0.03, 1.0, 0.97))  # the bottom strip: the footer
rows = [
    ("s_roll", "$s_\\phi$ (eq. 29)"),
    ("sigma_roll", "$\\sigma_\\phi$ (eq. 33)"),
    ("k_hat_roll", "$\\hat{k}_\\phi$ (eq. 42)"),
    ("V2", "$V_2$ (eq. 47)"),
]
for ax, (name, label) in zip(axes, rows):
    ax.plot(r.t, r[name])
    # the unit of each signal as quadsmc declares it; V2 sums terms of several units
    ax.set_ylabel(f"{label} ({r.units.get(name, 'mixed units')})")
    ax.grid(alpha=0.3)
axes[3].set_xlabel("time (s)")
axes[0].set_title("Sliding variables, adaptive gain and Lyapunov function (no disturbance)")
fig.text(
    0.01,
    0.002,
    f"quadsmc {r.provenance['version']} @ {r.provenance['git_commit'][:10]} · scenario "
    f"{r.scenario.name} (disturbances off, 6 s) · seed {r.scenario.seed}",
    fontsize=7,
    color="#555555",
)
print(
    f"|sigma_phi| at the end: {abs(r['sigma_roll'][-1]):.2e} rad/s^2; "
    f"V2 from {r['V2'][0]:.3g} to {r['V2'][-1]:.3g}"
)
print("wrote", save_figure(fig, out / "why_it_works.png", provenance=r.provenance))
