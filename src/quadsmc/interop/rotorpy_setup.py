"""What a RotorPy flight's controller is built from: the named gain sets (`TUNINGS`),
RotorPy's vehicles by name (`ROTORPY_VEHICLES`), and the quadsmc controller and position
loop made from names and field overrides (`make_controller`, `make_position`), validated as
a scenario's ``[controller]`` and ``[position]`` tables are.

`quadsmc.interop.rotorpy_adapter.RotorPyController` flies them; RotorPy itself (an optional
dependency, ``pip install rotorpy``) is imported here only to look a vehicle up by name.
"""

from __future__ import annotations

import importlib
from dataclasses import replace
from types import ModuleType
from typing import Any

from quadsmc.controllers import CONTROLLERS
from quadsmc.controllers.base import Controller
from quadsmc.controllers.position import Position
from quadsmc.core.schema import ConfigError, check_section
from quadsmc.scenario.specs import POSITION_SPECS

#: Named gain sets (the ``tuning`` option): controller fields per controller kind, and the
#: position loop's fields. ``paper``: the paper's Section 5 gains and quadsmc's
#: position-loop defaults, unchanged. ``crazyflie``: ``rotorpy``'s position loop with gains
#: for slow motors (below). ``rotorpy``: two changes for RotorPy's trajectories.
#: (1) The gains of docs/gains.md's procedure for RotorPy's 100 Hz default rate: the
#: first-layer rate eta = 20 1/s = 0.2 / T (forward Euler accurate at the control period
#: T = 10 ms), so an error bandwidth omega_e = eta / 4 = 5 rad/s per channel, placed by
#: alpha = 2 omega_e = 10 and eq. (28)'s zeta gain kappa = omega_e^2 = 25 (both poles at
#: -5 rad/s; the paper's kappa = 1 with its roll alpha = 10 leaves a pole at -0.1 rad/s,
#: and its pitch eta = 2 let pitch lag the tilt commands of the position loop ten times
#: behind roll). (2) The position loop is critically damped at 2 rad/s (kp = 4, kd = 4) with a
#: 20 rad/s command filter: quadsmc's defaults (1 rad/s, 8 rad/s) suit its 20 s
#: figure-eight, but at the 1.26 rad/s of RotorPy's default circle the 8 rad/s fourth-order
#: filter alone delays the tilt command by 4 atan(1.26/8) = 0.62 rad (at 20 rad/s, 0.25 rad).
#: The position loop of the ``rotorpy`` and ``crazyflie`` tunings: critically damped at
#: 2 rad/s with a 20 rad/s command filter (see `TUNINGS`).
ROTORPY_POSITION = {"proportional": (4.0, 4.0), "derivative": (4.0, 4.0), "filter_bandwidth": 20.0}

TUNINGS: dict[str, dict] = {
    "paper": {"controller": {}, "position": {}},
    "rotorpy": {
        "controller": {
            "asotbsmc": {
                "alpha": (10.0, 10.0, 10.0, 10.0),
                "zeta_gain": (25.0, 25.0, 25.0, 25.0),
                "eta": (20.0, 20.0, 20.0, 20.0),
            }
        },
        "position": ROTORPY_POSITION,
    },
    # the same procedure for the Crazyflie's 72 ms motors (omega_e <= 1 / (5 tau_m)), at
    # 500 Hz: the gains of the crazyflie-* scenarios (docs/gains.md, "Two vehicles")
    "crazyflie": {
        "controller": {
            "asotbsmc": {
                "alpha": (5.0, 5.0, 5.0, 5.0),
                "zeta_gain": (6.25, 6.25, 6.25, 6.25),
                "eta": (10.0, 10.0, 10.0, 10.0),
                "beta": (2.0, 2.0, 2.0, 2.0),
                "adaptation_rate": (0.05, 0.05, 0.05, 0.05),
                "adaptation_law": "leakage",
            }
        },
        "position": ROTORPY_POSITION,
    },
}

#: Vehicles of RotorPy that can be named instead of passing their quad_params.
ROTORPY_VEHICLES = {
    "hummingbird": "rotorpy.vehicles.hummingbird_params",
    "crazyflie": "rotorpy.vehicles.crazyflie_params",
}


def require_rotorpy() -> ModuleType:
    """Import RotorPy.

    Returns
    -------
    module
        The ``rotorpy`` package.

    Raises
    ------
    ImportError
        When it is not installed; the message says ``pip install rotorpy``.
    """
    try:
        import rotorpy  # optional: only where RotorPy is asked for
    except ImportError as exc:
        raise ImportError(
            "quadsmc.interop.rotorpy_adapter needs RotorPy for this: pip install rotorpy "
            "(or pip install 'quadsmc[rotorpy]')"
        ) from exc
    return rotorpy


def rotorpy_quad_params(name: str) -> dict:
    """RotorPy's parameters of a named vehicle.

    Parameters
    ----------
    name : str
        A key of `ROTORPY_VEHICLES`: ``hummingbird`` or ``crazyflie``.

    Returns
    -------
    dict
        RotorPy's ``quad_params`` (SI units; the entries used:
        `quadsmc.interop.rotorpy_frames.REQUIRED_PARAMS`).
    """
    if name not in ROTORPY_VEHICLES:
        raise ValueError(
            f"unknown RotorPy vehicle {name!r}: known are "
            f"{', '.join(ROTORPY_VEHICLES)} (or pass a quad_params dict)"
        )
    require_rotorpy()
    return importlib.import_module(ROTORPY_VEHICLES[name]).quad_params


def make_controller(
    controller: str | Controller = "asotbsmc", gains: dict | None = None, tuning: str = "paper"
) -> Controller:
    """A quadsmc controller from a registered name (or an instance) and field overrides.

    Parameters
    ----------
    controller : str or controller instance
        A name of `quadsmc.CONTROLLERS` (``asotbsmc``, ``pid``, ...), which starts
        from its class defaults and the ``tuning``'s fields for that kind, or a controller
        object such as ``quadsmc.ASOTBSMC(alpha=...)``, taken as it is.
    gains : dict, optional
        Fields to replace last, validated as a scenario's ``[controller]`` table is.
    tuning : str
        A key of `TUNINGS`.

    Returns
    -------
    controller instance
        A frozen dataclass of `quadsmc.controllers`.
    """
    _check_tuning(tuning)
    if isinstance(controller, str):
        if controller not in CONTROLLERS:
            raise ConfigError(
                f"unknown controller {controller!r}: registered controllers "
                f"are {', '.join(CONTROLLERS)}"
            )
        preset = TUNINGS[tuning]["controller"].get(controller, {})
        # a frozen dataclass (the Controller protocol does not say so, dataclasses.replace
        # needs it)
        made: Any = CONTROLLERS[controller](**preset)
    elif not hasattr(controller, "kernel_id"):
        raise TypeError(
            f"controller must be a registered name or a quadsmc controller, got {controller!r}"
        )
    else:
        made = controller
    if gains:
        made = replace(made, **check_section("controller", dict(gains), made.specs))
    return made


def make_position(position: Position | dict | None = None, tuning: str = "paper") -> Position:
    """The enabled position loop.

    Parameters
    ----------
    position : Position or dict, optional
        A `quadsmc.controllers.position.Position`, taken as given, or fields replacing the
        ``tuning``'s (``proportional`` 1/s^2, ``derivative`` 1/s, ``filter_bandwidth``
        rad/s, ``max_tilt`` rad), validated as a scenario's ``[position]`` table.
    tuning : str
        A key of `TUNINGS`.

    Returns
    -------
    Position
        With ``enabled`` true.
    """
    _check_tuning(tuning)
    if isinstance(position, Position):
        return replace(position, enabled=True)
    fields = dict(TUNINGS[tuning]["position"]) | dict(position or {})
    return Position(**(check_section("position", fields, POSITION_SPECS) | {"enabled": True}))


def _check_tuning(tuning: str) -> None:
    if tuning not in TUNINGS:
        raise ConfigError(f"tuning = {tuning!r}: known gain sets are {', '.join(TUNINGS)}")


__all__ = [
    "ROTORPY_VEHICLES",
    "TUNINGS",
    "make_controller",
    "make_position",
    "require_rotorpy",
    "rotorpy_quad_params",
]
