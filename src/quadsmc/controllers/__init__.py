"""Controllers behind one interface (:class:`quadsmc.controllers.base.Controller`)."""

from .asotbsmc import ASOTBSMC
from .base import Controller

#: Registry: scenario ``controller.kind`` -> controller class.
CONTROLLERS = {ASOTBSMC.name: ASOTBSMC}

__all__ = ["ASOTBSMC", "CONTROLLERS", "Controller"]
