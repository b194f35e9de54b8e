"""The ``compile`` command: compile the simulation kernels into numba's cache now.

``make install`` (and so ``make paper`` and ``make test`` on a fresh clone) runs it once, so
that the first real command loads the kernels from the cache in about a second instead of
compiling them for a minute or more, and the test workers do not each compile the same
kernels. What it runs is a few short simulations that reach every commonly used kernel
(`FAMILIES`), in two processes where there are two cores.
A kernel of a rarer option set still compiles when first used (with the notice).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from quadsmc.cli.common import say

_SHORT = ["solver.t_final=0.05", "report.metrics_window=[0,0.05]"]


def _scalar_family():
    from quadsmc.scenario.model import load_scenario
    from quadsmc.sim.engine import simulate

    simulate(load_scenario("paper", _SHORT))
    simulate(load_scenario("paper", [*_SHORT, "solver.sign_evaluation=held"]))
    simulate(load_scenario("paper-realistic", _SHORT))
    simulate(load_scenario("paper", _SHORT), "RK45")
    _loop_family()


def _loop_family():
    """The compiled pieces of the C flight code's loop (`quadsmc.interop.flight_c`): the
    closed loop's right-hand side called from Python and the RK4 helpers
    (`quadsmc.sim.scalar.stepping`)."""
    import numpy as np

    from quadsmc.controllers._dispatch import MAX_DIAG
    from quadsmc.inputs.references import N_REF
    from quadsmc.scenario.model import load_scenario
    from quadsmc.sim.engine import pack
    from quadsmc.sim.scalar import stepping
    from quadsmc.sim.scalar.closed_loop import N_GENERAL, closed_loop_rhs
    from quadsmc.vehicle.sensors import N_ACCEL

    p = pack(load_scenario("paper-realistic", _SHORT))
    y, dy = p.y0.copy(), np.zeros(p.y0.size)
    closed_loop_rhs(
        0.0, 0.0, y, p.cid, p.pp, p.cp, p.rtab, p.dtab, 0, np.zeros(N_REF), np.zeros(4),
        np.zeros(4), np.zeros(6), np.zeros(N_ACCEL), np.zeros(16), np.zeros(8),
        np.zeros(MAX_DIAG), np.zeros(N_GENERAL), dy,
    )  # fmt: skip
    stepping.stage_state(dy.copy(), y, 0.0, dy)
    stepping.euler_update(y.copy(), 0, 1, 0.0, dy, 0)
    stepping.rk4_update(y.copy(), 0.0, dy, dy, dy, dy)


def _lane_family():
    from quadsmc.scenario.model import load_scenario
    from quadsmc.sim.engine import simulate_batch
    from quadsmc.studies.montecarlo import Study, parse_vary, run_study

    simulate_batch([load_scenario("paper", [*_SHORT, "solver.kernel=lanes"])] * 2)
    vary = (parse_vary("plant.mass=±10%"),)
    study = Study(load_scenario("paper", _SHORT), vary, 4, ("asotbsmc",), 0)
    with tempfile.TemporaryDirectory() as out:
        run_study(study, out, progress=False)


#: What `warm_up` runs, in two families that share little compiled code (so two processes
#: compile them side by side): the scalar kernel (the paper's and the realistic vehicle's
#: runs, sgn() per stage and held, scipy's right-hand side), and the lane kernel with the
#: compiled metrics of a Monte Carlo chunk.
FAMILIES = {
    "the scalar kernel, the realistic vehicle and scipy's right-hand side": _scalar_family,
    "the lane kernel and a Monte Carlo chunk's compiled metrics": _lane_family,
}


def _timed(name):
    t0 = time.perf_counter()
    FAMILIES[name]()
    return time.perf_counter() - t0


def warm_up(log=None, workers: int | None = None) -> float:
    """Compile (or load) the common kernels by short runs of each family of `FAMILIES`,
    in ``workers`` processes (default: two where there are two cores); the seconds."""
    tell = log or (lambda message: None)
    if workers is None:
        workers = 2 if (os.cpu_count() or 1) >= 2 else 1
    t0 = time.perf_counter()
    if workers <= 1:
        for name in FAMILIES:
            tell(f"  {name} ({_timed(name):.1f} s)")
        return time.perf_counter() - t0
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        jobs = {pool.submit(_timed, name): name for name in FAMILIES}
        for job in as_completed(jobs):
            tell(f"  {jobs[job]} ({job.result():.1f} s)")
    return time.perf_counter() - t0


def _compile(args: argparse.Namespace) -> int:
    """``quadsmc compile``: compile the common kernels into the cache, saying each."""
    import numba

    log = say(args)

    log(
        "quadsmc: compiling the simulation kernels into "
        f"{numba.config.CACHE_DIR} (once per version: a minute or two; "  # type: ignore[attr-defined]
        "seconds when they are cached already)"
    )
    seconds = warm_up(log)
    log(f"quadsmc: kernels ready ({seconds:.0f} s)")
    return 0
