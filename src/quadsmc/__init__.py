"""quadsmc: adaptive second-order terminal backstepping sliding-mode control of quadrotors.

The public API: load a scenario, simulate it, compute metrics.

>>> import quadsmc
>>> result = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=2"]))
>>> result.status
'ok'
"""

from quadsmc import _compat
from quadsmc.controllers import (
    ASOTBSMC,
    CONTROLLERS,
    PID,
    AdaptiveSlidingMode,
    Backstepping,
    BoundaryLayerSlidingMode,
    IntegralBackstepping,
    SlidingMode,
    SuperTwisting,
)
from quadsmc.core.provenance import package_version as _pv
from quadsmc.metrics.formulas import channel_metrics
from quadsmc.scenario.model import (
    ConfigError,
    Scenario,
    SolverSettings,
    builtin_scenarios,
    load_scenario,
)
from quadsmc.sim.engine import simulate, simulate_batch
from quadsmc.sim.result import Result
from quadsmc.sim.status import Status
from quadsmc.vehicle.params import PAPER_2015, PlantParams

__version__ = _pv()
_compat.install()  # the 0.x module names (quadsmc.kernel, quadsmc.engine, ...) keep working


def __getattr__(name: str):
    # ``quadsmc.engine`` and the other 0.x module names as attributes of the package
    module = _compat.old_name(name)
    if module is None:
        raise AttributeError(f"module 'quadsmc' has no attribute {name!r}")
    return module


__all__ = [
    "ASOTBSMC",
    "AdaptiveSlidingMode",
    "Backstepping",
    "BoundaryLayerSlidingMode",
    "CONTROLLERS",
    "ConfigError",
    "PAPER_2015",
    "PID",
    "IntegralBackstepping",
    "PlantParams",
    "Result",
    "Scenario",
    "Status",
    "SlidingMode",
    "SuperTwisting",
    "SolverSettings",
    "builtin_scenarios",
    "channel_metrics",
    "load_scenario",
    "simulate",
    "simulate_batch",
]
