"""One chunk of a study, the unit of work (in this process, in a thread or on a Dask
worker): its runs simulated in one compiled batch and measured, as columns for its Parquet
file.

The proposed controller on the ideal plant takes the fast path
(`quadsmc.studies.mc_fast`); any other chunk the general path here: a `Scenario`
per run, `quadsmc.simulate_batch`, then `quadsmc.metrics.flat_metrics` of each run on its
own. Metrics use the saved samples at ``save_every``, so chattering metrics differ from a
full-rate run.
"""

from __future__ import annotations

import contextlib
import threading

from quadsmc.metrics.formulas import flat_metrics
from quadsmc.sim.engine import simulate_batch
from quadsmc.studies import mc_fast
from quadsmc.studies.montecarlo.study import Study


def _columns(rows: list) -> dict:
    """Row dicts as columns, in order of first appearance; None where a row lacks a key (a
    run that failed has no metrics)."""
    names = list(dict.fromkeys(k for r in rows for k in r))
    return {k: [r.get(k) for r in rows] for k in names}


def chunk_rows(study: Study, controller: str, k: int, serial: bool = False) -> dict:
    """Simulate chunk ``k`` of ``controller`` (one compiled batch) and return its columns
    (name -> one value per run, the same shape on the fast path
    `quadsmc.studies.mc_fast` and the general path): the unit of work, in this
    process or on a Dask worker. ``serial``: the fast path's kernel and metrics on the
    calling thread only, the GIL released, so that several chunks run at once in threads
    (`quadsmc.studies.montecarlo.threads`); a chunk that falls back to the general path
    then waits for the general-path batches of the other threads (a parallel region
    each)."""
    idx = range(k * study.chunk, min((k + 1) * study.chunk, study.runs))
    plan = mc_fast.plan_for(study, controller)
    if plan is not None:  # sampled straight into the packed arrays, metrics compiled
        cols = mc_fast.chunk_columns(study, controller, list(idx), plan, serial)
        if cols is not None:
            return cols
    pairs = [study.run_scenario(controller, i) for i in idx]
    with _PARALLEL_REGION if serial else contextlib.nullcontext():
        results = simulate_batch([s for s, _ in pairs])
    rows = []
    for i, (s, vals), r in zip(idx, pairs, results):
        row = {
            "controller": controller,
            "run": i,
            "status": r.status,
            "message": r.message,
            **{f"vary.{name}": v for name, v in vals.items()},
        }
        if r.ok:
            w = study.window or s.report.get("metrics_window")
            if w:
                w = (max(w[0], float(r.t[0])), min(w[1], float(r.t[-1])))
            row.update(flat_metrics(r, w))
        rows.append(row)
    return _columns(rows)


#: Held around the general path's compiled batches while chunks run in threads: numba's
#: threading layers do not all allow parallel regions launched from two threads at once.
_PARALLEL_REGION = threading.Lock()
