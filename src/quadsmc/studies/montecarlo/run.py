"""Running a study into its store (`run_study`): the chunks not stored yet, one at a time on
all cores, in threads (`quadsmc.studies.montecarlo.threads`) or on a Dask cluster
(`quadsmc.studies.montecarlo.dask_workers`), each chunk's file written by this process as
the chunk finishes, so the store is the same whichever way they ran.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from quadsmc.studies.montecarlo import dask_workers, store, threads
from quadsmc.studies.montecarlo.chunks import chunk_rows
from quadsmc.studies.montecarlo.study import Study

if TYPE_CHECKING:
    from distributed import Client

# The seams `_chunk_threads` and `_write_parquet` are read as attributes of their modules:
# patching them on the package reaches this code (quadsmc.studies._seams).


def run_study(
    study: Study,
    out: str | Path,
    progress: bool = True,
    log: Callable[[str], object] | None = None,
    client: Client | None = None,
) -> dict:
    """Run (or resume) ``study`` into ``out``; returns counts of chunks done and reused.

    Parameters
    ----------
    study : Study
        What to run.
    out : str or Path
        The study's folder: ``study.json`` (configuration and provenance) and
        ``runs/<controller>/chunk-*.parquet``. Chunks already there are kept (resume)
        when whole (their recorded size and SHA-256); a corrupt one is run again.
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
        ``out`` holds a study with another configuration, or a worker of ``client`` runs
        other software than this process
        (`quadsmc.studies.montecarlo.dask_workers.check_software`).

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
    out = Path(out)
    if client is not None:  # before anything is written: a worker with other software
        dask_workers.check_workers(client)
    store.open_store(out, study)
    n_chunks = math.ceil(study.runs / study.chunk)
    say = log or (lambda m: print(m, file=sys.stderr))
    todo = []
    for c in study.controllers:
        for k in range(n_chunks):
            path = store.chunk_path(out, c, k)
            if not path.exists():
                todo.append((c, k))
                continue
            fault = store.chunk_fault(path)
            if fault:  # truncated or altered since it was written: run it again
                say(f"note: {path} is corrupt ({fault}): it is run again")
                path.unlink()
                todo.append((c, k))
    bar = None
    if progress and todo and sys.stderr.isatty():
        # the runs left (the last chunk may be short): the bar ends at its total
        left = sum(min(study.chunk, study.runs - k * study.chunk) for _, k in todo)
        bar = tqdm(total=left, unit="run", file=sys.stderr)

    def done(c, k, rows):
        store._write_parquet(store.chunk_path(out, c, k), rows)
        n = len(rows["run"])
        if bar:
            bar.update(n)
        elif log:
            log(f"{c}: chunk {k + 1}/{n_chunks} ({n} runs)")

    n_threads = threads._chunk_threads(study) if client is None else 1
    if client is None and (n_threads == 1 or len(todo) < 2 * n_threads):
        # (with fewer chunks than two per thread, threads would leave cores idle)
        try:
            for c, k in todo:
                done(c, k, chunk_rows(study, c, k))
        finally:
            threads._release_records(study)
    elif client is None:
        threads._chunks_in_threads(study, todo, n_threads, done)
    else:
        dask_workers.chunks_on_dask(client, study, todo, done, log=say)
    if bar:
        bar.close()
    return {"chunks_run": len(todo), "chunks_total": n_chunks * len(study.controllers)}
