"""The ``compile`` command: compile the simulation kernels into numba's cache now.

``make install`` (and so ``make paper`` and ``make test`` on a fresh clone) runs it once, so
that the first real command loads the kernels from the cache in about a second instead of
compiling them for a minute or more, and the test workers do not each compile the same
kernels. What it runs is a few short simulations that reach every commonly used kernel: the
scalar RK4 kernel with and without held sgn(), the realistic vehicle, the lane kernel of the
paper's batches, the compiled metrics of a Monte Carlo chunk and scipy's right-hand side.
A kernel of a rarer option set still compiles when first used (with the notice).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time


def warm_up(log=None) -> float:
    """Run the short simulations that compile (or load) the common kernels; the seconds."""
    from quadsmc.scenario.model import load_scenario
    from quadsmc.sim.engine import simulate, simulate_batch
    from quadsmc.studies.montecarlo import Study, parse_vary, run_study

    say = log or (lambda message: None)
    t0 = time.perf_counter()
    short = ["solver.t_final=0.05", "report.metrics_window=[0,0.05]"]
    steps = [
        ("the scalar kernel", lambda: simulate(load_scenario("paper", short))),
        (
            "the scalar kernel, sgn() held",
            lambda: simulate(load_scenario("paper", [*short, "solver.sign_evaluation=held"])),
        ),
        (
            "the realistic vehicle",
            lambda: simulate(load_scenario("paper-realistic", short)),
        ),
        (
            "the lane kernel",
            lambda: simulate_batch([load_scenario("paper", [*short, "solver.kernel=lanes"])] * 2),
        ),
        ("scipy's right-hand side", lambda: simulate(load_scenario("paper", short), "RK45")),
    ]

    def monte_carlo():
        vary = (parse_vary("plant.mass=±10%"),)
        study = Study(load_scenario("paper", short), vary, 4, ("asotbsmc",), 0)
        with tempfile.TemporaryDirectory() as out:
            run_study(study, out, progress=False)

    steps.append(("a Monte Carlo chunk and its compiled metrics", monte_carlo))
    for what, step in steps:
        s0 = time.perf_counter()
        step()
        say(f"  {what} ({time.perf_counter() - s0:.1f} s)")
    return time.perf_counter() - t0


def _compile(args: argparse.Namespace) -> int:
    """``quadsmc compile``: compile the common kernels into the cache, saying each."""
    say = (lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    import numba

    say(
        "quadsmc: compiling the simulation kernels into "
        f"{numba.config.CACHE_DIR} (once per version: a minute or two; "  # type: ignore[attr-defined]
        "seconds when they are cached already)"
    )
    seconds = warm_up(say)
    say(f"quadsmc: kernels ready ({seconds:.0f} s)")
    return 0
