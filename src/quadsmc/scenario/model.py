"""Scenarios: what to simulate, as a TOML file, validated in one place before any work.

A scenario is plant + design model + controller + initial state + reference + disturbances +
solver settings. Built-in scenarios ship in ``quadsmc/scenario/builtin/*.toml``; any user TOML file
works the same way, and ``--set field=value`` overrides a field (dotted path, list entries
by index: ``controller.alpha=[1,2,2,3]``, ``disturbance.3.amplitude=10``).

This module holds the `Scenario` dataclass and `load_scenario`; what they are made of lives
beside it: `quadsmc.scenario.solver` (`SolverSettings`), `quadsmc.scenario.specs` (each
field's `Spec`), `quadsmc.scenario.validation` (`validate`: fields and the rules between
them), `quadsmc.scenario.loading` (built-in names, TOML files, ``extends``),
`quadsmc.scenario.overrides` (``--set``) and `quadsmc.scenario.mismatch` (design model
against vehicle). Every name this module held or imported before that split is still
reachable here (``noqa: F401`` below), and as ``quadsmc.scenario.X``.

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
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

import tomli_w

from quadsmc.controllers import CONTROLLERS  # noqa: F401
from quadsmc.controllers.base import Controller
from quadsmc.controllers.position import Position
from quadsmc.core.schema import (  # noqa: F401
    ConfigError,
    Spec,
    check,
    check_keywords,
    check_section,
)
from quadsmc.inputs.disturbances import DIST_CHANNELS, DisturbanceTerm  # noqa: F401
from quadsmc.inputs.references import (  # noqa: F401
    REF_CHANNELS,
    WAYPOINT_ORDER,
    ReferenceTerm,
    check_waypoints,
)
from quadsmc.scenario.loading import (  # noqa: F401
    _merge,
    _read_one,
    _text_of,
    builtin_scenarios,
    pin_design_model,
    read_scenario_file,
    scenario_texts,
)
from quadsmc.scenario.mismatch import (  # noqa: F401
    PLANT_UNITS,
    describe_mismatch,
    model_mismatch,
)
from quadsmc.scenario.overrides import (  # noqa: F401
    _index,
    _index_number,
    _parse_value,
    apply_overrides,
)
from quadsmc.scenario.solver import SolverSettings
from quadsmc.scenario.specs import (  # noqa: F401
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
    SENSOR_SPECS,
    SOLVER_SPECS,
    WIND_SPECS,
)
from quadsmc.scenario.validation import (  # noqa: F401
    _actuators,
    _check_accelerometer,
    _check_printed_model,
    _control,
    _divides,
    _list,
    _plant,
    _reference_term,
    _report,
    _term,
    validate,
)
from quadsmc.vehicle.actuators import ALLOCATIONS, Actuators  # noqa: F401
from quadsmc.vehicle.assembly import MODELS, Control, Dynamics  # noqa: F401
from quadsmc.vehicle.paper_model import STATE_NAMES
from quadsmc.vehicle.params import (  # noqa: F401
    PLANT_PRESETS,
    PLANT_RANGES,
    PRINTED_MODEL_FORMS,
    PlantParams,
)
from quadsmc.vehicle.sensors import Sensors
from quadsmc.vehicle.wind import Wind

__all__ = ["Scenario", "SolverSettings", "load_scenario", "builtin_scenarios", "ConfigError"]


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
        quadsmc.core.schema.ConfigError: solver.dt = 0 is outside the allowed range: a ...
        """
        scenario = cls(**validate(raw))
        object.__setattr__(scenario, "_validated", True)  # not a field: replace() drops it
        return scenario

    def check(self) -> Scenario:
        """This scenario, after the checks every scenario made from a file passes: one made
        another way (``dataclasses.replace``, a controller or plant built by hand) is
        validated through its `to_dict` as a file would be. `quadsmc.simulate` calls it
        before any work.

        Raises
        ------
        ConfigError
            The first invalid field, named as in a scenario file.

        Examples
        --------
        >>> import dataclasses, quadsmc
        >>> s = quadsmc.load_scenario("paper")
        >>> bad = dataclasses.replace(s, solver=dataclasses.replace(s.solver, dt=-1.0))
        >>> bad.check()  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        quadsmc.core.schema.ConfigError: solver.dt = -1.0 is outside the allowed range: ...
        """
        if not getattr(self, "_validated", False):
            Scenario.from_dict(self.to_dict())
            object.__setattr__(self, "_validated", True)
        return self

    def with_overrides(self, overrides: Iterable[str]) -> Scenario:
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


def _clean(d: dict) -> dict:
    return {k: v for k, v in d.items() if not (isinstance(v, float) and math.isinf(v))}


def _tomlable(obj):
    if isinstance(obj, dict):
        return {k: _tomlable(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [_tomlable(v) for v in obj]
    return obj


def load_scenario(name_or_path: str, overrides: Iterable[str] = ()) -> Scenario:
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
