"""Controllers behind one interface (`quadsmc.controllers.base.Controller`)."""

from typing import Any

from quadsmc.controllers import registry
from quadsmc.controllers.adaptive_smc import AdaptiveSlidingMode
from quadsmc.controllers.asotbsmc import ASOTBSMC
from quadsmc.controllers.backstepping import Backstepping, IntegralBackstepping
from quadsmc.controllers.base import Controller
from quadsmc.controllers.pid import PID
from quadsmc.controllers.smc import BoundaryLayerSlidingMode, SlidingMode
from quadsmc.controllers.supertwisting import SuperTwisting

#: Scenario ``controller.kind`` -> controller class, from the registry's laws.
CONTROLLERS: dict[str, Any] = registry.CONTROLLERS

__all__ = [
    "ASOTBSMC",
    "AdaptiveSlidingMode",
    "Backstepping",
    "BoundaryLayerSlidingMode",
    "CONTROLLERS",
    "Controller",
    "IntegralBackstepping",
    "PID",
    "SlidingMode",
    "SuperTwisting",
]
