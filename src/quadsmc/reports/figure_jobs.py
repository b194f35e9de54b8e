"""Drawing a run's figure set beside the work that follows it (`FigureJobs`).

A paper run's figures take longer than its simulations: `quadsmc run` hands each figure set
to one worker process when the machine has a core to spare, and goes on simulating (the
acceleration-source variants, the realistic counterpart, the step study) while the worker
draws. The report waits for its figures before it is written (report.html embeds them),
and a folder's ``complete.json`` is written only after them, so an interrupted run never
looks finished. ``workers=0`` draws in this process, in order.

``QUADSMC_FIGURE_WORKERS`` (0 or 1) overrides the default, one worker where
``os.cpu_count() >= 2``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

FIGURE_WORKERS_ENV = "QUADSMC_FIGURE_WORKERS"


def default_workers() -> int:
    """One worker where there is a second core (``QUADSMC_FIGURE_WORKERS`` overrides)."""
    env = os.environ.get(FIGURE_WORKERS_ENV, "").strip()
    if env in ("0", "1"):
        return int(env)
    return 1 if (os.cpu_count() or 1) >= 2 else 0


def _draw(result, out_dir: str, keys: Sequence[str]) -> list[Path]:
    from quadsmc.reports.figures import save_paper_figures

    return save_paper_figures(result, out_dir, keys=keys)


class FigureJobs:
    """Figure sets drawn in a worker process (or here, with ``workers=0``).

    Use as a context manager; `submit` returns a callable that waits for the set and returns
    its paths (re-raising what the worker raised)."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = default_workers() if workers is None else int(workers)
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> FigureJobs:
        if self.workers > 0:
            import multiprocessing

            # spawn: the worker starts clean (no numba threads or locks inherited by fork);
            # started now, so that its imports overlap the first simulation
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=multiprocessing.get_context("spawn")
            )
            self._pool.submit(_warm)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._pool is not None:
            # on an error or an interrupt the worker's queued sets are dropped
            self._pool.shutdown(wait=True, cancel_futures=exc[0] is not None)
            self._pool = None

    def submit(
        self,
        result,
        out_dir: str | os.PathLike,
        keys: Sequence[str],
        on_saved: Callable[[str], object] | None = None,
    ) -> Callable[[], list[Path]]:
        """Draw ``keys`` of ``result`` into ``out_dir``; returns the wait for its paths.
        ``on_saved(stem)`` is called per figure (in this process: as each is saved; from a
        worker: when the set is done)."""
        if self._pool is None:
            from quadsmc.reports.figures import save_paper_figures

            paths = save_paper_figures(result, out_dir, keys=keys, on_saved=on_saved)
            return lambda: paths
        future: Future = self._pool.submit(_draw, result, str(out_dir), list(keys))

        def wait() -> list[Path]:
            paths = future.result()
            if on_saved is not None:
                for p in paths:
                    on_saved(Path(p).stem)
            return paths

        return wait


def _warm() -> None:
    """Import matplotlib and the figure code in the worker while the first run simulates."""
    import quadsmc.reports.figures  # noqa: F401
