"""Controllers behind one interface (:class:`quadsmc.controllers.base.Controller`)."""

from .asotbsmc import ASOTBSMC
from .base import Controller
from .pid import PID

#: Registry: scenario ``controller.kind`` -> controller class.
CONTROLLERS = {ASOTBSMC.name: ASOTBSMC, PID.name: PID}

__all__ = ["ASOTBSMC", "CONTROLLERS", "Controller", "PID"]
