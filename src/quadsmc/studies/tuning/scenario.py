"""The scenario a tuning study runs (`prepare_scenario`: whose gains are the baseline) and
the controller table of each trial (the baseline's, its searched entries set).
"""

from __future__ import annotations

from collections.abc import Sequence

from quadsmc.scenario.model import Scenario, apply_overrides, read_scenario_file
from quadsmc.studies.tuning.space import _controller_class


def prepare_scenario(
    scenario: Scenario | str, controller_name: str, overrides: Sequence[str] = ()
) -> Scenario:
    """The scenario a study runs: ``scenario`` (a `quadsmc.Scenario`, a built-in
    name or a TOML path) under ``controller_name``. Its controller table is kept when it is
    of that kind (its options and gains are the baseline), else replaced by ``{"kind":
    controller_name}`` (the defaults); ``overrides`` (``FIELD=VALUE``) apply afterwards,
    so ``controller.*`` overrides set the tuned controller's baseline. Like
    `quadsmc.Scenario.with_controller`, it rebuilds a scenario object from its
    ``source`` configuration."""
    _controller_class(controller_name)
    if isinstance(scenario, Scenario):
        # Rebuilt from the resolved controller, not from ``source``: a scenario made with
        # dataclasses.replace(s, controller=...) has a source that no longer matches it.
        same = scenario.controller.name == controller_name
        scenario = scenario.with_controller(
            _table_of(scenario.controller) if same else {"kind": controller_name}
        )
        return scenario.with_overrides(overrides) if overrides else scenario
    raw = read_scenario_file(str(scenario))
    ctrl = raw.get("controller", {})
    if not isinstance(ctrl, dict) or ctrl.get("kind", "asotbsmc") != controller_name:
        raw["controller"] = {"kind": controller_name}
    return Scenario.from_dict(apply_overrides(raw, overrides))


def _listify(v):
    return list(v) if isinstance(v, tuple) else v


def _table_of(controller) -> dict:
    """``kind`` plus the fields that differ from the class's defaults, TOML-ready."""
    defaults = type(controller)().to_dict()
    return {"kind": controller.name} | {
        k: _listify(v) for k, v in controller.to_dict().items() if v != defaults[k]
    }


def _trial_table(base_controller, space: dict, params: dict) -> dict:
    """Controller table of a trial: the baseline's table with every searched field written
    in full, its searched entries set from ``params`` and the others kept at baseline."""
    table = _table_of(base_controller)
    current = base_controller.to_dict()
    for fname in dict.fromkeys(d.field for d in space.values()):
        vals = [float(x) for x in current[fname]]
        for name, d in space.items():
            if d.field == fname:
                vals[d.index] = float(params[name])
        table[fname] = vals
    return table
