"""Validation of a raw scenario configuration: every field against its `Spec`
(`quadsmc.scenario.specs`), then the rules between fields (a sampled controller divides the
plant's step, wind needs drag, x and y references need the position loop, ...).

`validate` is what `Scenario.from_dict` runs; it raises `ConfigError` at the first invalid
field, with a message naming the field, the value and what is allowed.
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from pathlib import Path

from quadsmc.controllers import CONTROLLERS
from quadsmc.controllers.asotbsmc import ACC_SOURCES
from quadsmc.controllers.base import Controller
from quadsmc.controllers.position import Position
from quadsmc.core.schema import ConfigError, Spec, check, check_section
from quadsmc.inputs.disturbances import DisturbanceTerm
from quadsmc.inputs.references import WAYPOINT_ORDER, ReferenceTerm, check_waypoints
from quadsmc.scenario.size import _check_size
from quadsmc.scenario.solver import SolverSettings
from quadsmc.scenario.specs import (
    _DIST_SPECS,
    _REF_SPECS,
    _TOP,
    _WAYPOINT_FIELDS,
    ACTUATOR_SPECS,
    CONTROL_SPECS,
    DYNAMICS_SPECS,
    INITIAL_SPECS,
    MODEL_SPECS,
    PLANT_SPECS,
    POSITION_SPECS,
    REPORT_SPECS,
    SENSOR_SPECS,
    SOLVER_SPECS,
    WIND_SPECS,
)
from quadsmc.vehicle.actuators import Actuators
from quadsmc.vehicle.assembly import Control, Dynamics
from quadsmc.vehicle.paper_model import STATE_NAMES
from quadsmc.vehicle.params import PLANT_PRESETS, PlantParams
from quadsmc.vehicle.sensors import Sensors
from quadsmc.vehicle.wind import Wind


def validate(raw: dict) -> dict:
    """Check a raw configuration (as parsed from TOML) and resolve it.

    Parameters
    ----------
    raw : dict
        Tables and fields as in a scenario file; omitted fields take their defaults. Not
        modified.

    Returns
    -------
    dict
        The fields of `quadsmc.scenario.model.Scenario` by name, ``source`` (a copy of
        ``raw``) included.

    Raises
    ------
    ConfigError
        The first invalid field: the message names it, the value and what is allowed.
    """
    raw = copy.deepcopy(raw)
    unknown = sorted(set(raw) - set(_TOP))
    if unknown:
        raise ConfigError(
            f"unknown field {unknown[0]!r}: allowed top-level fields are {', '.join(_TOP)}"
        )
    name = check("name", raw.get("name", "unnamed"), Spec("str"))
    description = check("description", raw.get("description", ""), Spec("str"))
    seed = check("seed", raw.get("seed", 0), Spec("int", low=0))

    plant = _plant("plant", raw.get("plant", {}), PlantParams())
    model = _plant("model", raw.get("model", {}), plant) if "model" in raw else plant

    controller = _controller(raw)

    init = check_section("initial", raw.get("initial", {}), INITIAL_SPECS)
    initial = tuple(init.get(k, 0.0) for k in STATE_NAMES)

    reference = tuple(
        _reference_term(f"reference.{i}", t)
        for i, t in enumerate(_list("reference", raw.get("reference", [])))
    )
    disturbances = tuple(
        DisturbanceTerm(**_term(f"disturbance.{i}", t, _DIST_SPECS))
        for i, t in enumerate(_list("disturbance", raw.get("disturbance", [])))
    )

    solver = SolverSettings(**check_section("solver", raw.get("solver", {}), SOLVER_SPECS))
    if solver.t_final <= solver.t_start:
        raise ConfigError(
            f"solver.t_final = {solver.t_final!r} must exceed solver.t_start = {solver.t_start!r}"
        )
    _check_size(solver)
    for i, r in enumerate(reference):
        if r.kind in ("smooth_step", "min_jerk_step") and r.duration <= 0:
            raise ConfigError(f"reference.{i}.duration = {r.duration!r} must be > 0 for a {r.kind}")
        if r.kind == "sinusoid" and 2 * r.duration > r.t_end - r.t_start:
            raise ConfigError(
                f"reference.{i}.duration = {r.duration!r}: the fade-in and "
                "fade-out must fit in [t_start, t_end]"
            )
    for state, value in zip(STATE_NAMES, initial):
        which = "attitude_limit" if state in ("roll", "pitch") else "divergence_limit"
        limit = getattr(solver, which)
        if abs(value) > limit:
            raise ConfigError(
                f"initial.{state} = {value!r} is outside the allowed range: "
                f"|initial.{state}| <= solver.{which} = {limit:g}"
            )
    report = _report(raw.get("report", {}))
    win = report.get("metrics_window")
    if win is not None and not (win[0] < solver.t_final and win[1] > solver.t_start):
        # known before the run: a window the run never reaches would measure nothing
        raise ConfigError(
            f"report.metrics_window = {list(win)!r} lies outside the run "
            f"[solver.t_start, solver.t_final] = [{solver.t_start:g}, {solver.t_final:g}] s: "
            "give a window that overlaps it"
        )
    dynamics = Dynamics(**check_section("dynamics", raw.get("dynamics", {}), DYNAMICS_SPECS))
    _check_printed_model(plant, model, dynamics)
    actuators = _actuators(raw.get("actuators", {}), plant)
    sensors = Sensors(**check_section("sensors", raw.get("sensors", {}), SENSOR_SPECS))
    if sensors.rate > 1.0 / solver.dt + 1e-9:
        raise ConfigError(
            f"sensors.rate = {sensors.rate:g} Hz is above the plant's step "
            f"rate 1/solver.dt = {1.0 / solver.dt:g} Hz: a sensor cannot be "
            "read more often than the plant is integrated"
        )
    _check_accelerometer(sensors, controller, report)
    control = _control(raw.get("control", {}), solver, sensors)
    wind = Wind(**check_section("wind", raw.get("wind", {}), WIND_SPECS))
    if not wind.calm and not any(dynamics.linear_drag) and not dynamics.rotor_aerodynamics:
        raise ConfigError(
            "[wind] acts through drag, but dynamics.linear_drag is [0, 0, 0] and there is"
            " no rotor drag or blade flapping: give the vehicle's drag (N s/m per axis,"
            " e.g. [0.25, 0.25, 0.25])"
        )
    position = Position(**check_section("position", raw.get("position", {}), POSITION_SPECS))
    if not position.enabled:
        horizontal = [i for i, r in enumerate(reference) if r.channel in ("x", "y")]
        if horizontal:
            raise ConfigError(
                f"reference.{horizontal[0]}.channel = "
                f"{reference[horizontal[0]].channel!r} needs the position "
                "loop: set position.enabled = true (nothing else follows x "
                "and y references)"
            )
        if sensors.horizontal_noise > 0:
            raise ConfigError(
                "sensors.horizontal_noise only affects the position loop: "
                "set position.enabled = true or leave it 0"
            )
    controller.check_design_model(model)  # each controller its own fields
    if position.enabled:
        taken = [i for i, r in enumerate(reference) if r.channel in ("roll", "pitch")]
        if taken:
            raise ConfigError(
                f"reference.{taken[0]}.channel = "
                f"{reference[taken[0]].channel!r}: with position.enabled the "
                "roll and pitch references come from the position loop; "
                "command x and y instead"
            )
    return dict(
        name=name,
        description=description,
        seed=seed,
        plant=plant,
        model=model,
        controller=controller,
        initial=initial,
        reference=reference,
        disturbances=disturbances,
        solver=solver,
        report=report,
        source=raw,
        dynamics=dynamics,
        actuators=actuators,
        sensors=sensors,
        control=control,
        wind=wind,
        position=position,
    )


def _controller(raw: dict) -> Controller:
    """The ``[controller]`` table as an instance of its kind's class."""
    craw = dict(raw.get("controller", {}))
    if not isinstance(craw, dict):
        raise ConfigError("controller must be a table of fields")
    kind = check(
        "controller.kind", craw.pop("kind", "asotbsmc"), Spec("str", choices=tuple(CONTROLLERS))
    )
    ccls = CONTROLLERS[kind]
    try:
        controller = ccls(**check_section("controller", craw, ccls.specs))
    except ConfigError as exc:
        if not str(exc).startswith("unknown field controller."):
            raise
        raise ConfigError(
            f"{exc} (controller.kind = {kind!r}; to run another controller "
            "on a scenario, use 'quadsmc run SCENARIO --controller NAME' or "
            "Scenario.with_controller)"
        ) from None
    return controller


def _list(name: str, value) -> list:
    if not isinstance(value, list):
        raise ConfigError(f"{name} must be an array of tables ([[{name}]]), got {value!r}")
    return value


def _term(name: str, raw, specs) -> dict:
    vals = check_section(name, raw, specs)
    for req in ("channel", "kind"):
        if req not in vals:
            raise ConfigError(f"{name}.{req} is missing: expected {specs[req].describe()}")
    return vals


def _reference_term(name: str, raw) -> ReferenceTerm:
    vals = _term(name, raw, _REF_SPECS)
    kind = vals["kind"]
    if kind in WAYPOINT_ORDER:
        for req in ("waypoints", "times"):
            if req not in vals:
                raise ConfigError(
                    f"{name}.{req} is missing: a {kind} needs waypoints "
                    "(rad or m) and times (s), lists of 2 or more numbers"
                )
        unused = sorted(set(vals) - set(_WAYPOINT_FIELDS))
        if unused:
            raise ConfigError(
                f"{name}.{unused[0]} is not a field of a {kind}: it takes "
                "channel, kind, waypoints and times only"
            )
    else:
        given = [f for f in ("waypoints", "times") if f in vals]
        if given:
            raise ConfigError(
                f"{name}.{given[0]} is only used by the waypoint kinds "
                f"({', '.join(WAYPOINT_ORDER)}), not by kind = {kind!r}"
            )
    term = ReferenceTerm(**vals)
    if term.is_waypoints:
        check_waypoints(term, name)
    return term


def _divides(rate: float, dt: float) -> bool:
    k = 1.0 / (rate * dt)
    return abs(k - round(k)) < 1e-9 * max(1.0, k) and round(k) >= 1


def _control(raw: dict, solver, sensors) -> Control:
    ctl = Control(**check_section("control", raw, CONTROL_SPECS))
    plant_rate = 1.0 / solver.dt
    if ctl.rate == 0:
        if ctl.delay > 0:
            raise ConfigError(
                f"control.delay = {ctl.delay:g} s needs a sampled controller: set control.rate"
            )
        return ctl
    if ctl.rate > plant_rate + 1e-9 or not _divides(ctl.rate, solver.dt):
        raise ConfigError(
            f"control.rate = {ctl.rate:g} Hz must divide the plant's step rate "
            f"1/solver.dt = {plant_rate:g} Hz evenly (e.g. "
            f"{plant_rate / 2:g}, {plant_rate / 4:g}, {plant_rate / 10:g} Hz)"
        )
    period = 1.0 / ctl.rate
    steps = ctl.delay / solver.dt
    if ctl.delay > period + 1e-12 or abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise ConfigError(
            f"control.delay = {ctl.delay:g} s must be a multiple of solver.dt = "
            f"{solver.dt:g} s and at most one sample period ({period:g} s)"
        )
    if sensors.rate > 0 and (
        sensors.rate < ctl.rate - 1e-9 or not _divides(sensors.rate, solver.dt)
    ):
        raise ConfigError(
            f"sensors.rate = {sensors.rate:g} Hz must be at least control.rate "
            f"= {ctl.rate:g} Hz and divide 1/solver.dt = {plant_rate:g} Hz"
        )
    return ctl


def _check_accelerometer(sensors, controller, report) -> None:
    """The accelerometer source needs the accelerometer model, and the model's noise and bias
    need the model."""
    if not sensors.accelerometer:
        for name in ("accelerometer_noise", "accelerometer_bias"):
            value = getattr(sensors, name)
            if any(value):
                raise ConfigError(
                    f"sensors.{name} = {list(value)!r} describes the "
                    "accelerometer, which is off: set sensors.accelerometer = "
                    "true or leave it [0, 0, 0]"
                )
        if getattr(controller, "acceleration_source", None) == "accelerometer":
            raise ConfigError(
                "controller.acceleration_source = 'accelerometer' reads the "
                "accelerometer model, which is off: set sensors.accelerometer "
                "= true (its noise and bias: sensors.accelerometer_noise, "
                "sensors.accelerometer_bias, m/s^2 per body axis) or choose "
                "another source"
            )
        for i, src in enumerate(report.get("acceleration_sources", [])):
            if src == "accelerometer":
                raise ConfigError(
                    f"report.acceleration_sources[{i}] = 'accelerometer' "
                    "reads the accelerometer model, which is off: set "
                    "sensors.accelerometer = true or remove it"
                )


def _actuators(raw: dict, plant: PlantParams) -> Actuators:
    act = Actuators(**check_section("actuators", raw, ACTUATOR_SPECS))
    if act.min_rotor_speed > 0 and not act.limited:
        raise ConfigError(
            f"actuators.min_rotor_speed = {act.min_rotor_speed:g} rad/s needs a "
            "finite actuators.max_rotor_speed (unlimited rotors may even spin "
            "backwards, as in the paper)"
        )
    if act.min_rotor_speed >= act.max_rotor_speed:
        raise ConfigError(
            f"actuators.min_rotor_speed = {act.min_rotor_speed:g} rad/s must be "
            f"below actuators.max_rotor_speed = {act.max_rotor_speed:g} rad/s"
        )
    if act.limited and 4 * act.max_thrust(plant) <= plant.hover_thrust:
        need = math.sqrt(plant.hover_thrust / (4 * plant.thrust_factor))
        raise ConfigError(
            f"actuators.max_rotor_speed = {act.max_rotor_speed:g} rad/s gives at "
            f"most {4 * act.max_thrust(plant):.4g} N of thrust, not more than the "
            f"hover thrust m g = {plant.hover_thrust:.4g} N: it must exceed "
            f"{need:.4g} rad/s"
        )
    return act


def _check_printed_model(plant, model, dynamics) -> None:
    """The printed forms of the vehicle (`PlantParams.as_printed`) where they mean something:
    eq. (18) is the paper's model's (eq. 20's gains, a belief only, are not among the
    vehicle's choices at all)."""
    if "eq18_gyro_signs" in plant.as_printed and dynamics.model != "paper":
        raise ConfigError(
            f"plant.as_printed = ['eq18_gyro_signs'] needs dynamics.model = "
            f"'paper' (got {dynamics.model!r}): the rigid body computes its "
            "gyroscopic torque from the rotors' angular momentum"
        )


def _plant(section: str, raw: dict, base: PlantParams) -> PlantParams:
    vals = check_section(section, raw, MODEL_SPECS if section == "model" else PLANT_SPECS)
    preset = vals.pop("preset", None)
    start = PLANT_PRESETS[preset] if preset else base
    return replace(start, **vals)


def _report(raw: dict) -> dict:
    if not isinstance(raw, dict):
        raise ConfigError("report must be a table of fields")
    allowed = {"acceleration_sources", "metrics_window", "realistic"} | set(REPORT_SPECS)
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ConfigError(
            f"unknown field report.{unknown[0]}: allowed fields of [report] are "
            f"{', '.join(sorted(allowed))}"
        )
    out = dict(raw)
    for name, spec in REPORT_SPECS.items():
        if name in out:
            check(f"report.{name}", out[name], spec)
    if "acceleration_sources" in out:
        out["acceleration_sources"] = list(
            check(
                "report.acceleration_sources",
                out["acceleration_sources"],
                Spec("strs", choices=tuple(ACC_SOURCES)),
            )
        )
    win = out.get("metrics_window")
    if win is not None:
        if not isinstance(win, (list, tuple)) or len(win) != 2:
            raise ConfigError(f"report.metrics_window = {win!r} must be [t0, t1] with t0 < t1")
        t0, t1 = (check(f"report.metrics_window[{i}]", v, Spec("float")) for i, v in enumerate(win))
        if not t0 < t1:
            raise ConfigError(f"report.metrics_window = {win!r} must be [t0, t1] with t0 < t1")
    real = out.get("realistic")
    if real is not None:
        check("report.realistic", real, Spec("str"))
        # loading imports this module (its _plant): the built-in names are looked up here
        from quadsmc.scenario.loading import builtin_scenarios

        if real and real not in builtin_scenarios() and not Path(real).is_file():
            raise ConfigError(
                f"report.realistic = {real!r} names no scenario: a built-in name "
                f'({", ".join(builtin_scenarios())}), a .toml file, or "" for none'
            )
    return out
