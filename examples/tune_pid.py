"""Tune the PID baseline's gains with Optuna on the tuning scenario (a small budget).

Run: ``python examples/tune_pid.py [--out DIR]``; writes ``tune_pid.png``.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from _common import out_dir  # noqa: E402

from quadsmc.core.provenance import provenance  # noqa: E402
from quadsmc.reports.figures import save_figure  # noqa: E402
from quadsmc.scenario.model import load_scenario  # noqa: E402
from quadsmc.studies.tuning import tune  # noqa: E402

out = out_dir(__doc__)
scenario = load_scenario("tuning", ["solver.t_final=10"])
result = tune("pid", scenario, budget=24, seed=0, progress=False)
print(
    f"baseline cost {result.baseline_cost:.3f} -> best {result.best_cost:.3f} "
    f"(trial {result.best_trial})"
)

costs = np.array([t.value for t in result.study.trials if t.value is not None])
fig, ax = plt.subplots(figsize=(7, 3.4), layout="constrained")
ax.plot(costs, "o", ms=3, label="trial cost")
ax.plot(np.minimum.accumulate(costs), label="best so far")
ax.axhline(result.baseline_cost, color="k", ls="--", lw=1, label="default gains")
ax.set_yscale("log")
ax.set_xlabel("trial")
ax.set_ylabel("cost (normalised ITAE + energy + TV)")
ax.set_title("Tuning the PID baseline (Optuna TPE, 24 trials)")
ax.legend()
ax.grid(alpha=0.3)
print(
    "wrote",
    save_figure(
        fig, out / "tune_pid.png", provenance=provenance(scenario) | {"budget": 24, "tuned": "pid"}
    ),
)
