"""Monte Carlo robustness studies: many runs of one scenario with sampled parameters.

``--vary FIELD=SPEC`` samples a scenario field per run: ``A..B`` uniform on [A, B],
``±P%`` (or ``+-P%``) uniform within P % of the scenario's value, ``N(MU,SIGMA)`` normal.
Run i of a study with seed S draws its values from ``SeedSequence(S, spawn_key=(i,))``: any
single run is regenerated from the study seed and its index alone
(`regenerate`), and several controllers see identical samples.

Runs are simulated in chunks (one compiled batch call each, memory bounded by the chunk),
their samples, status and metrics written to one Parquet file per chunk and controller,
each atomically, so a killed study resumes where it stopped and never duplicates or loses a
run; the study's configuration is stored beside them and a rerun with another
configuration is refused. Sampled plant fields leave the controllers' design model at the
scenario's nominal plant (robustness to model error). Metrics use the saved samples at
``save_every`` (by default every `SAVE_INTERVAL_S`, 100 Hz), so chattering metrics differ
from a full-rate run. No trajectory is kept: the proposed controller on the
ideal plant takes the fast path (`quadsmc.studies.mc_fast`); when every controller of a study takes
it, chunks run in one thread per core, else one chunk at a time on all cores.

A store is reproducible bit for bit: every column of every run is the same whatever the
chunk size, the number of threads, Dask or a resume after a kill (tests/studies/test_montecarlo.py
compares them with the bits of the floats, NaN in the same places). On the fast path a
run's row depends on the run alone (`quadsmc.studies.mc_fast`: independent lanes, the run's own
kernel options, metrics compiled without reassociation, so whichever compiled copy a
process runs gives the same bits); on the general path each run is simulated and measured
on its own. One exception, across chunk sizes only: with ``solver.kernel = "auto"`` the
general path gives a chunk of at least 16 runs the lane kernel can run (the proposed
controller on the ideal plant, in a study whose varied fields the fast path cannot set) to
the lane kernel, with the options its runs share (`quadsmc.sim.lanes.batch_key`), and a
smaller chunk to the scalar kernel; such a study stored with another ``--chunk`` has the
same statuses, messages and samples, and metrics that agree to the two kernels' rounding:
1e-9 relative asserted (as between the kernels in tests/sim/test_lanes.py), 6e-14 measured
over 3 s; its resumes and Dask runs (the same chunks) are still bit for bit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from quadsmc.scenario.model import Scenario

import contextlib
import hashlib
import json
import math
import os
import re
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quadsmc.core.schema import ConfigError

FAILURE = "a run fails when it diverges (a state leaves its limit or becomes non-finite)"
#: The saved-sample interval of a study's runs by default, s: fine enough for the tracking
#: metrics and the high-frequency power above 10 Hz (Nyquist 50 Hz), coarse enough that the
#: metrics stay a small part of a run's cost whatever the step.
SAVE_INTERVAL_S = 0.01
#: Default runs per chunk on the fast path (its record: 0.5 MB per run of the paper).
FAST_CHUNK = 128
#: Default runs per chunk on the general path (each run's trajectory and signals in flight).
GENERAL_CHUNK = 32


@dataclass(frozen=True)
class Vary:
    """One sampled field: ``kind`` uniform, relative or normal with parameters a, b.

    Usually made by `parse_vary` from ``--vary`` text.

    Attributes
    ----------
    field : str
        Dotted scenario field holding a number (``plant.mass``, ``initial.roll``,
        ``disturbance.3.amplitude``).
    kind : str
        ``uniform`` on [a, b], ``relative`` (uniform within a fraction ``a`` of the
        scenario's value; ``b`` unused) or ``normal`` (mean a, standard deviation b).
    a, b : float
        The distribution's parameters, in the unit of the field (dimensionless for
        ``relative``'s fraction ``a``).

    Examples
    --------
    >>> import numpy as np
    >>> from quadsmc.studies.montecarlo import Vary
    >>> v = Vary("plant.mass", "uniform", 0.6, 0.7)
    >>> 0.6 <= v.draw(np.random.default_rng(0), nominal=0.65) <= 0.7
    True
    >>> round(Vary("plant.mass", "relative", 0.1, 0.0).draw(np.random.default_rng(0), 0.65), 4)
    0.6678
    """

    field: str
    kind: str
    a: float
    b: float

    def draw(self, rng, nominal):
        """One value from ``rng`` (a numpy Generator); ``nominal`` is the scenario's value,
        which ``relative`` scales."""
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.kind == "relative":
            return float(nominal * (1.0 + rng.uniform(-self.a, self.a)))
        return float(rng.normal(self.a, self.b))


_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def parse_vary(text: str) -> Vary:
    """``FIELD=A..B``, ``FIELD=±P%`` or ``FIELD=N(MU,SIGMA)``; a clear error otherwise.

    Parameters
    ----------
    text : str
        A ``--vary`` specification: ``A..B`` uniform on [A, B] (A < B), ``±P%`` (or
        ``+-P%``) within P % of the scenario's value (0 < P < 100), ``N(MU,SIGMA)`` normal
        (SIGMA > 0); numbers in the field's unit.

    Returns
    -------
    Vary

    Raises
    ------
    ConfigError
        Text of none of these forms, or bounds out of order.

    Examples
    --------
    >>> from quadsmc.studies.montecarlo import parse_vary
    >>> parse_vary("plant.mass=0.55..0.75")
    Vary(field='plant.mass', kind='uniform', a=0.55, b=0.75)
    >>> parse_vary("plant.inertia_x=±20%")
    Vary(field='plant.inertia_x', kind='relative', a=0.2, b=0.0)
    >>> parse_vary("initial.roll=N(0.1, 0.02)")
    Vary(field='initial.roll', kind='normal', a=0.1, b=0.02)
    """
    if "=" not in text:
        raise ConfigError(f"--vary {text!r} must be FIELD=SPEC with SPEC A..B, ±P% or N(MU,SIGMA)")
    fld, spec = (p.strip() for p in text.split("=", 1))
    m = re.fullmatch(rf"({_NUM})\s*\.\.\s*({_NUM})", spec)
    if m:
        a, b = float(m.group(1)), float(m.group(2))
        if not a < b:
            raise ConfigError(f"--vary {text!r}: the range A..B needs A < B")
        return Vary(fld, "uniform", a, b)
    m = re.fullmatch(rf"(?:±|\+-|\+/-)\s*({_NUM})\s*%", spec)
    if m:
        p = float(m.group(1))
        if not 0 < p < 100:
            raise ConfigError(f"--vary {text!r}: the percentage must be in (0, 100)")
        return Vary(fld, "relative", p / 100.0, 0.0)
    m = re.fullmatch(rf"N\(\s*({_NUM})\s*,\s*({_NUM})\s*\)", spec)
    if m:
        mu, sigma = float(m.group(1)), float(m.group(2))
        if not sigma > 0:
            raise ConfigError(f"--vary {text!r}: SIGMA must be > 0")
        return Vary(fld, "normal", mu, sigma)
    raise ConfigError(
        f"--vary {text!r}: SPEC {spec!r} is none of A..B (uniform), ±P% "
        "(within P % of the scenario's value) or N(MU,SIGMA) (normal)"
    )


def _nominal(scenario, fld: str) -> float:
    node = scenario.to_dict()
    for key in fld.split("."):
        if isinstance(node, list):
            if not key.isdigit() or int(key) >= len(node):
                raise ConfigError(f"--vary {fld}: {key!r} is not an index of that list")
            node = node[int(key)]
        elif isinstance(node, dict) and key in node:
            node = node[key]
        else:
            raise ConfigError(f"--vary {fld}: unknown field (see 'quadsmc show SCENARIO')")
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ConfigError(f"--vary {fld}: the field holds {node!r}, not a number")
    return float(node)


def samples(seed: int, index: int, varies, nominals) -> dict:
    """The values run ``index`` of a study with ``seed`` uses (pure function).

    Parameters
    ----------
    seed : int
        The study's seed, no unit.
    index : int
        The run's index in the study (from 0), no unit.
    varies : sequence of Vary
        The sampled fields.
    nominals : dict
        Field -> the scenario's value, in the field's unit (what ``relative`` scales).

    Returns
    -------
    dict
        Field -> value drawn for this run, in the field's unit; the same for every
        controller and every process.

    Examples
    --------
    >>> from quadsmc.studies.montecarlo import parse_vary, samples
    >>> varies = [parse_vary("plant.mass=±10%")]
    >>> samples(1, 0, varies, {"plant.mass": 0.65})
    {'plant.mass': 0.6758744911667887}
    >>> samples(1, 0, varies, {"plant.mass": 0.65}) == samples(1, 1, varies, {"plant.mass": 0.65})
    False
    """
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(index),)))
    return {v.field: v.draw(rng, nominals[v.field]) for v in varies}


@dataclass
class Study:
    """A Monte Carlo study's configuration, validated when it is made: every varied field
    is tried with a drawn value before any run.

    Attributes
    ----------
    scenario : Scenario
        The nominal scenario.
    varies : tuple of Vary
        The sampled fields (`parse_vary`).
    runs : int
        Runs per controller, runs. Range [1, inf).
    controllers : tuple of str
        Comparison entries (`quadsmc.studies.comparison.controller_names`); each sees the same
        samples.
    seed : int
        The study's seed, no unit: run i draws from ``SeedSequence(seed, spawn_key=(i,))``.
    chunk : int or None
        Runs per compiled batch and per Parquet file, runs. Range [1, inf). None (the
        default): `FAST_CHUNK` when every controller takes the fast path
        (`quadsmc.studies.mc_fast`: 0.5 MB per run in flight), else `GENERAL_CHUNK` (a trajectory
        and its derived signals per run in flight).
    window : (float, float) or None
        Metrics window, s (None: the scenario's ``report.metrics_window`` or the run).
    save_every : int or None
        Saved-sample decimation of every run, steps (the metrics use these samples).
        None (the default): every `SAVE_INTERVAL_S` (100 Hz: every 10th step at dt = 1 ms,
        every 40th at the paper scenario's 0.25 ms), which `Study` stores resolved.

    Examples
    --------
    >>> import tempfile, quadsmc
    >>> from quadsmc.studies.montecarlo import Study, parse_vary, run_study
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> study = Study(s, (parse_vary("plant.mass=±10%"),), runs=4, controllers=("pid",),
    ...               seed=1, chunk=4)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> out = tmp.name
    >>> run_study(study, out, progress=False)
    {'chunks_run': 1, 'chunks_total': 1}
    >>> study.nominals, sorted(study.tables)
    ({'plant.mass': 0.65}, ['pid'])
    >>> tmp.cleanup()
    """

    scenario: Scenario
    varies: tuple
    runs: int
    controllers: tuple
    seed: int
    chunk: int = None  # type: ignore[assignment]  # None: resolved in __post_init__
    window: tuple | None = None
    save_every: int | None = None

    def __post_init__(self):
        if self.save_every is None:
            self.save_every = max(1, int(round(SAVE_INTERVAL_S / self.scenario.solver.dt)))
        if self.runs < 1:
            raise ConfigError(f"--runs = {self.runs} must be >= 1")
        if self.chunk is not None and self.chunk < 1:
            raise ConfigError(f"--chunk = {self.chunk} must be >= 1")
        self.nominals = {v.field: _nominal(self.scenario, v.field) for v in self.varies}
        from quadsmc.studies.comparison import controller_table

        self.tables = {n: controller_table(n, self.scenario)[0] for n in self.controllers}
        # The controllers' design model stays the scenario's nominal plant (a scenario
        # without [model] would otherwise carry every sampled plant field into it).
        from quadsmc.scenario.model import Scenario, pin_design_model

        raw = pin_design_model(self.scenario.source)

        self.base = Scenario.from_dict(raw).with_overrides([f"solver.save_every={self.save_every}"])
        # every field validates with a drawn value, for every controller, before any run
        drawn = {
            v.field: v.draw(np.random.default_rng(0), self.nominals[v.field]) for v in self.varies
        }
        for c in self.controllers:
            for f, value in drawn.items():
                try:
                    self.scenario_with(c, {f: value})
                except ConfigError as err:
                    raise ConfigError(f"--vary {f} with controller {c}: {err}") from None
        if self.chunk is None:
            self.chunk = FAST_CHUNK if _all_fast(self) else GENERAL_CHUNK

    def config(self) -> dict:
        return {
            "scenario": self.scenario.to_dict(),
            "vary": [v.__dict__ for v in self.varies],
            "runs": self.runs,
            "controllers": list(self.controllers),
            "seed": self.seed,
            "chunk": self.chunk,
            "window": list(self.window) if self.window else None,
            "save_every": self.save_every,
            "failure": FAILURE,
        }

    def scenario_with(self, controller: str, values: dict):
        """The scenario of ``controller`` with ``values`` (field -> value) set: the
        controller's table first, so that sampled ``controller.*`` fields apply to it."""
        ctrl = {k: v for k, v in values.items() if k.startswith("controller.")}
        rest = {k: v for k, v in values.items() if k not in ctrl}
        s = self.base.with_overrides([f"{k}={v!r}" for k, v in rest.items()])
        s = s.with_controller(self.tables[controller])
        return s.with_overrides([f"{k}={v!r}" for k, v in ctrl.items()]) if ctrl else s

    def run_scenario(self, controller: str, index: int):
        """(scenario, sampled values) of run ``index`` of ``controller``."""
        vals = samples(self.seed, index, self.varies, self.nominals)
        return self.scenario_with(controller, vals), vals


def _fingerprint(cfg: dict) -> str:
    return hashlib.sha256(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest()


def _columns(rows: list) -> dict:
    """Row dicts as columns, in order of first appearance; None where a row lacks a key (a
    run that failed has no metrics)."""
    names = list(dict.fromkeys(k for r in rows for k in r))
    return {k: [r.get(k) for r in rows] for k in names}


def _write_parquet(path: Path, columns: dict):
    """A chunk's ``columns`` (name -> values, one per run) to the Parquet file ``path``,
    atomically (a temporary file, then a rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        table = pa.Table.from_pydict(columns)
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def chunk_rows(study: Study, controller: str, k: int, serial: bool = False):
    """Simulate chunk ``k`` of ``controller`` (one compiled batch) and return its columns
    (name -> one value per run, the same shape on the fast path `quadsmc.studies.mc_fast`
    and the general path): the unit of work, in this process or on a Dask worker.
    ``serial``: the fast path's kernel and metrics on the calling thread only, the GIL
    released, so that several chunks run at once in threads (`run_study`); a chunk that
    falls back to the general path then waits for the general-path batches of the other
    threads (a parallel region each)."""
    from quadsmc.metrics.formulas import flat_metrics
    from quadsmc.sim.engine import simulate_batch
    from quadsmc.studies.mc_fast import chunk_columns, plan_for

    idx = range(k * study.chunk, min((k + 1) * study.chunk, study.runs))
    fast = plan_for(study, controller)
    if fast is not None:  # sampled straight into the packed arrays, metrics compiled
        cols = chunk_columns(study, controller, list(idx), fast, serial)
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


def _all_fast(study) -> bool:
    """Whether every controller of ``study`` takes the fast path (`quadsmc.studies.mc_fast`)."""
    from quadsmc.studies.mc_fast import plan_for

    return all(plan_for(study, c) is not None for c in study.controllers)


def _chunk_threads(study) -> int:
    """Threads `run_study` runs chunks in: one per numba thread when every controller of
    the study takes the fast path (whose kernel and metrics release the GIL), else 1."""
    import numba

    n = numba.get_num_threads()
    return n if n >= 2 and _all_fast(study) else 1


def _chunks_in_threads(study, todo, threads, done):
    """Run the chunks ``todo`` in ``threads`` threads, one core each, and hand each finished
    chunk to ``done`` in this thread: no core waits at the end of every chunk for the
    slower one (the cores of a shared machine differ by 15 % and more), and one thread's
    Python (sampling, packing, Parquet) runs while the other's kernel does. On an error or
    an interrupt, chunks not started are cancelled, the running ones finish and are
    written (nothing finished is lost), then the error is raised."""
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

    pool = ThreadPoolExecutor(threads, thread_name_prefix="quadsmc-chunk")
    pending = {pool.submit(_serial_chunk, study, c, k): (c, k) for c, k in todo}
    try:
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                c, k = pending.pop(fut)
                done(c, k, fut.result())
    except BaseException:
        pool.shutdown(wait=True, cancel_futures=True)
        for fut, (c, k) in pending.items():
            if not fut.cancelled() and fut.exception() is None:
                try:
                    done(c, k, fut.result())
                except Exception:  # noqa: BLE001 (the first error is the one to report)
                    break
        raise
    pool.shutdown(wait=True)


def _release_records(study):
    """Drop this thread's record arrays of ``study``'s fast plans (64 MB per chunk of 128
    runs), kept between chunks for reuse; the threads of `_chunks_in_threads` take theirs
    with them when they end."""
    from quadsmc.studies.mc_fast import plan_for

    for c in study.controllers:
        fp = plan_for(study, c)
        if fp is not None:
            fp.scratch.__dict__.clear()


def _serial_chunk(study, controller, k):
    import numba

    numba.set_num_threads(1)  # per thread: what its parallel regions (if any) may use
    return chunk_rows(study, controller, k, serial=True)


def run_study(study: Study, out, progress=True, log=None, client=None) -> dict:
    """Run (or resume) ``study`` into ``out``; returns counts of chunks done and reused.

    Parameters
    ----------
    study : Study
        What to run.
    out : str or Path
        The study's folder: ``study.json`` (configuration and provenance) and
        ``runs/<controller>/chunk-*.parquet``. Chunks already there are kept (resume).
    progress : bool
        Show a tqdm bar on stderr when it is a terminal.
    log : callable, optional
        Called with one line per finished chunk when there is no bar (e.g. ``print``).
    client : dask.distributed.Client, optional
        Chunks then run on its workers (as they finish, this process writes each chunk's
        file, so the store is the same either way).

    Returns
    -------
    dict
        ``chunks_run`` (this call) and ``chunks_total`` (over every controller).

    Raises
    ------
    ConfigError
        ``out`` holds a study with another configuration.

    Examples
    --------
    >>> import tempfile, quadsmc
    >>> from quadsmc.studies.montecarlo import Study, parse_vary, run_study
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> study = Study(s, (parse_vary("plant.mass=±10%"),), runs=4, controllers=("pid",),
    ...               seed=1, chunk=4)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> out = tmp.name
    >>> run_study(study, out, progress=False)
    {'chunks_run': 1, 'chunks_total': 1}
    >>> run_study(study, out, progress=False)          # resumed: nothing left to run
    {'chunks_run': 0, 'chunks_total': 1}
    >>> tmp.cleanup()
    """
    from quadsmc.sim.result import atomic_write_text

    out = Path(out)
    cfg = study.config()
    fp = _fingerprint(cfg)
    meta = out / "study.json"
    if meta.exists():
        old = json.loads(meta.read_text())
        if old.get("fingerprint") != fp:
            raise ConfigError(
                f"{out} holds a study with another configuration; use another "
                "--out or the same settings to resume it"
            )
    else:
        from quadsmc.core.provenance import provenance

        atomic_write_text(
            meta,
            json.dumps(
                {"fingerprint": fp, "config": cfg, "provenance": provenance(study.scenario)},
                indent=1,
                default=str,
            ),
        )
    n_chunks = math.ceil(study.runs / study.chunk)
    todo = [
        (c, k)
        for c in study.controllers
        for k in range(n_chunks)
        if not (out / "runs" / c / f"chunk-{k:05d}.parquet").exists()
    ]
    bar = None
    if progress and todo and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(todo) * study.chunk, unit="run", file=sys.stderr)

    def done(c, k, rows):
        _write_parquet(out / "runs" / c / f"chunk-{k:05d}.parquet", rows)
        n = len(rows["run"])
        if bar:
            bar.update(n)
        elif log:
            log(f"{c}: chunk {k + 1}/{n_chunks} ({n} runs)")

    threads = _chunk_threads(study) if client is None else 1
    if client is None and (threads == 1 or len(todo) < 2 * threads):
        # (with fewer chunks than two per thread, threads would leave cores idle)
        try:
            for c, k in todo:
                done(c, k, chunk_rows(study, c, k))
        finally:
            _release_records(study)
    elif client is None:
        _chunks_in_threads(study, todo, threads, done)
    else:
        from distributed import as_completed

        remote = client.scatter(study, broadcast=True)
        futures = {client.submit(chunk_rows, remote, c, k, pure=False): (c, k) for c, k in todo}
        for fut in as_completed(futures):
            c, k = futures[fut]
            done(c, k, fut.result())
    if bar:
        bar.close()
    return {"chunks_run": len(todo), "chunks_total": n_chunks * len(study.controllers)}


def load_study(out):
    """Every finished run of the study in ``out`` as a pandas DataFrame.

    Parameters
    ----------
    out : str or Path
        The study's folder (`run_study`).

    Returns
    -------
    pandas.DataFrame
        One row per run: ``controller``, ``run``, ``status``, ``message``, the drawn
        ``vary.<field>`` values and the `quadsmc.metrics.flat_metrics` of finished runs.

    Raises
    ------
    ConfigError
        No finished run in ``out``.

    Examples
    --------
    >>> import tempfile, quadsmc
    >>> from quadsmc.studies.montecarlo import Study, parse_vary, run_study
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> study = Study(s, (parse_vary("plant.mass=±10%"),), runs=4, controllers=("pid",),
    ...               seed=1, chunk=4)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> out = tmp.name
    >>> run_study(study, out, progress=False)
    {'chunks_run': 1, 'chunks_total': 1}
    >>> from quadsmc.studies.montecarlo import load_study
    >>> df = load_study(out)
    >>> len(df), list(df.columns[:5]), set(df["status"])
    (4, ['controller', 'run', 'status', 'message', 'vary.plant.mass'], {'ok'})
    >>> tmp.cleanup()
    """
    import pandas as pd

    files = sorted(Path(out).glob("runs/*/chunk-*.parquet"))
    if not files:
        raise ConfigError(f"{out} holds no finished runs of a study")
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


def regenerate(out, controller: str, index: int):
    """The scenario of run ``index`` of ``controller`` in the study in ``out``, rebuilt from
    the study's configuration and seed alone (to re-simulate a worst run, for example).

    Parameters
    ----------
    out : str or Path
        The study's folder (its ``study.json``).
    controller : str
        One of the study's controllers.
    index : int
        The run's index (column ``run`` of `load_study`), no unit.

    Returns
    -------
    Scenario
        With the run's sampled values and the controller's table, as the study ran it.

    Examples
    --------
    >>> import tempfile, quadsmc
    >>> from quadsmc.studies.montecarlo import Study, parse_vary, run_study
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> study = Study(s, (parse_vary("plant.mass=±10%"),), runs=4, controllers=("pid",),
    ...               seed=1, chunk=4)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> out = tmp.name
    >>> run_study(study, out, progress=False)
    {'chunks_run': 1, 'chunks_total': 1}
    >>> from quadsmc.studies.montecarlo import load_study, regenerate
    >>> again = regenerate(out, "pid", 3)
    >>> df = load_study(out)
    >>> again.plant.mass == df.loc[df["run"] == 3, "vary.plant.mass"].item()
    True
    >>> again.model.mass, again.controller.name       # the design model stays nominal
    (0.65, 'pid')
    >>> tmp.cleanup()
    """
    from quadsmc.scenario.model import Scenario

    cfg = json.loads((Path(out) / "study.json").read_text())["config"]
    study = Study(
        Scenario.from_dict(cfg["scenario"]),
        tuple(Vary(**v) for v in cfg["vary"]),
        cfg["runs"],
        tuple(cfg["controllers"]),
        cfg["seed"],
        cfg["chunk"],
        tuple(cfg["window"]) if cfg["window"] else None,
        cfg["save_every"],
    )
    return study.run_scenario(controller, index)[0]


__all__ = [
    "SAVE_INTERVAL_S",
    "FAILURE",
    "FAST_CHUNK",
    "GENERAL_CHUNK",
    "Study",
    "Vary",
    "load_study",
    "parse_vary",
    "regenerate",
    "run_study",
    "samples",
]


def __getattr__(name: str):
    # `report` moved to quadsmc.reports.montecarlo (reports sit above studies); the 0.x
    # name keeps working, found when asked for (no import of the layer above at load)
    if name in ("report", "_worst_runs_figure"):
        import importlib

        return getattr(importlib.import_module("quadsmc.reports.montecarlo"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
