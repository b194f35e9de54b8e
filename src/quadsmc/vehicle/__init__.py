"""The vehicle: its parameters (`quadsmc.vehicle.params`), the paper's model of eqs. (16)-(20)
(`quadsmc.vehicle.paper_model`), the rigid body (`quadsmc.vehicle.rigid_body`), the rotors
(`quadsmc.vehicle.actuators`), the sensors (`quadsmc.vehicle.sensors`), the wind
(`quadsmc.vehicle.wind`), and their assembly into the plant the engine integrates
(`quadsmc.vehicle.assembly`, whose names ``quadsmc.vehicle.X`` also reach)."""

from quadsmc.core._lazy import forwarding

__getattr__ = forwarding(__name__, "quadsmc.vehicle.assembly")
