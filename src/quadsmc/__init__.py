"""quadsmc: adaptive second-order terminal backstepping sliding-mode control of quadrotors.

The public API: load a scenario, simulate it, compute metrics.

>>> import quadsmc
>>> result = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=2"]))
>>> result.status
'ok'
"""

from .controllers import (ASOTBSMC, CONTROLLERS, PID, AdaptiveSlidingMode, Backstepping,
                          BoundaryLayerSlidingMode, IntegralBackstepping, SlidingMode,
                          SuperTwisting)
from .engine import simulate, simulate_batch
from .metrics import channel_metrics
from .params import PAPER_2015, PlantParams
from .provenance import package_version as _pv
from .results import Result
from .scenario import ConfigError, Scenario, SolverSettings, builtin_scenarios, load_scenario

__version__ = _pv()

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
    "SlidingMode",
    "SuperTwisting",
    "SolverSettings",
    "builtin_scenarios",
    "channel_metrics",
    "load_scenario",
    "simulate",
    "simulate_batch",
]
