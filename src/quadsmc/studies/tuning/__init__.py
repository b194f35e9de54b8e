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

The package: `space` (the search space), `cost` (the cost), `scenario` (the baseline and
the trials' tables), `storage` (the study's storage and resume), `study` (`tune`), `gains`
(`TuneResult`, gains files) and `cli` (``quadsmc tune``). Every name the former module
defined or used is here.

Examples
--------
>>> from quadsmc.studies.tuning import search_space
>>> space = search_space("pid")
>>> len(space), space["proportional.roll"]
(12, Dimension(field='proportional', index=0, low=2.4, high=240.0, log=True))
"""

from __future__ import annotations

# Every name of the former module: the public ones (__all__) and, marked noqa, the
# private ones the code and tests use.
from quadsmc.core.schema import ConfigError, Spec, check, check_section  # noqa: F401
from quadsmc.studies import _seams
from quadsmc.studies.tuning import study
from quadsmc.studies.tuning.cli import add_parser, run_cli
from quadsmc.studies.tuning.cost import (  # noqa: F401
    _TERMS,
    CHATTERING_WEIGHT,
    DIVERGED_COST,
    ENERGY_WEIGHT,
    NORM_FLOOR,
    _Cost,
    cost_definition,
)
from quadsmc.studies.tuning.gains import TuneResult, _toml_table, _toml_value, load_gains, tomllib  # noqa: F401
from quadsmc.studies.tuning.scenario import _listify, _table_of, _trial_table, prepare_scenario  # noqa: F401
from quadsmc.studies.tuning.space import (  # noqa: F401
    _SCALES,
    OPEN_MARGIN,
    Dimension,
    _class_space,
    _controller_class,
    _inside,
    _is_gain,
    _reaches_simulation,
    search_space,
)
from quadsmc.studies.tuning.storage import (  # noqa: F401
    _ATTR,
    _check_study,
    _fingerprint,
    _quiet_optuna,
    _requeue_stale,
    default_storage,
)
from quadsmc.studies.tuning.study import (
    _run_batch,  # noqa: F401
    tune,
)
from quadsmc.vehicle.paper_model import CHANNELS  # noqa: F401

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

# Patching `_run_batch` on the package patches the one `tune` calls (tests interrupt a
# batch that way): quadsmc.studies._seams.
_seams.forward(__name__, {"_run_batch": study})
