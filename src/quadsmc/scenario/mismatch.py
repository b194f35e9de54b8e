"""Where the controller's design model differs from the simulated vehicle, in numbers."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # model imports this module: for the annotations only
    from quadsmc.scenario.model import Scenario

#: Units of the fields of `PlantParams`, for the mismatch between vehicle and model.
PLANT_UNITS = {
    "mass": "kg",
    "arm_length": "m",
    "gravity": "m/s^2",
    "inertia_x": "kg m^2",
    "inertia_y": "kg m^2",
    "inertia_z": "kg m^2",
    "rotor_inertia": "kg m^2",
    "thrust_factor": "N s^2",
    "drag_factor": "N m s^2",
    "as_printed": "",
}


def model_mismatch(scenario: Scenario) -> list[tuple[str, object, object, str]]:
    """Where the controller's design model differs from the simulated vehicle:
    ``[(field, model value, vehicle value, unit)]`` in field order, empty when they agree.

    Examples
    --------
    >>> import quadsmc
    >>> s = quadsmc.load_scenario("paper", ["plant.mass=0.8"])
    >>> model_mismatch(s)
    [('mass', 0.65, 0.8, 'kg')]
    >>> model_mismatch(quadsmc.load_scenario("paper"))
    []
    """
    model, plant = scenario.model.to_dict(), scenario.plant.to_dict()
    return [(k, model[k], plant[k], PLANT_UNITS.get(k, "")) for k in model if model[k] != plant[k]]


def describe_mismatch(scenario: Scenario) -> str:
    """One sentence stating the model-vehicle mismatch in numbers (`model_mismatch`).

    Examples
    --------
    >>> import quadsmc
    >>> print(describe_mismatch(quadsmc.load_scenario("paper", ["plant.mass=0.8"])))
    the vehicle differs from the controller's design model: mass 0.8 kg (model 0.65 kg, +23.1 %)
    >>> print(describe_mismatch(quadsmc.load_scenario("paper")))
    the controller's design model equals the vehicle
    """
    diffs = model_mismatch(scenario)
    if not diffs:
        return "the controller's design model equals the vehicle"
    parts = []
    for k, m, p, unit in diffs:
        if isinstance(m, float) and isinstance(p, float):
            rel = f", {100.0 * (p - m) / m:+.1f} %" if m != 0 else ""
            parts.append(f"{k} {p:g} {unit} (model {m:g} {unit}{rel})")
        else:
            parts.append(f"{k} {p!r} (model {m!r})")
    return "the vehicle differs from the controller's design model: " + "; ".join(parts)
