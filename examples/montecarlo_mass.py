"""A Monte Carlo study: the vehicle's mass drawn within +-20 % of nominal, 48 runs each for
the proposed controller and PID; altitude RMSE against the sampled mass.

Run: ``python examples/montecarlo_mass.py [--out DIR]``; writes ``montecarlo_mass.png``
(the study itself goes to ``out/examples/montecarlo_mass_study``; a rerun resumes it).
"""

import shutil

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from _common import WORK, out_dir  # noqa: E402

from quadsmc import ConfigError  # noqa: E402
from quadsmc.core.provenance import provenance  # noqa: E402
from quadsmc.reports.figures import save_figure  # noqa: E402
from quadsmc.scenario.model import load_scenario  # noqa: E402
from quadsmc.studies.montecarlo import Study, load_study, parse_vary, run_study  # noqa: E402

out = out_dir(__doc__)
scenario = load_scenario("paper", ["solver.t_final=25"])
study = Study(
    scenario,
    varies=(parse_vary("plant.mass=±20%"),),
    runs=48,
    controllers=("asotbsmc", "pid"),
    seed=2015,
    chunk=16,
    window=(20.0, 25.0),
)
store = WORK / "montecarlo_mass_study"
try:
    run_study(study, store, progress=False)
except ConfigError:  # a store left by other settings (or another version): start afresh
    shutil.rmtree(store)
    run_study(study, store, progress=False)
df = load_study(store)

fig, ax = plt.subplots(figsize=(7, 3.6), layout="constrained")
for name, g in df.groupby("controller"):
    ok = g[g["status"] == "ok"]
    ax.semilogy(ok["vary.plant.mass"], ok["altitude.rmse"], "o", ms=4, label=name)
    print(
        f"{name}: {len(ok)}/{len(g)} ok, median altitude RMSE {ok['altitude.rmse'].median():.3g} m"
    )
ax.set_xlabel("vehicle mass (kg)")
ax.set_ylabel("altitude RMSE 20-25 s (m)")
ax.set_title("Monte Carlo: mass within ±20 %, 48 runs per controller")
ax.legend()
ax.grid(alpha=0.3)
print(
    "wrote",
    save_figure(
        fig,
        out / "montecarlo_mass.png",
        provenance=provenance(scenario) | {"seed": 2015, "runs": 48},
    ),
)
