"""A study's chunks on the workers of a Dask cluster: the study scattered once to every
worker, each chunk a task (`quadsmc.studies.montecarlo.chunks.chunk_rows`), its columns
handed back to this process as it finishes (which writes the chunk's file)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

from quadsmc.studies.montecarlo.chunks import chunk_rows
from quadsmc.studies.montecarlo.study import Study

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
    futures = {client.submit(chunk_rows, remote, c, k, pure=False): (c, k) for c, k in todo}
    for fut in as_completed(futures):
        c, k = futures[fut]
        done(c, k, fut.result())
