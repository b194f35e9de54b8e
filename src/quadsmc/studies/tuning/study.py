"""The study itself (`tune`): Optuna's TPE through ask and tell, each batch of trials one
`quadsmc.simulate_batch` call, the baseline gains trial 0, resumable from its storage.
"""

from __future__ import annotations

import contextlib
import random
import sys
import time
import warnings
from collections.abc import Iterable

from quadsmc.core.schema import ConfigError, Spec, check
from quadsmc.scenario.model import Scenario
from quadsmc.sim.engine import simulate_batch
from quadsmc.studies.tuning.cost import CHATTERING_WEIGHT, ENERGY_WEIGHT, _Cost, cost_definition
from quadsmc.studies.tuning.gains import TuneResult
from quadsmc.studies.tuning.scenario import _trial_table, prepare_scenario
from quadsmc.studies.tuning.space import search_space
from quadsmc.studies.tuning.storage import (
    WORKER,
    _check_study,
    _fingerprint,
    _quiet_optuna,
    _requeue_stale,
    heartbeat,
    this_worker,
)


def _run_batch(scenarios) -> list:
    # Indirection so tests can interrupt a batch (patching the package's name reaches it).
    return simulate_batch(scenarios)


def tune(
    controller_name: str,
    scenario: Scenario | str,
    budget: int,
    storage: str | None = None,
    study_name: str | None = None,
    seed: int = 0,
    batch: int = 8,
    fields: Iterable[str] | str | None = None,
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
    # heavy: optuna (and its tqdm) imported when a study runs
    import optuna
    from optuna.trial import TrialState
    from sqlalchemy.exc import SQLAlchemyError  # optuna's RDB layer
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
        study = _open_study(optuna, storage, study_name, sampler)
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
        worker = this_worker()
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
                # a worker that died meanwhile (here or on another host): its trials first
                _requeue_stale(study)
                trials, scenarios = [], []
                try:
                    for _ in range(min(batch, budget - n_done)):
                        tr = study.ask()
                        tr.set_user_attr(WORKER, worker)  # whose it is, for _requeue_stale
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
                    with heartbeat(trials):  # other hosts' workers see these are alive
                        results = _run_batch(scenarios)
                    scored = [cost(r) for r in results]
                except BaseException:
                    with contextlib.suppress(Exception):  # the storage may be what failed
                        _requeue_stale(study, trials)  # this process's: as a resume expects
                    raise
                for tr, (value, attrs) in zip(trials, scored):
                    for k, v in attrs.items():
                        tr.set_user_attr(k, v)
                    study.tell(tr, value)
                # other workers on the same study count too (they share the budget)
                n_done = len(complete())
                n_new += len(trials)
                bar.update(len(trials))
                bar.set_postfix(best=f"{study.best_value:.4g}")
        except (SQLAlchemyError, optuna.exceptions.StorageInternalError) as exc:
            # a full disk or a storage made read-only mid-study: the trials told are kept
            raise OSError(
                f"storage {storage!r} could not be written ({_storage_cause(exc)}); the "
                "trials completed before are kept in it: rerun to resume"
            ) from None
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
        best_cost=float(best.value),  # a complete trial has one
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


def _open_study(optuna, storage, study_name, sampler):
    """The study in ``storage`` (made if new). Several workers starting at once race to
    create the storage's tables and the study: the loser retries (the tables and the study
    are there by then); a storage that cannot be opened is one ConfigError."""
    from sqlalchemy.exc import SQLAlchemyError  # optuna's RDB layer

    for attempt in range(8):
        try:
            return optuna.create_study(
                storage=storage,
                study_name=study_name,
                sampler=sampler,
                direction="minimize",
                load_if_exists=True,
            )
        except (
            SQLAlchemyError,
            optuna.exceptions.DuplicatedStudyError,
            optuna.exceptions.StorageInternalError,
        ) as exc:
            # another worker made the tables or the study meanwhile (SQLite's messages)
            racing = any(m in str(exc) for m in ("already exists", "locked", "UNIQUE constraint"))
            if attempt == 7 or not racing:
                raise ConfigError(
                    f"storage {storage!r} cannot hold the study: {_storage_cause(exc)}"
                ) from None
            time.sleep(0.1 * (attempt + 1) + random.random() * 0.1)
        except (ValueError, ImportError, ModuleNotFoundError) as exc:  # a malformed URL
            raise ConfigError(
                f"storage {storage!r} is not a storage URL Optuna opens: {exc}"
            ) from None
    raise AssertionError("unreachable")


def _storage_cause(exc: BaseException) -> str:
    """The storage's own words for ``exc`` (Optuna wraps the database's error, such as
    "attempt to write a readonly database" or "database or disk is full", in a generic
    one), on one line."""
    while exc.__cause__ is not None:
        exc = exc.__cause__
    text = str(getattr(exc, "orig", None) or exc)
    return text.split("\n")[0].split(" (Background on this error")[0]
