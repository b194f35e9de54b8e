"""Gains files: the outcome of a study (`TuneResult`) written as TOML, a ``[controller]``
table and ``[tuning]`` metadata, and read back validated (`load_gains`).
"""

from __future__ import annotations

import datetime as _dt
import sys
from dataclasses import dataclass, field
from pathlib import Path

import tomli_w

from quadsmc.controllers import CONTROLLERS
from quadsmc.core.provenance import git_commit, package_version
from quadsmc.core.schema import ConfigError, Spec, check, check_section
from quadsmc.sim.result import atomic_write_text

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


@dataclass
class TuneResult:
    """Outcome of `tune`.

    Attributes
    ----------
    controller, scenario : str
        Tuned controller and the tuning scenario's name.
    table : dict
        Best controller table (``kind``, every tuned field as a 4-list, the baseline's
        non-default options): ``scenario.with_controller(result.table)``.
    best_params : dict
        Parameter name (``"<field>.<channel>"``) -> best value.
    best_cost, baseline_cost : float
        Cost (dimensionless, see `cost_definition`) of the best and baseline trials.
    best_trial : int
        Optuna number of the best trial (no unit).
    n_complete, n_new, n_diverged, n_failed : int
        Complete trials in the study, trials this call ran, complete trials that diverged,
        FAIL trials (interrupted before their result was told); trials.
    budget : int
        The study's total of complete trials asked for, trials.
    seed : int
        Seed of the TPE sampler, no unit.
    energy_weight, chattering_weight : float
        w_e and w_c of the cost, dimensionless.
    study_name : str
    storage : str or None
        Storage URL (None: in memory).
    space : dict
        Parameter name -> `Dimension`.
    normalisers : dict
        ``{channel: {metric: baseline value}}`` for itae, control_energy, control_tv.
    cost : str
        `cost_definition` of this study.
    study : optuna.Study
        The study itself, for inspection (``study.trials_dataframe()``).

    Examples
    --------
    >>> import quadsmc
    >>> from quadsmc.studies.tuning import tune
    >>> s = quadsmc.load_scenario("tuning", ["solver.t_final=1"])
    >>> res = tune("pid", s, budget=3, batch=3, progress=False)
    >>> res.controller, res.n_complete, round(res.baseline_cost, 6), res.table["kind"]
    ('pid', 3, 1.2, 'pid')
    >>> len(res.study.trials), res.best_cost <= res.baseline_cost
    (3, True)
    """

    controller: str
    scenario: str
    table: dict
    best_params: dict
    best_cost: float
    baseline_cost: float
    best_trial: int
    n_complete: int
    n_new: int
    n_diverged: int
    n_failed: int
    budget: int
    seed: int
    energy_weight: float
    chattering_weight: float
    study_name: str
    storage: str | None
    space: dict
    normalisers: dict
    cost: str
    study: object = field(default=None, repr=False)

    def to_toml(self) -> str:
        """The gains file's text: comment header, ``[controller]``, ``[tuning]``."""
        meta = {
            "controller": self.controller,
            "scenario": self.scenario,
            "budget": self.budget,
            "seed": self.seed,
            "best_cost": self.best_cost,
            "baseline_cost": self.baseline_cost,
            "best_trial": self.best_trial,
            "complete_trials": self.n_complete,
            "diverged_trials": self.n_diverged,
            "fields": list(dict.fromkeys(d.field for d in self.space.values())),
            "energy_weight": self.energy_weight,
            "chattering_weight": self.chattering_weight,
            "cost": self.cost,
            "study_name": self.study_name,
            "storage": self.storage or "memory",
            "quadsmc_version": package_version(),
            "git_commit": git_commit(),
            "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        }
        head = (
            f"# Gains of {self.controller} tuned on scenario {self.scenario!r}: cost "
            f"{self.best_cost:.6g} (baseline {self.baseline_cost:.6g}) after "
            f"{self.n_complete} trials.\n"
            "# Use: scenario.with_controller(quadsmc.studies.tuning.load_gains(PATH)), or paste "
            "[controller] into a scenario file.\n"
            "# Channel order of every 4-list: roll, pitch, yaw, altitude.\n"
        )
        return head + _toml_table("controller", self.table) + "\n" + _toml_table("tuning", meta)

    def write(self, path: str | Path) -> Path:
        """Write the gains file atomically; returns its path."""
        path = Path(path)
        atomic_write_text(path, self.to_toml())
        return path


def _toml_value(v) -> str:
    if isinstance(v, (list, tuple)):  # inline, as the scenario files write gains
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return tomli_w.dumps({"v": v})[4:].rstrip("\n")


def _toml_table(name: str, table: dict) -> str:
    return f"[{name}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in table.items())


def load_gains(path: str | Path) -> dict:
    """Read and validate a gains file written by `TuneResult.write`.

    Parameters
    ----------
    path : str or Path
        The TOML file: a ``[controller]`` table with ``kind`` (and an optional ``[tuning]``
        metadata table, not validated).

    Returns
    -------
    dict
        The controller table (``kind`` and the gains as written), for
        ``scenario.with_controller(table)``.

    Raises
    ------
    ConfigError
        Missing file, malformed TOML, missing ``[controller]`` or ``kind``, unknown
        controller or unknown or out-of-range field; the message lists what is allowed.

    Examples
    --------
    The tuned PID gains shipped with the package:

    >>> from importlib import resources
    >>> import quadsmc
    >>> from quadsmc.studies.tuning import load_gains
    >>> table = load_gains(resources.files("quadsmc") / "gains" / "pid.toml")
    >>> sorted(table)
    ['derivative', 'integral', 'kind', 'proportional']
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"]).with_controller(table)
    >>> s.controller.name, len(s.controller.proportional)
    ('pid', 4)
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"gains file {str(path)!r} does not exist")
    try:
        raw = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"gains file {str(path)!r} is not valid TOML: {exc}") from None
    unknown = sorted(set(raw) - {"controller", "tuning"})
    if unknown:
        raise ConfigError(
            f"gains file {str(path)!r}: unknown table {unknown[0]!r}: allowed "
            "tables are [controller] and [tuning]"
        )
    table = raw.get("controller")
    if not isinstance(table, dict):
        raise ConfigError(
            f"gains file {str(path)!r} has no [controller] table (with kind = "
            f"one of {', '.join(sorted(CONTROLLERS))})"
        )
    if "kind" not in table:
        raise ConfigError(
            f"gains file {str(path)!r}: [controller] has no kind: expected one "
            f"of {', '.join(sorted(CONTROLLERS))}"
        )
    try:
        kind = check("controller.kind", table["kind"], Spec("str", choices=tuple(CONTROLLERS)))
        rest = {k: v for k, v in table.items() if k != "kind"}
        CONTROLLERS[kind](**check_section("controller", rest, CONTROLLERS[kind].specs))
    except ConfigError as exc:
        raise ConfigError(f"gains file {str(path)!r}: {exc}") from None
    return dict(table)
