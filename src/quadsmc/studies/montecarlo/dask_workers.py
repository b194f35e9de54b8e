"""A study's chunks on the workers of a Dask cluster: the study scattered once to every
worker, each chunk a task (`dask_chunk`), its columns handed back to this process as it
finishes (which writes the chunk's file)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

from quadsmc.studies.montecarlo.chunks import chunk_rows
from quadsmc.studies.montecarlo.study import Study, _all_fast
from quadsmc.studies.montecarlo.threads import _serial_chunk

if TYPE_CHECKING:
    from distributed import Client


def chunks_on_dask(
    client: Client,
    study: Study,
    todo: Iterable[tuple[str, int]],
    done: Callable[[str, int, dict], None],
) -> None:
    """Run the chunks ``todo`` ((controller, chunk index) pairs) of ``study`` on the workers
    of ``client`` and hand each finished chunk's columns to ``done``, in this thread, in the
    order they finish."""
    from distributed import as_completed  # heavy: imported when a cluster is used

    remote = client.scatter(study, broadcast=True)
    futures = {client.submit(dask_chunk, remote, c, k, pure=False): (c, k) for c, k in todo}
    for fut in as_completed(futures):
        c, k = futures[fut]
        done(c, k, fut.result())


def dask_chunk(study: Study, controller: str, k: int) -> dict:
    """Chunk ``k`` of ``controller`` as a Dask task. When every controller of the study takes
    the fast path, on the worker's thread alone, as in-process chunk threads run
    (`quadsmc.studies.montecarlo.threads`): one core per Dask thread, so a worker runs as
    many chunks at once as it has threads (``dask worker --nthreads``), and no two of its
    threads launch numba parallel regions at once (which not every threading layer
    allows). Otherwise (the general path) with numba's threads. Measured on 2 cores
    (docs/performance.md): two 1-thread workers as fast as before (when each chunk ran the
    lane kernel's parallel twin over both cores), one 1-thread worker half as fast (it now
    uses the one core it is given)."""
    if _all_fast(study):
        return _serial_chunk(study, controller, k)
    return chunk_rows(study, controller, k)
