"""Controllers behind one interface (`quadsmc.controllers.base.Controller`)."""

from .adaptive_smc import AdaptiveSlidingMode
from .asotbsmc import ASOTBSMC
from .backstepping import Backstepping, IntegralBackstepping
from .base import Controller
from .pid import PID
from .smc import BoundaryLayerSlidingMode, SlidingMode
from .supertwisting import SuperTwisting

#: Registry: scenario ``controller.kind`` -> controller class.
CONTROLLERS = {c.name: c for c in (ASOTBSMC, PID, Backstepping, IntegralBackstepping,
                                   SlidingMode, BoundaryLayerSlidingMode, SuperTwisting,
                                   AdaptiveSlidingMode)}

__all__ = ["ASOTBSMC", "AdaptiveSlidingMode", "Backstepping", "BoundaryLayerSlidingMode",
           "CONTROLLERS", "Controller", "IntegralBackstepping", "PID", "SlidingMode",
           "SuperTwisting"]
