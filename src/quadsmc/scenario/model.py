"""Scenarios: what to simulate, as a TOML file, validated in one place before any work.

A scenario is plant + design model + controller + initial state + reference + disturbances +
solver settings. Built-in scenarios ship in ``quadsmc/scenario/builtin/*.toml``; any user TOML file
works the same way, and ``--set field=value`` overrides a field (dotted path, list entries
by index: ``controller.alpha=[1,2,2,3]``, ``disturbance.3.amplitude=10``).

Examples
--------
>>> from quadsmc.scenario import load_scenario
>>> s = load_scenario("paper", overrides=["solver.dt=5e-4"])
>>> s.solver.dt, s.controller.acceleration_source
(0.0005, 'measured')
"""

from __future__ import annotations

import copy
import math
import sys
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path

import tomli_w

from quadsmc.controllers import CONTROLLERS
from quadsmc.controllers.base import Controller
from quadsmc.controllers.position import Position
from quadsmc.core.schema import ConfigError, Spec, check, check_keywords, check_section
from quadsmc.inputs.disturbances import DIST_CHANNELS, DisturbanceTerm
from quadsmc.inputs.references import REF_CHANNELS, WAYPOINT_ORDER, ReferenceTerm, check_waypoints
from quadsmc.vehicle.actuators import ALLOCATIONS, Actuators
from quadsmc.vehicle.assembly import MODELS, Control, Dynamics
from quadsmc.vehicle.paper_model import STATE_NAMES
from quadsmc.vehicle.params import PLANT_PRESETS, PLANT_RANGES, PRINTED_MODEL_FORMS, PlantParams
from quadsmc.vehicle.sensors import Sensors
from quadsmc.vehicle.wind import Wind

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scenario", "SolverSettings", "load_scenario", "builtin_scenarios", "ConfigError"]


@dataclass(frozen=True)
class SolverSettings:
    """How to integrate.

    Attributes
    ----------
    method : str
        ``rk4`` (fixed-step classical Runge-Kutta, compiled; the default because the control
        derivative contains sgn()), or scipy's ``RK45``, ``DOP853``, ``LSODA`` (reference
        path for cross-checks; LSODA stalls on the discontinuous right-hand side).
    dt : float
        RK4 step, s. Range (0, inf).
    t_start, t_final : float
        Simulated interval, s; t_final > t_start.
    save_every : int
        Keep every k-th RK4 step, steps (scipy: output spacing dt * save_every). Range
        [1, inf).
    sign_evaluation : str
        ``per_stage``: sgn(sigma) evaluated at each RK4 stage; ``held``: evaluated at the
        step's start and held over its four stages (what a sampled implementation does).
    rtol, atol : float
        scipy tolerances: rtol dimensionless, atol in the unit of each state (rad, m,
        rad/s, m/s, ...). Range (0, inf).
    max_step : float
        scipy's largest step, s; 0 means ``dt``. Range [0, inf).
    kernel : str
        Which compiled RK4 kernel integrates a batch (``method = "rk4"``): ``scalar`` (one run
        at a time, every option decided at run time), ``lanes`` (`quadsmc.sim.lanes`: several
        runs per instruction, specialised per controller option set; for the ideal paper
        plant under ``asotbsmc`` with the second layer, Omega' neglected and the
        ``measured``, ``nominal`` or ``estimated`` acceleration; anything else falls back to
        ``scalar``) or ``auto`` (``lanes`` for an eligible batch of at least
        `quadsmc.sim.engine.AUTO_LANES_MIN_RUNS` runs, else ``scalar``). The two kernels agree
        to rounding (about 1e-10 relative over the paper's 40 s, tests/sim/test_lanes.py).
    divergence_limit : float
        A run stops with status ``diverged`` when any state's magnitude exceeds this, in
        the unit of that state (rad, m, rad/s, m/s, or the controller state's own).
        Range (0, inf).
    attitude_limit : float
        ... or when |roll| or |pitch| exceeds this, rad (the thrust gain cos(theta)cos(phi)
        of eq. (20) vanishes at pi/2). On the rigid body, which has no such singularity,
        its Euler view is checked at the saved samples (the controllers' design model
        still has it: the vehicle has tumbled). Range (0, pi/2].

    Examples
    --------
    >>> from quadsmc import SolverSettings
    >>> sv = SolverSettings(dt=2e-3, t_final=1.0)
    >>> sv.n_steps, sv.method
    (500, 'rk4')

    A scenario's ``[solver]`` table fills these fields:

    >>> import quadsmc
    >>> quadsmc.load_scenario("paper", ["solver.dt=5e-4"]).solver.n_steps
    80000
    """

    method: str = "rk4"
    dt: float = 1e-3
    t_start: float = 0.0
    t_final: float = 40.0
    save_every: int = 2
    sign_evaluation: str = "per_stage"
    rtol: float = 1e-6
    atol: float = 1e-9
    max_step: float = 0.0
    kernel: str = "auto"
    divergence_limit: float = 1e6
    attitude_limit: float = 1.5

    @property
    def n_steps(self) -> int:
        """Number of RK4 steps from ``t_start`` to ``t_final``, steps."""
        return int(round((self.t_final - self.t_start) / self.dt))


SOLVER_SPECS = {
    "method": Spec("str", choices=("rk4", "RK45", "DOP853", "LSODA")),
    "dt": Spec("float", low=0.0, low_open=True),
    "t_start": Spec("float"),
    "t_final": Spec("float"),
    "save_every": Spec("int", low=1),
    "sign_evaluation": Spec("str", choices=("per_stage", "held")),
    "rtol": Spec("float", low=0.0, low_open=True),
    "atol": Spec("float", low=0.0, low_open=True),
    "max_step": Spec("float", low=0.0),
    "kernel": Spec("str", choices=("auto", "scalar", "lanes")),
    "divergence_limit": Spec("float", low=0.0, low_open=True),
    "attitude_limit": Spec("float", low=0.0, high=math.pi / 2, low_open=True),
}

PLANT_SPECS = (
    {"preset": Spec("str", choices=tuple(PLANT_PRESETS))}
    | {
        k: Spec("float", low=lo, high=None if math.isinf(hi) else hi, low_open=not inc)
        for k, (lo, hi, inc) in PLANT_RANGES.items()
    }
    | {"as_printed": Spec("strs", choices=("eq18_gyro_signs",))}
)
#: The design model's fields: the plant's, and every printed form of the model (eq. 20's
#: gains are a belief only).
MODEL_SPECS = PLANT_SPECS | {"as_printed": Spec("strs", choices=tuple(PRINTED_MODEL_FORMS))}
INITIAL_SPECS = {k: Spec("float") for k in STATE_NAMES}

_REF_SPECS = {
    "channel": Spec("str", choices=REF_CHANNELS),
    "kind": Spec("str", choices=tuple(ReferenceTerm.KINDS)),
    "amplitude": Spec("float"),
    "t_start": Spec("float"),
    "t_end": Spec("float"),
    "angular_frequency": Spec("float", low=0.0),
    "phase": Spec("float"),
    "duration": Spec("float", low=0.0),
    "waypoints": Spec("floats"),
    "times": Spec("floats"),
}
#: Fields of a waypoint kind; every other field of [[reference]] belongs to the other kinds.
_WAYPOINT_FIELDS = ("channel", "kind", "waypoints", "times")
_DIST_SPECS = {
    "channel": Spec("str", choices=DIST_CHANNELS),
    "kind": Spec("str", choices=tuple(DisturbanceTerm.KINDS)),
    "amplitude": Spec("float"),
    "t_start": Spec("float"),
    "t_end": Spec("float"),
    "angular_frequency": Spec("float"),
    "phase": Spec("float"),
    "period": Spec("float", low=0.0, low_open=True),
    "width": Spec("float", low=0.0),
}
_TOP = (
    "name",
    "description",
    "seed",
    "plant",
    "model",
    "dynamics",
    "actuators",
    "sensors",
    "control",
    "wind",
    "position",
    "controller",
    "initial",
    "reference",
    "disturbance",
    "solver",
    "report",
)

POSITION_SPECS = {
    "enabled": Spec("bool"),
    "proportional": Spec("vec2", low=0.0, low_open=True),
    "derivative": Spec("vec2", low=0.0, low_open=True),
    "filter_bandwidth": Spec("float", low=0.0, low_open=True),
    "max_tilt": Spec("float", low=0.0, high=math.pi / 2, low_open=True, high_open=True),
}

WIND_SPECS = {
    "mean": Spec("vec3"),
    "gust_amplitude": Spec("vec3"),
    "gust_start": Spec("float", low=0.0),
    "gust_length": Spec("float", low=0.0, low_open=True),
    "turbulence_intensity": Spec("vec3", low=0.0),
    "turbulence_scale": Spec("vec3", low=0.0, low_open=True),
    "turbulence_airspeed": Spec("float", low=0.0, low_open=True),
    "pressure_height": Spec("float"),
}

CONTROL_SPECS = {"rate": Spec("float", low=0.0), "delay": Spec("float", low=0.0)}

SENSOR_SPECS = {
    "position_noise": Spec("vec4", low=0.0),
    "position_bias": Spec("vec4"),
    "rate_noise": Spec("vec4", low=0.0),
    "rate_bias": Spec("vec4"),
    "acceleration_noise": Spec("vec4", low=0.0),
    "acceleration_bias": Spec("vec4"),
    "horizontal_noise": Spec("float", low=0.0),
    "accelerometer": Spec("bool"),
    "accelerometer_noise": Spec("vec3", low=0.0),
    "accelerometer_bias": Spec("vec3"),
    "rate": Spec("float", low=0.0),
}

DYNAMICS_SPECS = {
    "model": Spec("str", choices=tuple(MODELS)),
    "linear_drag": Spec("vec3", low=0.0),
}
ACTUATOR_SPECS = {
    "max_rotor_speed": Spec("float", low=0.0, low_open=True),
    "min_rotor_speed": Spec("float", low=0.0),
    "motor_time_constant": Spec("float", low=0.0),
    "speed_quantum": Spec("float", low=0.0),
    "allocation": Spec("str", choices=tuple(ALLOCATIONS)),
}


@dataclass(frozen=True)
class Scenario:
    """A complete, validated simulation set-up. Build with `load_scenario` or
    `Scenario.from_dict`; ``source`` keeps the configuration as given.

    Scenarios are immutable: `with_overrides`, `replace_controller` and `with_controller`
    return new, validated ones.

    Attributes
    ----------
    name, description : str
        The scenario's name and one line saying what it is.
    seed : int
        Seed of every random number of the run (sensor noise, turbulence), no unit.
        Range [0, inf).
    plant : PlantParams
        The simulated vehicle.
    model : PlantParams
        The design model the controller uses. A file that describes one vehicle (a
        ``[plant]`` and no ``[model]``) describes both; from then on a change of the
        vehicle (``--set plant.*``, `with_overrides`, a sweep, a sampled value, a file
        that ``extends`` this one and gives ``[plant]``) changes the true vehicle only and
        leaves the design model where it was (`pin_design_model`); ``model.*`` changes the
        controller's belief. `model_mismatch` lists where they differ.
    controller : object
        The controller: an instance of a class of `quadsmc.CONTROLLERS` (gains and
        options).
    initial : tuple of 12 float
        Initial state in the order of ``quadsmc.vehicle.paper_model.STATE_NAMES`` (roll, pitch,
        yaw in
        rad, x, y, altitude in m, then their rates in rad/s and m/s).
    reference : tuple of ReferenceTerm
        Reference terms, summed per channel.
    disturbances : tuple of DisturbanceTerm
        Disturbance terms, summed per channel.
    solver : SolverSettings
        How to integrate.
    report : dict
        The ``[report]`` table (acceleration sources, metrics window, realistic
        counterpart).
    source : dict
        The configuration as given (before defaults), which the ``with_*`` methods start
        from.
    dynamics, actuators, sensors, control, wind, position : object
        The realistic-flight options (rigid body and drag, rotor limits, sensor noise,
        sampled control, wind, position loop); their defaults are the paper's ideal model.

    Examples
    --------
    >>> import quadsmc
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> s.name, s.controller.name, s.solver.t_final, s.initial[:3]
    ('paper', 'asotbsmc', 0.5, (0.1, 0.1, 0.1))
    >>> s.plant.mass, len(s.reference), len(s.disturbances)
    (0.65, 3, 4)
    """

    name: str
    description: str
    seed: int
    plant: PlantParams
    model: PlantParams
    controller: Controller
    initial: tuple
    reference: tuple
    disturbances: tuple
    solver: SolverSettings
    report: dict = field(default_factory=dict)
    source: dict = field(default_factory=dict, compare=False, repr=False)
    dynamics: Dynamics = field(default_factory=Dynamics)
    actuators: Actuators = field(default_factory=Actuators)
    sensors: Sensors = field(default_factory=Sensors)
    control: Control = field(default_factory=Control)
    wind: Wind = field(default_factory=Wind)
    position: Position = field(default_factory=Position)

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_dict(cls, raw: dict) -> Scenario:
        """Validate a raw configuration (as parsed from TOML) and build the scenario.

        Parameters
        ----------
        raw : dict
            Tables and fields as in a scenario file (``name``, ``plant``, ``controller``,
            ``reference``, ``solver``, ...); omitted fields take their defaults. Not
            modified.

        Returns
        -------
        Scenario

        Raises
        ------
        ConfigError
            The first invalid field: the message names it, the value and what is allowed.

        Examples
        --------
        >>> from quadsmc import Scenario
        >>> s = Scenario.from_dict({"name": "hover", "controller": {"kind": "pid"},
        ...                         "solver": {"t_final": 1.0}})
        >>> s.name, s.controller.name, s.solver.n_steps
        ('hover', 'pid', 1000)
        >>> Scenario.from_dict({"solver": {"dt": 0}})  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        quadsmc.core.schema.ConfigError: solver.dt = 0 is outside the allowed range: a number ...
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
                f"solver.t_final = {solver.t_final!r} must exceed solver.t_start"
                f" = {solver.t_start!r}"
            )
        if solver.n_steps < solver.save_every:
            raise ConfigError(
                f"solver.save_every = {solver.save_every} exceeds the number of "
                f"steps ({solver.n_steps})"
            )
        for i, r in enumerate(reference):
            if r.kind in ("smooth_step", "min_jerk_step") and r.duration <= 0:
                raise ConfigError(
                    f"reference.{i}.duration = {r.duration!r} must be > 0 for a {r.kind}"
                )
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
        if not wind.calm and not any(dynamics.linear_drag):
            raise ConfigError(
                "[wind] acts through drag, but dynamics.linear_drag is [0, 0, 0]:"
                " give the vehicle's drag (N s/m per axis, e.g. [0.25, 0.25, "
                "0.25])"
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
        return cls(
            name,
            description,
            seed,
            plant,
            model,
            controller,
            initial,
            reference,
            disturbances,
            solver,
            report,
            source=raw,
            dynamics=dynamics,
            actuators=actuators,
            sensors=sensors,
            control=control,
            wind=wind,
            position=position,
        )

    def with_overrides(self, overrides) -> Scenario:
        """Same scenario with ``FIELD=VALUE`` overrides applied (validated again).

        Parameters
        ----------
        overrides : iterable of str
            ``FIELD=VALUE`` strings as for ``quadsmc run --set``: a dotted field path, list
            entries by index (``disturbance.3.amplitude=0``), values in TOML syntax (a bare
            word is a string); later overrides win.

        Returns
        -------
        Scenario

        Examples
        --------
        >>> import quadsmc
        >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
        >>> s2 = s.with_overrides(["disturbance.3.amplitude=0", "controller.gamma=0.7"])
        >>> s2.disturbances[3].amplitude, s2.controller.gamma
        (0.0, (0.7, 0.7, 0.7, 0.7))
        >>> s.disturbances[3].amplitude                   # the original is unchanged
        20.0
        """
        return Scenario.from_dict(apply_overrides(self.source, overrides))

    def replace_controller(self, **changes) -> Scenario:
        """Same scenario with controller fields changed (validated again).

        Parameters
        ----------
        **changes
            Controller fields of the scenario's controller kind and their new values, in
            the fields' units (see the controller's class, e.g. `quadsmc.ASOTBSMC`); a
            number for a per-channel field applies to all four channels.

        Returns
        -------
        Scenario

        Raises
        ------
        TypeError
            A name that is no field of the controller (the message lists the fields); it
            is a `ConfigError` too.
        ConfigError
            A value outside its field's range.

        Examples
        --------
        >>> import quadsmc
        >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
        >>> s.replace_controller(acceleration_source="nominal", gamma=0.7).controller.gamma
        (0.7, 0.7, 0.7, 0.7)
        >>> try:
        ...     s.replace_controller(gama=0.7)
        ... except TypeError as exc:                 # a quadsmc.ConfigError too
        ...     print(exc)                           # doctest: +ELLIPSIS
        Scenario.replace_controller() got an unexpected keyword argument 'gama': allowed ...
        """
        check_keywords(
            "Scenario.replace_controller", changes, ("kind",) + tuple(type(self.controller).specs)
        )
        raw = copy.deepcopy(self.source)
        raw.setdefault("controller", {}).update(changes)
        return Scenario.from_dict(raw)

    def with_controller(self, table: dict) -> Scenario:
        """Same scenario with its whole ``[controller]`` table replaced by ``table``
        (``kind`` plus any gains; omitted fields take the controller's defaults), validated
        again. Used to run one scenario under several controllers.

        Parameters
        ----------
        table : dict
            The new ``[controller]`` table: ``kind`` (a key of `quadsmc.CONTROLLERS`,
            default ``asotbsmc``) and any of that controller's fields, in their units;
            e.g. `quadsmc.studies.tuning.load_gains` of a gains file.

        Returns
        -------
        Scenario

        Examples
        --------
        >>> import quadsmc
        >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
        >>> pid = s.with_controller({"kind": "pid", "proportional": [30, 30, 30, 24]})
        >>> pid.controller.name, pid.controller.proportional, pid.controller.derivative
        ('pid', (30.0, 30.0, 30.0, 24.0), (9.0, 9.0, 9.0, 9.0))
        """
        raw = copy.deepcopy(self.source)
        raw["controller"] = dict(table)
        return Scenario.from_dict(raw)

    # ---------------------------------------------------------------- output
    def to_dict(self) -> dict:
        """The complete resolved configuration (every default made explicit).

        Returns
        -------
        dict
            Every table and field, in the layout of a scenario file; ``Scenario.from_dict``
            of it gives an equal scenario.

        Examples
        --------
        >>> import quadsmc
        >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
        >>> d = s.to_dict()
        >>> d["controller"]["kind"], d["solver"]["dt"], d["plant"]["mass"]
        ('asotbsmc', 0.00025, 0.65)
        >>> quadsmc.Scenario.from_dict(d) == s
        True
        """
        ctrl = {"kind": self.controller.name} | {
            k: list(v) if isinstance(v, tuple) else v for k, v in self.controller.to_dict().items()
        }
        out = {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "plant": self.plant.to_dict(),
            "model": self.model.to_dict(),
            "controller": ctrl,
            "initial": dict(zip(STATE_NAMES, self.initial)),
            "reference": [r.to_dict() for r in self.reference],
            "disturbance": [_clean(asdict(d)) for d in self.disturbances],
            "solver": asdict(self.solver),
            "report": self.report,
            "dynamics": {
                k: list(v) if isinstance(v, tuple) else v
                for k, v in self.dynamics.to_dict().items()
            },
            "actuators": self.actuators.to_dict(),
            "sensors": self.sensors.to_dict(),
            "control": self.control.to_dict(),
            "wind": self.wind.to_dict(),
            "position": self.position.to_dict(),
        }
        return out

    def to_toml(self) -> str:
        """`to_dict` as the text of a scenario file (what ``result.save`` writes).

        Returns
        -------
        str

        Examples
        --------
        >>> import quadsmc
        >>> text = quadsmc.load_scenario("paper", ["solver.t_final=0.5"]).to_toml()
        >>> text.splitlines()[0]
        'name = "paper"'
        >>> "t_final = 0.5" in text
        True
        """
        return tomli_w.dumps(_tomlable(self.to_dict()))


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


def model_mismatch(scenario) -> list:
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


def describe_mismatch(scenario) -> str:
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


def _clean(d: dict) -> dict:
    return {k: v for k, v in d.items() if not (isinstance(v, float) and math.isinf(v))}


def _tomlable(obj):
    if isinstance(obj, dict):
        return {k: _tomlable(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [_tomlable(v) for v in obj]
    return obj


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
    allowed = {"acceleration_sources", "metrics_window", "realistic"}
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ConfigError(
            f"unknown field report.{unknown[0]}: allowed fields of [report] are "
            f"{', '.join(sorted(allowed))}"
        )
    from quadsmc.controllers.asotbsmc import ACC_SOURCES

    out = dict(raw)
    for i, src in enumerate(out.get("acceleration_sources", [])):
        check(f"report.acceleration_sources[{i}]", src, Spec("str", choices=tuple(ACC_SOURCES)))
    win = out.get("metrics_window")
    if win is not None and (not isinstance(win, list) or len(win) != 2 or win[0] >= win[1]):
        raise ConfigError(f"report.metrics_window = {win!r} must be [t0, t1] with t0 < t1")
    return out


# -------------------------------------------------------------------- loading
def builtin_scenarios() -> dict:
    """Name -> description of the scenarios shipped with the package.

    Returns
    -------
    dict of str -> str
        Sorted by name; each name loads with `load_scenario` (``quadsmc scenarios`` prints
        the same list).

    Examples
    --------
    >>> import quadsmc
    >>> names = quadsmc.builtin_scenarios()
    >>> "paper" in names and "tuning" in names
    True
    >>> names["paper"][:30]
    'Section 5 of the paper: climb '
    """
    out = {}
    for p in sorted(resources.files("quadsmc.scenario.builtin").iterdir(), key=lambda p: p.name):
        if p.name.endswith(".toml"):
            raw = tomllib.loads(p.read_text())
            out[p.name[:-5]] = raw.get("description", "")
    return out


def read_scenario_file(name_or_path: str, _chain=()) -> dict:
    """Raw configuration of a built-in scenario name or a TOML file path.

    A file may start from another scenario with ``extends = "NAME_OR_PATH"`` (a relative
    path is taken from the file's folder): its tables are merged field by field into the
    base's, and an array it gives (``[[disturbance]]``, ``[[reference]]``, a vec4)
    replaces the base's whole array, so ``disturbance = []`` removes every disturbance.
    """
    raw = _read_one(name_or_path)
    base = raw.pop("extends", None)
    if base is None:
        return raw
    if not isinstance(base, str):
        raise ConfigError(
            f"extends = {base!r} in {name_or_path!r} must be a scenario name or a .toml path"
        )
    here = Path(name_or_path)
    if base.endswith(".toml") and not Path(base).is_absolute() and here.suffix == ".toml":
        base = str(here.parent / base)
    chain = _chain + (name_or_path,)
    if base in chain or len(chain) > 8:
        raise ConfigError(
            f"extends: scenario {name_or_path!r} extends itself through "
            f"{' -> '.join(chain + (base,))}"
        )
    start = read_scenario_file(base, chain)
    if "plant" in raw:
        # a file that changes the base's vehicle changes the true vehicle only
        start = pin_design_model(start)
    return _merge(start, raw)


def pin_design_model(raw: dict) -> dict:
    """``raw`` with its design model written out in full (every field resolved: a missing
    ``[model]`` is the plant, a partial one takes its other fields from the plant), so a
    later change of ``[plant]`` (an override, a sweep, a sampled value, a file that extends
    this one) changes the true vehicle and leaves the controller's belief where it was.
    Returns a new dict; ``raw`` is not modified.

    Examples
    --------
    >>> pinned = pin_design_model({"plant": {"mass": 0.7}})
    >>> pinned["model"]["mass"], pinned["plant"]
    (0.7, {'mass': 0.7})
    """
    out = copy.deepcopy(raw)
    plant = _plant("plant", out.get("plant", {}), PlantParams())
    # written out in full: a [model] table that names some fields takes the others from
    # the plant, which must not follow it either
    out["model"] = _plant("model", out.get("model", {}), plant).to_dict()
    return out


def scenario_texts(name_or_path: str) -> list:
    """The TOML texts a scenario is made of, base first (one unless it uses ``extends``),
    so its ``# ASSUMPTION:`` comments can be reported whichever file they are in."""
    raw = _read_one(name_or_path)
    base = raw.get("extends")
    text = _text_of(name_or_path)
    if not isinstance(base, str):
        return [text]
    here = Path(name_or_path)
    if base.endswith(".toml") and not Path(base).is_absolute() and here.suffix == ".toml":
        base = str(here.parent / base)
    return scenario_texts(base) + [text]


def _text_of(name_or_path: str) -> str:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p.read_text()
    return (resources.files("quadsmc.scenario.builtin") / f"{name_or_path}.toml").read_text()


def _merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in top.items():
        out[k] = (
            _merge(out[k], v)
            if isinstance(v, dict) and isinstance(out.get(k), dict)
            else copy.deepcopy(v)
        )
    return out


def _read_one(name_or_path: str) -> dict:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ConfigError(f"scenario file {name_or_path!r} does not exist")
        text = p.read_text()
    else:
        res = resources.files("quadsmc.scenario.builtin") / f"{name_or_path}.toml"
        if not res.is_file():
            raise ConfigError(
                f"unknown scenario {name_or_path!r}: built-in scenarios are "
                f"{', '.join(builtin_scenarios())}, or give a .toml file path"
            )
        text = res.read_text()
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"scenario {name_or_path!r} is not valid TOML: {exc}") from None


def load_scenario(name_or_path: str, overrides=()) -> Scenario:
    """Load, override and validate a scenario (built-in name or TOML path).

    Parameters
    ----------
    name_or_path : str
        A built-in scenario (`builtin_scenarios`) or the path of a TOML scenario file
        (which may ``extends`` another).
    overrides : iterable of str
        ``FIELD=VALUE`` strings applied before validation, as for ``quadsmc run --set``
        (see `Scenario.with_overrides`).

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        Unknown scenario, missing file, invalid TOML or any invalid field.

    Examples
    --------
    >>> import quadsmc
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5", "solver.dt=5e-4"])
    >>> s.solver.t_final, s.solver.n_steps
    (0.5, 1000)

    A scenario file works the same way; here one that extends the paper's:

    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = pathlib.Path(d) / "short.toml"
    ...     _ = path.write_text('extends = "paper"\\n[solver]\\nt_final = 2.0\\n')
    ...     quadsmc.load_scenario(str(path)).solver.t_final
    2.0
    """
    raw = read_scenario_file(name_or_path)
    return Scenario.from_dict(apply_overrides(raw, overrides))


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # bare words (nominal, band, ...) are strings


def apply_overrides(raw: dict, overrides) -> dict:
    """Apply ``FIELD=VALUE`` strings to a raw configuration (a new dict is returned).

    An override of ``plant.*`` changes the true vehicle only: a configuration without
    ``[model]`` (whose design model is its plant) first gets its plant written out as the
    design model (`pin_design_model`); ``model.*`` changes the controller's belief."""
    if isinstance(overrides, str):
        raise ConfigError(
            f"overrides = {overrides!r} must be a list of FIELD=VALUE strings, not one string"
        )
    overrides = list(overrides or ())
    if any(
        isinstance(o, str) and o.split("=", 1)[0].strip().split(".")[0] == "plant"
        for o in overrides
    ):
        raw = pin_design_model(raw)
    raw = copy.deepcopy(raw)
    for item in overrides:
        if not isinstance(item, str):
            raise ConfigError(f"override {item!r} must be a FIELD=VALUE string")
        if "=" not in item:
            raise ConfigError(f"--set {item!r} must have the form FIELD=VALUE")
        path, text = item.split("=", 1)
        keys = path.strip().split(".")
        if not all(keys):
            raise ConfigError(f"--set {item!r}: empty field name")
        node = raw
        for depth, key in enumerate(keys[:-1]):
            here = ".".join(keys[: depth + 1])
            if isinstance(node, list):
                node = _index(node, key, here)
            else:
                if key not in _TOP and depth == 0:
                    raise ConfigError(
                        f"unknown field {key!r} in --set {item!r}: allowed "
                        f"top-level fields are {', '.join(_TOP)}"
                    )
                node = node.setdefault(key, {})
        last = keys[-1]
        value = _parse_value(text.strip())
        if isinstance(node, list):
            idx = int(_index_number(last, path))
            if idx >= len(node):
                raise ConfigError(f"--set {item!r}: index {idx} out of range (have {len(node)})")
            node[idx] = value
        else:
            if len(keys) == 1 and last not in _TOP:
                raise ConfigError(
                    f"unknown field {last!r} in --set {item!r}: allowed "
                    f"top-level fields are {', '.join(_TOP)}"
                )
            node[last] = value
    return raw


def _index_number(key: str, path: str) -> int:
    if not key.isdigit():
        raise ConfigError(f"--set {path}: {key!r} must be a list index")
    return int(key)


def _index(node: list, key: str, path: str):
    idx = _index_number(key, path)
    if idx >= len(node):
        raise ConfigError(
            f"--set {path}: index {idx} out of range (the list has {len(node)} entries)"
        )
    return node[idx]
