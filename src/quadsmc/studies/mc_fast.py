"""The fast path of a Monte Carlo chunk: sampled runs packed without scenarios, integrated
by the lane kernel in record mode, their metrics compiled (`quadsmc.metrics.compiled`).

The general path (`quadsmc.studies.montecarlo.chunks.chunk_rows`) builds, validates and
packs a `Scenario` per run and keeps its trajectory until its metrics are computed: about
1 ms of Python and 1 MB per run. Here
each varied field gets a *setter* that writes the drawn values straight into the packed
arrays of the nominal run, found when the plan is made:

* ``plant.<field>``: the plant part of the packed vehicle, from
  ``dataclasses.replace(plant, field=value).pack()`` (a few microseconds per run);
* any other field that moves exactly one packed number, and by its own value (a
  disturbance amplitude, a controller gain, an initial state the controller's initial
  state does not depend on): that entry, for the whole chunk at once.

The plan is accepted only if, for three runs, the arrays it builds equal bit for bit those
of ``engine.pack(study.run_scenario(...))``, if the lane kernel can run them (ASOTBSMC on
the ideal plant, `quadsmc.sim.lanes.option_key`) and if every run keeps the scenario's
reference and the times of its disturbances (so one metrics plan serves all); otherwise
`plan_for` returns None and the chunk takes the general path. Both paths give the same
rows up to rounding (1e-9 relative asserted, tests/metrics/test_fastmetrics.py); a study always
takes the
same path.

A run's row depends on the run alone, bit for bit, not on the chunk, its size, the lane or
block the run gets, the thread or the process (so a resumed study, or one run with another
``--chunk``, in threads or on Dask, stores what an uninterrupted one does;
tests/studies/test_montecarlo.py): the lanes of a block are independent, the kernel's option set
is the run's own (`chunk_columns` runs the runs of a chunk that differ in it apart), and
the metrics are compiled without reassociation (`quadsmc.metrics.compiled`).

The runs go through the engine (`quadsmc.sim.engine.run_record`), which saves the lane
kernel's record of every sample instead of the trajectory. The study is read through its
methods and attributes only (`quadsmc.studies.montecarlo.study.Study`): this module imports
nothing of `quadsmc.studies.montecarlo`, which imports it.
"""

from __future__ import annotations

import dataclasses
import re
import threading
import weakref

import numpy as np

from quadsmc.core.schema import ConfigError
from quadsmc.inputs.disturbances import DIST_AMPLITUDE
from quadsmc.metrics import compiled as fastmetrics
from quadsmc.sim import engine, lanes
from quadsmc.sim.backends import Record
from quadsmc.sim.result import failure_message

_PLANS: dict = {}
_LOCK = threading.Lock()
#: Fields a setter may serve: what the packed arrays of a run hold and the fast path reads
#: per run (a solver or report field, say, moves a packed number too but changes what the
#: kernel integrates or what the metrics are of).
_FAST_FIELDS = re.compile(r"(plant|initial|controller)\.[\w.]+|disturbance\.\d+\.amplitude")
_ARRAYS = ("y0", "pp", "cp", "dtab")


@dataclasses.dataclass
class FastPlan:
    """How to pack chunk runs of one controller of a study, and the shared metrics set-up."""

    base: object  # the nominal run's Packed
    setters: tuple  # per varied field: ("plant", name) or ("entry", array, flat index)
    option_key: tuple  # lanes.option_key of the nominal run
    labels: tuple
    t: np.ndarray  # sample times, s
    metrics: object  # fastmetrics.Plan
    n_plant: int  # leading entries of pp that are the plant's
    ttab: np.ndarray  # lanes.time_table of the horizon (the runs differ in amplitudes only)
    scratch: threading.local = dataclasses.field(default_factory=threading.local)

    def record(self, n_blocks):
        """The kernel's record for ``n_blocks`` blocks: one array per thread, reused by its
        chunks. A fresh 64 MB record per chunk cost its page faults, which the kernel's
        threads take in turn: 20-25 % of a chunk's time on 2 cores (docs/performance.md).
        Every sample of a finished run is written before it is read, so nothing of an
        earlier chunk is seen."""
        rec = getattr(self.scratch, "rec", None)
        if rec is None or rec.shape[0] < n_blocks:
            rec = self.scratch.rec = np.empty((n_blocks, lanes.N_REC * lanes.L, self.t.size))
        return rec[:n_blocks]


def plan_for(study, controller):
    """The `FastPlan` of ``controller``'s runs in ``study``, or None (general path)."""
    key = (id(study), controller)
    with _LOCK:  # Dask may run several chunks of one study in threads of one worker
        if key not in _PLANS:
            _PLANS[key] = _make_plan(study, controller)
            weakref.finalize(study, _PLANS.pop, key, None)  # the id may be reused later
        return _PLANS[key]


def _make_plan(study, controller):
    solver = study.base.solver
    if solver.kernel in ("scalar", "gpu") or solver.method != "rk4":
        return None  # the study's chunks run through simulate_batch, on the kernel named
    nominal = study.scenario_with(controller, {})
    base = engine.pack(nominal)
    held = solver.sign_evaluation == "held"
    okey = lanes.option_key(base, held)
    if okey is None:
        return None
    setters = []
    for v in study.varies:
        s = _setter(study, controller, base, v)
        if s is None:
            return None
        setters.append(s)
    every = study.save_every
    if solver.n_steps % every:
        return None  # the last sample would not be a step of the record
    n_save = solver.n_steps // every + 1
    t = engine.sample_times(solver, every, n_save)
    window = study.window or nominal.report.get("metrics_window")
    if window:
        window = (max(window[0], float(t[0])), min(window[1], float(t[-1])))
    try:
        mplan = fastmetrics.plan(nominal, t, window)
    except ValueError:
        return None
    fp = FastPlan(
        base,
        tuple(setters),
        okey,
        base.labels,
        t,
        mplan,
        nominal.plant.pack().size,
        lanes.time_table(
            base.rtab, base.dtab, float(solver.t_start), float(solver.dt), solver.n_steps
        ),
    )
    for i in range(min(3, study.runs)):  # the setters must rebuild engine.pack exactly
        vals = _values(study, [i])
        arrays = _arrays(study, fp, vals)
        run = study.run_scenario(controller, i)[0]
        ref = engine.pack(run)
        if not (
            run.solver == nominal.solver
            and run.report == nominal.report
            and all(np.array_equal(arrays[a][0], getattr(ref, a)) for a in _ARRAYS)
            and np.array_equal(ref.rtab, base.rtab)
            and np.array_equal(ref.limits, base.limits)
        ):
            return None
    return fp


def _setter(study, controller, base, vary):
    f = vary.field
    if not _FAST_FIELDS.fullmatch(f):
        return None
    if f.startswith("plant.") and f.count(".") == 1:
        return ("plant", f.split(".", 1)[1])
    # Probe with two drawn values: the field must move one packed number, to the value.
    draws = [vary.draw(np.random.default_rng(seed), study.nominals[f]) for seed in (1, 2)]
    hit: tuple | None = None
    for value in draws:
        try:
            p = engine.pack(study.scenario_with(controller, {f: value}))
        except ConfigError:
            return None  # a probe the field's range refuses: let the general path decide
        if not np.array_equal(p.rtab, base.rtab):
            return None
        moved = [
            (a, np.flatnonzero(getattr(p, a).ravel() != getattr(base, a).ravel())) for a in _ARRAYS
        ]
        moved = [(a, idx) for a, idx in moved if idx.size]
        if len(moved) != 1 or moved[0][1].size != 1:
            return None
        a, idx = moved[0][0], int(moved[0][1][0])
        if getattr(p, a).ravel()[idx] != value or (hit and hit != (a, idx)):
            return None
        if a == "dtab" and idx % base.dtab.shape[1] != DIST_AMPLITUDE:
            return None  # a time, frequency or phase: the shared plans would not hold
        hit = (a, idx)
    return None if hit is None else ("entry", *hit)


def _values(study, idx):
    return [study.values(i) for i in idx]


def _arrays(study, fp, vals):
    n = len(vals)
    out = {a: np.repeat(getattr(fp.base, a)[None], n, axis=0) for a in _ARRAYS}
    plant = None
    for v, s in zip(study.varies, fp.setters):
        col = [row[v.field] for row in vals]
        if s[0] == "entry":
            arr = out[s[1]]
            arr.reshape(n, -1)[:, s[2]] = col
        else:
            if plant is None:
                plant = [dict() for _ in range(n)]
            for d, x in zip(plant, col):
                d[s[1]] = x
    if plant is not None:
        p0 = study.base.plant
        out["pp"][:, : fp.n_plant] = [dataclasses.replace(p0, **d).pack() for d in plant]
    return out


def chunk_columns(study, controller, idx, fp, serial=False):
    """Columns (name -> list or pyarrow array) of the runs ``idx`` of ``controller``: what
    `quadsmc.studies.montecarlo.chunks.chunk_rows` returns, for the Parquet file; None when
    a drawn value is outside its field's range (the general path then raises the
    scenario's error).
    ``serial``: kernel and metrics on the calling thread, the GIL released."""
    vals = _values(study, idx)
    for v in study.varies:  # the schema's ranges, at the chunk's extremes (they are intervals)
        col = [row[v.field] for row in vals]
        for x in (min(col), max(col)):
            try:
                study.scenario_with(controller, {v.field: x})
            except ConfigError:
                return None  # the general path reports it, at the run that has it
    arr = _arrays(study, fp, vals)
    n = len(idx)
    # The kernel's option set, of each run alone: a chunk's runs that share one run
    # together (lanes are independent), so no run's result depends on its chunk-mates
    # (with the set of the whole chunk, a run with gamma = 0.6 would take the fifth root
    # alone and log and exp beside a run with another gamma).
    groups: dict = {}
    for r in range(n):
        key = lanes.chunk_key(fp.option_key, arr["pp"][r : r + 1], arr["cp"][r : r + 1])
        groups.setdefault(key, []).append(r)
    info = np.zeros((n, 4))
    metrics = np.empty((n, len(fastmetrics.NAMES)))
    for key, rows in groups.items():
        sel = np.array(rows) if len(groups) > 1 else slice(None)
        info[sel], metrics[sel] = _simulate(
            study, fp, key, {a: v[sel] for a, v in arr.items()}, serial
        )
    status, message = zip(*(failure_message(info[r], fp.labels, fp.base.limits) for r in range(n)))
    cols = {
        "controller": [controller] * n,
        "run": list(idx),
        "status": list(status),
        "message": list(message),
    }
    for v in study.varies:
        cols[f"vary.{v.field}"] = [row[v.field] for row in vals]
    import pyarrow as pa  # heavy: imported with the first chunk's columns

    failed = np.array([s != "ok" for s in status])
    for j, name in enumerate(fastmetrics.NAMES):  # float64 even when every run failed
        cols[name] = pa.array(metrics[:, j], type=pa.float64(), mask=failed)
    return cols


def _simulate(study, fp, key, arr, serial):
    """(info, metrics) of the runs of the packed arrays ``arr`` (name -> stacked array):
    one run of the engine for the lane option set ``key`` saving the lane kernel's record
    of every sample (`quadsmc.sim.engine.run_record`, what to save: a
    `quadsmc.sim.backends.Record`), then `fastmetrics.batch_metrics` over it."""
    n = arr["y0"].shape[0]
    arrays = {
        **arr,
        "rtab": np.repeat(fp.base.rtab[None], n, axis=0),
        "limits": fp.base.limits,
    }
    record = Record(fp.record(lanes.n_blocks(n)), fp.ttab)
    W, info = engine.run_record(arrays, study.base.solver, key, study.save_every, record, serial)
    return info, fastmetrics.batch_metrics(W, record.buffer, info, n, fp.t, fp.metrics, serial)
