"""A study kept in an Optuna storage: where by default (`default_storage`), the settings
it was made with (refused if they differ), and the trials a killed process left running
(failed and enqueued again, so a resume evaluates them first).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
from pathlib import Path

from quadsmc.core.schema import ConfigError

_ATTR = "quadsmc_tuning"


def default_storage(out: str | Path) -> str:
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
    from optuna.trial import TrialState  # heavy: imported with the study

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
