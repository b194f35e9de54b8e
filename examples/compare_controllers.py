"""Compare the proposed controller with three baselines on the paper scenario.

Run: ``python examples/compare_controllers.py [--out DIR]``; writes
``compare_controllers.png`` and ``compare_table.md``.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from _common import out_dir  # noqa: E402

import quadsmc  # noqa: E402
from quadsmc.core.provenance import provenance  # noqa: E402
from quadsmc.reports.figures import save_figure  # noqa: E402
from quadsmc.studies.comparison import compare  # noqa: E402

out = out_dir(__doc__)
scenario = quadsmc.load_scenario("paper")
names = ["asotbsmc", "pid", "smc_boundary_layer", "super_twisting"]
comp = compare(scenario, names, window=(20.0, 30.0))

columns = ["altitude.rmse", "altitude.control_tv", "roll.rmse"]
lines = ["| controller | " + " | ".join(columns) + " |", "|---" * (len(columns) + 1) + "|"]
for row in comp.rows:
    lines.append(
        f"| {row['controller']} | " + " | ".join(f"{float(row[c]):.3g}" for c in columns) + " |"
    )
table = "\n".join(lines) + "\n"
(out / "compare_table.md").write_text(table)
print(table)

fig, ax = plt.subplots(figsize=(7, 3.6), layout="constrained")
for name in names:
    r = comp.result(name)
    ax.plot(r.t, r["altitude"] - r["ref_altitude"], label=name, lw=1)
ax.set_xlim(20.0, 30.0)
ax.set_ylim(-0.05, 0.05)
ax.set_xlabel("time (s)")
ax.set_ylabel("altitude error (m)")
ax.set_title("Altitude error under d_z (eq. 63), window 20-30 s")
ax.legend(ncol=2, fontsize=8)
ax.grid(alpha=0.3)
print(
    "wrote",
    save_figure(
        fig,
        out / "compare_controllers.png",
        provenance=provenance(scenario) | {"controllers": names},
    ),
)
