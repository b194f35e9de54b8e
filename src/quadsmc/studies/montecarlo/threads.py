"""Chunks run in threads, one core each: when every controller of a study takes the fast
path (`quadsmc.studies.mc_fast`), whose kernel and metrics release the GIL, else one
chunk at a time on all cores (`_chunk_threads` says which).
"""

from __future__ import annotations

from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

import numba

from quadsmc.studies import mc_fast
from quadsmc.studies.montecarlo.chunks import chunk_rows
from quadsmc.studies.montecarlo.study import _all_fast


def _chunk_threads(study) -> int:
    """Threads `run_study` runs chunks in: one per numba thread when every controller of
    the study takes the fast path (whose kernel and metrics release the GIL), else 1."""
    n = numba.get_num_threads()
    return n if n >= 2 and _all_fast(study) else 1


def _chunks_in_threads(study, todo, threads, done):
    """Run the chunks ``todo`` in ``threads`` threads, one core each, and hand each finished
    chunk to ``done`` in this thread: no core waits at the end of every chunk for the
    slower one (the cores of a shared machine differ by 15 % and more), and one thread's
    Python (sampling, packing, Parquet) runs while the other's kernel does. On an error or
    an interrupt, chunks not started are cancelled, the running ones finish and are
    written (nothing finished is lost), then the error is raised."""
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
    for c in study.controllers:
        fp = mc_fast.plan_for(study, c)
        if fp is not None:
            fp.scratch.__dict__.clear()


def _serial_chunk(study, controller, k):
    numba.set_num_threads(1)  # per thread: what its parallel regions (if any) may use
    return chunk_rows(study, controller, k, serial=True)
