"""Gain tuning: search a controller's gains with Optuna's TPE on a tuning scenario.

Every registered controller can be tuned without code of its own:

* **Search space.** A controller class may define ``tuning_space``: field name ->
  ``(low, high, "log" | "linear")``, each of the field's four per-channel entries (roll,
  pitch, yaw, altitude) searched in [low, high]. Without it the space is derived from the
  class's ``specs``: every ``vec4`` field whose lower bound is >= 0 (a gain), each entry
  searched log-uniformly in [default/10, default*10], clipped to the field's bounds (an
  open bound is kept out by 1e-6 of the range). Entries whose default is 0 are left out
  (no scale to search around), and so are fields that reach neither the compiled
  parameters nor the initial controller state (e.g. ``asotbsmc.lyapunov_gamma``, which
  only enters a diagnostic). ``bool`` and ``str`` options are never searched.
* **Cost** (minimised). With the baseline gains (the scenario's own controller table when
  it is of the tuned kind, otherwise the controller's defaults) simulated once on the same
  scenario, and for each channel c of (roll, pitch, yaw, altitude) over the whole run::

      J = 1/4 sum_c [ ITAE_c / ITAE0_c
                      + w_e * E_c / E0_c          (control energy, integral of u_c^2)
                      + w_c * TV_c / TV0_c ]      (total variation of u_c: chattering)

  where the 0-suffixed values are the baseline's (floored at 1e-12). The baseline scores
  exactly ``1 + w_e + w_c`` (1.2 with the defaults); lower is better. Each ratio is
  dimensionless, so rad and m channels, N m and N inputs weigh the same. The altitude
  channel's energy is dominated by the hover thrust m g, so its energy ratio stays near 1
  and the energy term mostly weighs the torques. A run that diverges (or whose metrics are
  not finite) costs ``DIVERGED_COST * (2 - f)`` with f the fraction of the horizon it
  survived: finite (Optuna needs finite values), worse than any run that stays bounded
  (whose cost is capped at ``DIVERGED_COST``), and lower for runs that last longer.
* **Study.** TPE (``TPESampler(seed, multivariate=True, constant_liar=True)``: the
  per-channel gains interact, and the liar spreads a batch's points) through ask/tell;
  each batch of trials is one `quadsmc.simulate_batch` call. The baseline gains are
  enqueued as trial 0, so the best cost never exceeds the baseline's.
* **Resume.** With a storage URL the study persists; rerunning with the same storage and
  study name continues it, and ``budget`` is the total number of complete trials.
  Trials asked but never told (a killed or interrupted process leaves them RUNNING) are
  marked FAIL and their parameters enqueued again, so the resumed study evaluates those
  points first; FAIL trials do not count towards the budget. An interrupt inside
  `tune` does the same before it propagates. One process per study: a concurrent
  worker's running trials would be failed too.
* **Output.** `TuneResult.write` writes a gains file: a ``[controller]`` table
  (``kind`` and every tuned field as a 4-list, plus the baseline's non-default options)
  and a ``[tuning]`` metadata table; `load_gains` reads and validates it, and
  ``scenario.with_controller(load_gains(path))`` runs any scenario with those gains.

Examples
--------
>>> from quadsmc.studies.tuning import search_space
>>> space = search_space("pid")
>>> len(space), space["proportional.roll"]
(12, Dimension(field='proportional', index=0, low=2.4, high=240.0, log=True))
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from quadsmc.core.schema import ConfigError, Spec, check, check_section
from quadsmc.vehicle.paper_model import CHANNELS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "DIVERGED_COST",
    "Dimension",
    "TuneResult",
    "add_parser",
    "cost_definition",
    "default_storage",
    "load_gains",
    "prepare_scenario",
    "run_cli",
    "search_space",
    "tune",
]

#: Default weight of the control-energy term: a tie-breaker. Ten times smaller than the
#: tracking term, so gains are bought for tracking, but a solution that spends twice the
#: torque energy for a 5 % lower ITAE does not win.
ENERGY_WEIGHT = 0.1
#: Default weight of the control total-variation (chattering) term: as small, for the same
#: reason; it keeps sliding-mode gains from buying ITAE with switching of the input.
CHATTERING_WEIGHT = 0.1
#: Cost of a run that stays bounded is capped here; diverged runs cost 1-2 times this.
DIVERGED_COST = 1e6
#: Floor of the baseline's normalisers (a channel the baseline tracks exactly).
NORM_FLOOR = 1e-12
#: Margin that keeps a sampled value off an open bound, as a fraction of the range.
OPEN_MARGIN = 1e-6
_SCALES = ("log", "linear")
#: Metric of `quadsmc.metrics.channel_metrics` behind each cost term.
_TERMS = (("tracking", "itae"), ("energy", "control_energy"), ("chattering", "control_tv"))
_ATTR = "quadsmc_tuning"


# ============================================================================ search space
@dataclass(frozen=True)
class Dimension:
    """One searched number: entry ``index`` (0 roll, 1 pitch, 2 yaw, 3 altitude) of the
    controller field ``field``, in [low, high] (the field's unit), log-uniform if ``log``."""

    field: str
    index: int
    low: float
    high: float
    log: bool


def _controller_class(name: str):
    from quadsmc.controllers import CONTROLLERS

    if name not in CONTROLLERS:
        raise ConfigError(
            f"unknown controller {name!r}: registered controllers are "
            f"{', '.join(sorted(CONTROLLERS))}"
        )
    return CONTROLLERS[name]


def _is_gain(spec: Spec) -> bool:
    return spec.kind == "vec4" and spec.low is not None and spec.low >= 0


def _inside(spec: Spec, lo: float, hi: float) -> tuple | None:
    """[lo, hi] clipped to the spec's bounds, open bounds kept out by OPEN_MARGIN."""
    if spec.low is not None:
        lo = max(lo, spec.low)
    if spec.high is not None:
        hi = min(hi, spec.high)
    if hi <= lo:
        return None
    margin = OPEN_MARGIN * (hi - lo)
    if spec.low is not None and spec.low_open and lo <= spec.low:
        lo = spec.low + margin
    if spec.high is not None and spec.high_open and hi >= spec.high:
        hi = spec.high - margin
    return lo, hi


def _reaches_simulation(ccls, fname: str, probe: tuple) -> bool:
    """Whether changing ``fname`` changes the packed kernel parameters or the initial
    controller state: a field that changes neither cannot change a run's cost."""
    from dataclasses import replace

    from quadsmc.vehicle.params import PlantParams

    model = PlantParams()
    x0, ref0 = np.zeros(12), np.zeros(24)
    try:
        a, b = ccls(), replace(ccls(), **{fname: probe})
        return not (
            np.array_equal(a.pack(model), b.pack(model))
            and np.array_equal(a.initial_state(x0, ref0, model), b.initial_state(x0, ref0, model))
        )
    except Exception:  # a controller that cannot be probed keeps all its gains
        return True


def _class_space(ccls) -> dict:
    """Field -> (per-entry (low, high) or None, log) for the class; explicit or derived."""
    defaults = ccls().to_dict()
    declared = getattr(ccls, "tuning_space", None)
    out = {}
    if declared is not None:
        for fname, item in declared.items():
            spec = ccls.specs.get(fname)
            if spec is None or spec.kind != "vec4":
                raise ConfigError(
                    f"{ccls.name}.tuning_space names {fname!r}, which is not a "
                    "four-number field of the controller"
                )
            try:
                lo, hi, scale = item
                lo, hi = float(lo), float(hi)
            except (TypeError, ValueError):
                raise ConfigError(
                    f"{ccls.name}.tuning_space[{fname!r}] = {item!r} must be "
                    "(low, high, 'log' | 'linear')"
                ) from None
            if scale not in _SCALES or not lo < hi or (scale == "log" and lo <= 0):
                raise ConfigError(
                    f"{ccls.name}.tuning_space[{fname!r}] = {item!r}: need "
                    "low < high, scale 'log' or 'linear', and low > 0 for log"
                )
            for v in (lo, hi):
                check(f"{ccls.name}.tuning_space[{fname!r}]", v, spec)
            out[fname] = ([(lo, hi)] * 4, scale == "log")
        return out
    for fname, spec in ccls.specs.items():
        if not _is_gain(spec):
            continue
        entries = [
            _inside(spec, d / 10.0, d * 10.0) if d > 0 else None
            for d in (float(x) for x in defaults[fname])
        ]
        if all(e is None for e in entries):
            continue
        probe = tuple(e[1] if e else d for e, d in zip(entries, defaults[fname]))
        if _reaches_simulation(ccls, fname, probe):
            out[fname] = (entries, True)  # type: ignore[assignment]  # None: channel not tuned
    return out


def search_space(controller_name: str, fields=None) -> dict:
    """The searched numbers of a controller.

    Parameters
    ----------
    controller_name : str
        A registered controller (``quadsmc.CONTROLLERS``).
    fields : iterable of str, optional
        Search only these fields (all tunable ones by default).

    Returns
    -------
    dict
        Parameter name ``"<field>.<channel>"`` -> `Dimension`, in the order of the
        controller's specs and of the channels (roll, pitch, yaw, altitude).

    Raises
    ------
    ConfigError
        Unknown controller, or a field that is not tunable (the message lists those that
        are).

    Examples
    --------
    >>> from quadsmc.studies.tuning import search_space
    >>> space = search_space("smc", ["slope"])
    >>> list(space)
    ['slope.roll', 'slope.pitch', 'slope.yaw', 'slope.altitude']
    >>> space["slope.altitude"]                  # [default / 10, default * 10], 1/s
    Dimension(field='slope', index=3, low=0.2, high=20.0, log=True)
    """
    ccls = _controller_class(controller_name)
    space = _class_space(ccls)
    if fields is not None:
        fields = list(dict.fromkeys(fields))
        bad = [f for f in fields if f not in space]
        if bad or not fields:
            what = (
                f"{bad[0]!r} is not a tunable field of {controller_name}"
                if bad
                else "no field given"
            )
            raise ConfigError(f"{what}: tunable fields are {', '.join(space) or '(none)'}")
        space = {f: space[f] for f in space if f in fields}
    out = {}
    for fname, (entries, log) in space.items():
        for i, e in enumerate(entries):
            if e is not None:
                out[f"{fname}.{CHANNELS[i]}"] = Dimension(fname, i, e[0], e[1], log)
    if not out:
        raise ConfigError(f"controller {controller_name} has no tunable gains")
    return out


# ============================================================================ cost
def cost_definition(
    energy_weight: float = ENERGY_WEIGHT, chattering_weight: float = CHATTERING_WEIGHT
) -> str:
    """The cost as one line of text (written into the gains file)."""
    return (
        f"J = 1/4 sum over roll, pitch, yaw, altitude of [ITAE/ITAE0 + {energy_weight:g} "
        f"energy/energy0 + {chattering_weight:g} TV(u)/TV0(u)], 0 = baseline gains on "
        f"the same scenario (baseline J = {1 + energy_weight + chattering_weight:g}); "
        f"diverged: {DIVERGED_COST:g} * (2 - fraction of the horizon survived)"
    )


class _Cost:
    """Normalised cost of results on one scenario, against the baseline's metrics."""

    def __init__(self, baseline, energy_weight: float, chattering_weight: float):
        from quadsmc.metrics.formulas import channel_metrics

        self.weights = {
            "tracking": 1.0,
            "energy": float(energy_weight),
            "chattering": float(chattering_weight),
        }
        if not baseline.ok:
            raise ConfigError(
                f"the baseline gains of {baseline.scenario.controller.name} "
                f"diverge on scenario {baseline.scenario.name!r} "
                f"({baseline.message}): the cost cannot be normalised; use "
                "another scenario or start from gains that hold"
            )
        m = channel_metrics(baseline)
        # A channel whose baseline metric is zero (e.g. an idle yaw on a short horizon)
        # cannot normalise that term; it is left out of the term's mean, so the baseline
        # still scores exactly 1 + w_e + w_c.
        self.norm = {
            c: {
                metric: float(m[c][metric])
                for _, metric in _TERMS
                if float(m[c][metric]) > NORM_FLOOR
            }
            for c in CHANNELS
        }

    def __call__(self, result) -> tuple:
        """(cost, user attributes) of one result."""
        from quadsmc.metrics.formulas import channel_metrics

        if result.ok:
            m = channel_metrics(result)
            terms = {}
            for term, metric in _TERMS:
                used = [c for c in CHANNELS if metric in self.norm[c]]
                terms[term] = (
                    sum(float(m[c][metric]) / self.norm[c][metric] for c in used) / len(used)
                    if used
                    else 0.0
                )
            cost = sum(self.weights[k] * v for k, v in terms.items())
            if math.isfinite(cost):
                return min(cost, DIVERGED_COST), {"status": "ok", **terms}
            message = "metrics are not finite"
        else:
            message = result.message
        sv = result.scenario.solver
        done = result.provenance.get("steps", 0) if not result.ok else sv.n_steps
        frac = min(max(float(done) / sv.n_steps, 0.0), 1.0)
        return DIVERGED_COST * (2.0 - frac), {"status": "diverged", "message": message}


def _run_batch(scenarios) -> list:
    # Indirection so tests can interrupt a batch.
    from quadsmc.sim.engine import simulate_batch

    return simulate_batch(scenarios)


# ============================================================================ scenario
def prepare_scenario(scenario, controller_name: str, overrides=()):
    """The scenario a study runs: ``scenario`` (a `quadsmc.Scenario`, a built-in
    name or a TOML path) under ``controller_name``. Its controller table is kept when it is
    of that kind (its options and gains are the baseline), else replaced by ``{"kind":
    controller_name}`` (the defaults); ``overrides`` (``FIELD=VALUE``) apply afterwards,
    so ``controller.*`` overrides set the tuned controller's baseline. Like
    `quadsmc.Scenario.with_controller`, it rebuilds a scenario object from its
    ``source`` configuration."""
    from quadsmc.scenario.model import Scenario, apply_overrides, read_scenario_file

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


# ============================================================================ study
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
        import datetime as _dt

        from quadsmc.core.provenance import git_commit, package_version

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

    def write(self, path) -> Path:
        """Write the gains file atomically; returns its path."""
        from quadsmc.sim.result import atomic_write_text

        path = Path(path)
        atomic_write_text(path, self.to_toml())
        return path


def _toml_value(v) -> str:
    import tomli_w

    if isinstance(v, (list, tuple)):  # inline, as the scenario files write gains
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return tomli_w.dumps({"v": v})[4:].rstrip("\n")


def _toml_table(name: str, table: dict) -> str:
    return f"[{name}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in table.items())


def default_storage(out) -> str:
    """SQLite URL of the study kept beside the gains file ``out``: ``tuned.toml`` ->
    ``sqlite:////abs/dir/tuned.db``."""
    out = Path(out)
    db = out.with_suffix(".db") if out.suffix != ".db" else out.with_name(out.name + ".db")
    return "sqlite:///" + str(db.resolve())


def _fingerprint(controller, scenario, space, energy_weight, chattering_weight, seed) -> dict:
    """What must match for a stored study to be continued (JSON-normalised)."""
    digest = hashlib.sha256(scenario.to_toml().encode()).hexdigest()
    fp = {
        "controller": controller,
        "scenario": scenario.name,
        "scenario_sha256": digest,
        "space": {k: [d.low, d.high, d.log] for k, d in space.items()},
        "energy_weight": float(energy_weight),
        "chattering_weight": float(chattering_weight),
        "seed": int(seed),
    }
    return json.loads(json.dumps(fp))


def _check_study(study, fp: dict) -> None:
    stored = study.user_attrs.get(_ATTR)
    if stored is None:
        if study.trials:
            raise ConfigError(
                f"study {study.study_name!r} in this storage was not made by "
                "quadsmc tune; use another --study-name or --storage"
            )
        study.set_user_attr(_ATTR, fp)
        return
    for key in fp:
        if stored.get(key) != fp[key]:
            what = {"scenario_sha256": "scenario configuration", "space": "search space"}.get(
                key, key
            )
            raise ConfigError(
                f"study {study.study_name!r} in this storage was made with a "
                f"different {what} ({stored.get(key)!r} vs {fp[key]!r} now); "
                "continue it with the same settings, or use another "
                "--study-name or --storage"
            )


def _requeue_stale(study) -> int:
    """Fail the trials a previous process asked but never told, and enqueue their
    parameters again; returns how many."""
    from optuna.trial import TrialState

    stale = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    for ft in stale:
        study.tell(ft.number, state=TrialState.FAIL)
    for ft in stale:
        study.enqueue_trial(
            dict(ft.params), user_attrs=dict(ft.user_attrs) | {"requeued_from": ft.number}
        )
    return len(stale)


@contextlib.contextmanager
def _quiet_optuna():
    import optuna

    old = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        yield
    finally:
        optuna.logging.set_verbosity(old)


def tune(
    controller_name: str,
    scenario,
    budget: int,
    storage: str | None = None,
    study_name: str | None = None,
    seed: int = 0,
    batch: int = 8,
    fields=None,
    progress: bool = True,
    energy_weight: float = ENERGY_WEIGHT,
    chattering_weight: float = CHATTERING_WEIGHT,
) -> TuneResult:
    """Tune a controller's gains on a scenario.

    Parameters
    ----------
    controller_name : str
        A registered controller.
    scenario : Scenario or str
        The tuning scenario (object, built-in name or TOML path); see
        `prepare_scenario` for which gains are the baseline. Use ``tuning``, not the
        scenario the gains are evaluated on.
    budget : int
        Total number of complete trials of the study, trials (a resumed study runs only
        ``budget - complete`` more). Range [1, inf).
    storage : str, optional
        Optuna storage URL, e.g. ``sqlite:///study.db`` (see `default_storage`); the
        study then survives the process and resumes. None: in memory.
    study_name : str, optional
        Default ``"<controller>-<scenario name>-seed<seed>"``.
    seed : int
        Seed of the TPE sampler, no unit. The same seed, budget and batch on a fresh
        storage give the same trials and the same best gains (a resumed study is not
        guaranteed to match an uninterrupted one).
    batch : int
        Trials evaluated per `quadsmc.simulate_batch` call, trials. Range [1, inf).
    fields : iterable of str or str, optional
        Tune only these fields (comma-separated string allowed); others stay at baseline.
    progress : bool
        Show a tqdm bar (on stderr, only when it is a terminal) with the best cost so far.
    energy_weight, chattering_weight : float
        w_e and w_c of the cost (dimensionless). Range [0, inf).

    Returns
    -------
    TuneResult

    Raises
    ------
    ConfigError
        Invalid arguments, baseline gains that diverge on the scenario, or a stored study
        made with different settings.

    Examples
    --------
    Six trials of the PID's proportional gains on a 1 s cut of the tuning scenario, in
    memory (the baseline gains are trial 0 and cost 1 + w_e + w_c = 1.2):

    >>> import quadsmc
    >>> from quadsmc.studies.tuning import tune
    >>> s = quadsmc.load_scenario("tuning", ["solver.t_final=1"])
    >>> res = tune("pid", s, budget=6, batch=3, fields="proportional", progress=False)
    >>> res.n_complete, res.n_new, round(res.baseline_cost, 6), len(res.space)
    (6, 6, 1.2, 4)
    >>> res.best_cost <= res.baseline_cost, list(res.table)   # the tuned field only
    (True, ['kind', 'proportional'])

    With a storage URL the study persists and a rerun resumes it (here: nothing left to
    do, so no new trial):

    >>> import pathlib, tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     url = "sqlite:///" + str(pathlib.Path(d) / "study.db")
    ...     first = tune("pid", s, budget=3, batch=3, storage=url, progress=False)
    ...     again = tune("pid", s, budget=3, batch=3, storage=url, progress=False)
    >>> first.n_new, again.n_new, again.n_complete
    (3, 0, 3)
    """
    import optuna
    from optuna.trial import TrialState
    from tqdm.auto import tqdm

    budget = check("budget", budget, Spec("int", low=1))
    batch = check("batch", batch, Spec("int", low=1))
    seed = check("seed", seed, Spec("int", low=0))
    energy_weight = check("energy_weight", energy_weight, Spec("float", low=0.0))
    chattering_weight = check("chattering_weight", chattering_weight, Spec("float", low=0.0))
    if isinstance(fields, str):
        fields = [f.strip() for f in fields.split(",") if f.strip()]
    space = search_space(controller_name, fields)
    scenario = prepare_scenario(scenario, controller_name)
    if scenario.solver.method != "rk4":
        scenario = scenario.with_overrides(["solver.method=rk4"])  # the batch integrator
    cost = _Cost(_run_batch([scenario])[0], energy_weight, chattering_weight)
    study_name = study_name or f"{controller_name}-{scenario.name}-seed{seed}"
    fp = _fingerprint(controller_name, scenario, space, energy_weight, chattering_weight, seed)
    base = scenario.controller

    with _quiet_optuna():
        sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True)
        study = optuna.create_study(
            storage=storage,
            study_name=study_name,
            sampler=sampler,
            direction="minimize",
            load_if_exists=True,
        )
        _check_study(study, fp)
        _requeue_stale(study)
        if not study.trials:
            study.enqueue_trial(
                {k: float(getattr(base, d.field)[d.index]) for k, d in space.items()},
                user_attrs={"baseline": True},
            )

        def complete():
            return study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))

        n_done = len(complete())
        n_new = 0
        bar = tqdm(
            total=budget,
            initial=min(n_done, budget),
            disable=None if progress else True,
            desc=f"tune {controller_name}",
            unit="trial",
            file=sys.stderr,
        )
        try:
            if n_done:
                bar.set_postfix(best=f"{study.best_value:.4g}")
            while n_done < budget:
                trials, scenarios = [], []
                try:
                    for _ in range(min(batch, budget - n_done)):
                        tr = study.ask()
                        trials.append(tr)
                        with warnings.catch_warnings():
                            # The baseline (trial 0) may lie outside a declared
                            # tuning_space; it is evaluated as given, on purpose.
                            warnings.filterwarnings("ignore", "Fixed parameter")
                            params = {
                                k: tr.suggest_float(k, d.low, d.high, log=d.log)
                                for k, d in space.items()
                            }
                        scenarios.append(
                            scenario.with_controller(_trial_table(base, space, params))
                        )
                    results = _run_batch(scenarios)
                    scored = [cost(r) for r in results]
                except BaseException:
                    _requeue_stale(study)  # leave the storage as a resume expects it
                    raise
                for tr, (value, attrs) in zip(trials, scored):
                    for k, v in attrs.items():
                        tr.set_user_attr(k, v)
                    study.tell(tr, value)
                n_done += len(trials)
                n_new += len(trials)
                bar.update(len(trials))
                bar.set_postfix(best=f"{study.best_value:.4g}")
        finally:
            bar.close()

    done = complete()
    best = study.best_trial
    baseline = [t for t in done if t.user_attrs.get("baseline")]
    return TuneResult(
        controller=controller_name,
        scenario=scenario.name,
        table=_trial_table(base, space, best.params),
        best_params=dict(best.params),
        best_cost=float(best.value),  # type: ignore[arg-type]  # a complete trial has one
        baseline_cost=float(baseline[0].value) if baseline else float("nan"),
        best_trial=best.number,
        n_complete=len(done),
        n_new=n_new,
        n_diverged=sum(t.user_attrs.get("status") == "diverged" for t in done),
        n_failed=len(study.get_trials(deepcopy=False, states=(TrialState.FAIL,))),
        budget=budget,
        seed=seed,
        energy_weight=energy_weight,
        chattering_weight=chattering_weight,
        study_name=study_name,
        storage=storage,
        space=space,
        normalisers=cost.norm,
        cost=cost_definition(energy_weight, chattering_weight),
        study=study,
    )


# ============================================================================ gains files
def load_gains(path) -> dict:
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
    from quadsmc.controllers import CONTROLLERS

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


# ============================================================================ command line
def add_parser(subparsers):
    """Add the ``tune`` subcommand to the ``quadsmc`` command line's subparsers."""
    import argparse

    p = subparsers.add_parser(
        "tune",
        help="tune a controller's gains (Optuna TPE); write a gains file",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Search CONTROLLER's gains on a tuning scenario with Optuna's TPE "
        "sampler and write the best as a gains file (TOML with a [controller] "
        "table and [tuning] metadata).\n\n"
        "cost = 1/4 sum over roll, pitch, yaw, altitude of ITAE/ITAE0 + w_e "
        "energy/energy0 + w_c TV(u)/TV0(u),\nwhere 0 means the baseline gains "
        "(the scenario's own controller table when it is of kind CONTROLLER, "
        "else CONTROLLER's defaults) on the same scenario, so the baseline "
        "scores 1 + w_e + w_c; a diverged run costs 1e6-2e6. The baseline is "
        "trial 0.\n\n"
        "The study is kept in SQLite beside the gains file: rerunning the same "
        "command resumes it (--budget is the total; interrupted trials are "
        "evaluated again).",
        epilog="example: quadsmc tune pid --scenario tuning --budget 200 --out pid.toml\n"
        "then in Python: scenario.with_controller(quadsmc.studies.tuning.load_gains("
        "'pid.toml'))",
    )
    p.add_argument(
        "controller",
        metavar="CONTROLLER",
        help="registered controller name (e.g. pid, asotbsmc; an unknown name lists them)",
    )
    p.add_argument(
        "--scenario",
        default="tuning",
        metavar="S",
        help="tuning scenario: built-in name or TOML path (default: tuning, "
        "which differs from the paper scenario the gains are evaluated on)",
    )
    p.add_argument(
        "--budget",
        type=int,
        required=True,
        metavar="N",
        help="total number of complete trials of the study (a resumed study "
        "runs only the missing ones)",
    )
    p.add_argument(
        "--out",
        metavar="FILE.toml",
        help="gains file to write (default: tuned-CONTROLLER-SCENARIO.toml)",
    )
    p.add_argument(
        "--storage",
        metavar="URL",
        help="Optuna storage URL (default: sqlite:///FILE.db beside --out, "
        "FILE being --out without .toml)",
    )
    p.add_argument(
        "--study-name",
        metavar="NAME",
        help="study name in the storage (default: CONTROLLER-SCENARIO-seedK)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="K",
        help="TPE sampler seed (default 0); a fresh study with the same seed, "
        "budget and batch finds the same gains",
    )
    p.add_argument(
        "--batch",
        type=int,
        default=8,
        metavar="B",
        help="trials simulated per compiled batch call (default 8)",
    )
    p.add_argument(
        "--fields",
        metavar="a,b",
        help="tune only these controller fields, comma-separated (default: "
        "every tunable gain; an unknown name lists them)",
    )
    p.add_argument(
        "--energy-weight",
        type=float,
        default=ENERGY_WEIGHT,
        metavar="W",
        help=f"w_e, weight of the control-energy term (default {ENERGY_WEIGHT})",
    )
    p.add_argument(
        "--chattering-weight",
        type=float,
        default=CHATTERING_WEIGHT,
        metavar="W",
        help=f"w_c, weight of the control total-variation term (default {CHATTERING_WEIGHT})",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a field of the tuning scenario, e.g. --set "
        "solver.t_final=10, or the baseline: --set controller."
        "integral=[8,8,8,8] (repeatable)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def run_cli(args) -> int:
    """Run ``quadsmc tune`` from parsed arguments; returns the exit status (0)."""
    fields = None
    if args.fields is not None:
        fields = [f.strip() for f in args.fields.split(",") if f.strip()]
        if not fields:
            raise ConfigError(f"--fields {args.fields!r} names no field")
    scenario = prepare_scenario(args.scenario, args.controller, args.set)
    out = Path(args.out or f"tuned-{args.controller}-{scenario.name}.toml")
    if out.is_dir():
        raise ConfigError(f"--out {str(out)!r} is a directory; give a FILE.toml")
    storage = args.storage or default_storage(out)
    result = tune(
        args.controller,
        scenario,
        args.budget,
        storage=storage,
        study_name=args.study_name,
        seed=args.seed,
        batch=args.batch,
        fields=fields,
        progress=not args.no_progress,
        energy_weight=args.energy_weight,
        chattering_weight=args.chattering_weight,
    )
    result.write(out)
    print(
        f"{args.controller} on {scenario.name!r}: best cost {result.best_cost:.6g} (baseline "
        f"{result.baseline_cost:.6g}), trial {result.best_trial}; {result.n_complete} "
        f"complete trials ({result.n_new} new, {result.n_diverged} diverged)"
    )
    print(f"wrote {out} (study {result.study_name!r} in {storage})")
    return 0
