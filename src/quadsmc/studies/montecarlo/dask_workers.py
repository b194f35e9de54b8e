"""A study's chunks on the workers of a Dask cluster: the study scattered once to every
worker, each chunk a task (`dask_chunk`), its columns handed back to this process as it
finishes (which writes the chunk's file). Every worker must run the same software as this
process (`worker_software`): a worker that does not is refused, before its first chunk is
stored (`check_software`)."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

from quadsmc.core.schema import ConfigError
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
    log: Callable[[str], object] | None = None,
) -> None:
    """Run the chunks ``todo`` ((controller, chunk index) pairs) of ``study`` on the workers
    of ``client`` and hand each finished chunk's columns to ``done``, in this thread, in the
    order they finish. A cluster without workers is waited for (``log`` says so): the
    scheduler may be up before the workers (a batch system starts them later).

    Raises
    ------
    ConfigError
        A worker runs other software than this process (`check_software`): the workers
        there now are checked before any chunk is sent, a worker that joins later with its
        first chunk (which is then not stored); the chunks not yet stored are cancelled.
    """
    from distributed import as_completed  # heavy: imported when a cluster is used

    mine = check_workers(client)
    if not client.scheduler_info().get("workers"):
        if log is not None:
            log("waiting for a Dask worker to join the scheduler")
        client.wait_for_workers(1)
        mine = check_workers(client)
    remote = client.scatter(study, broadcast=True)
    futures = {client.submit(_checked_chunk, remote, c, k, pure=False): (c, k) for c, k in todo}
    try:
        for fut in as_completed(futures):
            c, k = futures[fut]
            address, theirs, rows = fut.result()
            check_software(address, theirs, mine)
            done(c, k, rows)
    except BaseException:
        client.cancel(list(futures))
        raise


def check_workers(client: Client) -> dict:
    """Check the software of every worker of ``client`` now (`check_software`); returns this
    process's (`worker_software`). A cluster without workers yet passes: each worker's
    first chunk is checked when it comes back.

    Raises
    ------
    ConfigError
        A worker runs other software than this process.
    """
    mine = worker_software()
    for address, theirs in client.run(worker_software).items():
        check_software(address, theirs, mine)
    return mine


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


def _checked_chunk(study: Study, controller: str, k: int) -> tuple[str, dict, dict]:
    """`dask_chunk`, with the address and software of the worker that ran it."""
    from distributed import get_worker

    return get_worker().address, worker_software(), dask_chunk(study, controller, k)


#: What a chunk's numbers depend on besides the study: the package and its commit, the
#: compiler (numba and its LLVM) and numpy. A worker whose entries differ from this
#: process's would store numbers this process's provenance (study.json) does not describe.
SOFTWARE = ("quadsmc", "commit", "numba", "llvmlite", "numpy", "python")


def worker_software() -> dict:
    """This process's `SOFTWARE` entries (on a worker, the worker's)."""
    import llvmlite
    import numba
    import numpy

    from quadsmc.core.provenance import git_commit, package_version

    return {
        "quadsmc": package_version(),
        "commit": git_commit(),
        "numba": numba.__version__,
        "llvmlite": llvmlite.__version__,
        "numpy": numpy.__version__,
        "python": sys.version.split()[0],
    }


def check_software(address: str, theirs: dict, mine: dict) -> None:
    """Refuse a worker whose software differs from this process's: every `SOFTWARE` entry
    equal, the commit where both know one (a package installed from a wheel has none).

    Raises
    ------
    ConfigError
        One line naming the worker, each entry that differs and both values.

    Examples
    --------
    >>> mine = {"quadsmc": "1.0.0", "commit": "4c1f2e9", "numba": "0.68.1",
    ...         "llvmlite": "0.50.0", "numpy": "2.4.6", "python": "3.11.7"}
    >>> check_software("tcp://10.0.0.2:40000", dict(mine), mine)   # the same: accepted
    >>> try:
    ...     check_software("tcp://10.0.0.2:40000", {**mine, "numba": "0.60.0"}, mine)
    ... except ConfigError as exc:
    ...     print(exc)  # doctest: +NORMALIZE_WHITESPACE
    Dask worker tcp://10.0.0.2:40000 runs other software than this process: numba 0.60.0
    (this process: 0.68.1); install the same quadsmc, numba and numpy on every node
    (docs/cluster.md)
    """
    differ = []
    for key in SOFTWARE:
        a, b = theirs.get(key, "missing"), mine[key]
        if key == "commit" and "unknown" in (a, b):
            continue
        if a != b:
            differ.append(f"{key} {a} (this process: {b})")
    if differ:
        raise ConfigError(
            f"Dask worker {address} runs other software than this process: "
            + ", ".join(differ)
            + "; install the same quadsmc, numba and numpy on every node (docs/cluster.md)"
        )
