"""A study kept in an Optuna storage: where by default (`default_storage`), the settings
it was made with (refused if they differ), and the trials a killed process left running
(failed and enqueued again, so a resume evaluates them first).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import json
import os
import socket
import threading
import time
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


#: The user attribute that names the process evaluating a trial (``host:pid``).
WORKER = "worker"
#: The user attribute a worker refreshes on its running trials every `HEARTBEAT_S`: the
#: time (Unix seconds, the worker's clock) it last said it is alive.
HEARTBEAT = "heartbeat"
#: How often a worker refreshes `HEARTBEAT` on the trials it evaluates, s.
HEARTBEAT_S = 20.0
#: A running trial of another host (whose process cannot be asked) counts as abandoned
#: when its last heartbeat is this old, s: several beats missed, with room for the hosts'
#: clocks to differ by a minute or two.
GRACE_S = 300.0
#: ... and, when it has no heartbeat (an older quadsmc's), after this long since it
#: started, s: a batch takes seconds to minutes.
STALE_AFTER_S = 3600.0
#: ... and one that names no worker (an older quadsmc's) after this long, s: a live worker
#: names its trial within microseconds of asking for it.
UNNAMED_AFTER_S = 60.0


def this_worker() -> str:
    """``host:pid`` of this process (what `WORKER` records)."""
    return f"{socket.gethostname()}:{os.getpid()}"


def _abandoned(trial) -> bool:
    """Whether a RUNNING trial's process is gone: on this host, its pid is not alive; on
    another, its last heartbeat is `GRACE_S` old (with none, it started `STALE_AFTER_S`
    ago); named by no worker, it started `UNNAMED_AFTER_S` ago."""
    named = WORKER in trial.user_attrs
    host, _, pid = str(trial.user_attrs.get(WORKER, "")).rpartition(":")
    if host == socket.gethostname() and pid.isdigit():
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            return False  # alive, another user's
        return False
    beat = trial.user_attrs.get(HEARTBEAT)
    if isinstance(beat, (int, float)):
        return time.time() - float(beat) > GRACE_S
    start = trial.datetime_start
    if start is None:
        return True
    now = _dt.datetime.now(start.tzinfo)
    return (now - start).total_seconds() > (STALE_AFTER_S if named else UNNAMED_AFTER_S)


def _requeue_stale(study, trials=None) -> int:
    """Fail the running trials whose process is gone (`_abandoned`; or ``trials``, this
    process's own, when it stops before telling them) and enqueue their parameters again,
    so another worker or a resume evaluates them first; returns how many. A trial another
    live process is evaluating is left alone: several ``quadsmc tune`` share a study."""
    from optuna.trial import TrialState  # heavy: imported with the study

    if trials is None:
        running = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
        stale = [ft for ft in running if _abandoned(ft)]
    else:
        mine = {t.number for t in trials}
        stale = [
            ft
            for ft in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
            if ft.number in mine
        ]
    for ft in stale:
        study.tell(ft.number, state=TrialState.FAIL)
    for ft in stale:
        study.enqueue_trial(
            dict(ft.params), user_attrs=dict(ft.user_attrs) | {"requeued_from": ft.number}
        )
    return len(stale)


@contextlib.contextmanager
def heartbeat(trials, every: float = HEARTBEAT_S):
    """While the ``with`` block runs (a batch being evaluated), refresh `HEARTBEAT` on
    ``trials`` every ``every`` seconds from a background thread, so that workers on other
    hosts can tell a live worker's trials from a dead one's (`_abandoned`). A beat the
    storage refuses (busy, or gone) is skipped: the batch's own writes report a storage
    that has failed."""

    def beat():
        for tr in trials:
            with contextlib.suppress(Exception):
                tr.set_user_attr(HEARTBEAT, time.time())

    stop = threading.Event()

    def loop():
        while not stop.wait(every):
            beat()

    beat()
    thread = threading.Thread(target=loop, name="quadsmc-tune-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


@contextlib.contextmanager
def _quiet_optuna():
    import optuna

    old = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        yield
    finally:
        optuna.logging.set_verbosity(old)
