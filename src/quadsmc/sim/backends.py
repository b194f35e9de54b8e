"""The fixed-step integrators behind `quadsmc.sim.engine`: one protocol, two backends.

A backend integrates a batch of packed runs (`quadsmc.sim.engine.Packed`) with RK4 at the
solver's step. It says whether it can run a batch (`Backend.option_key`: its compile-time
option set, or None), compiles once per process (`Backend.warm_up`, timed so that a run's
wall time measures integration only) and integrates into the arrays the engine allocates
(`Backend.run`): the saved states, the input the plant integrated over each saved interval
(`quadsmc.sim.scalar.N_MEANS` per sample) and one info row per run (status code of
`quadsmc.sim.status`, failing state, failing time, steps).

- `ScalarBackend` (`quadsmc.sim.scalar`): every option of the vehicle, every controller.
- `LaneBackend` (`quadsmc.sim.lanes`): the ideal paper plant under the proposed
  controller, 16 runs per SIMD block, specialised per option set; the measured speed win,
  held equal to the scalar kernel by tests/sim/test_lanes.py.

SciPy's adaptive solvers take another way (`quadsmc.sim.engine`'s scipy path): their
output is not on the fixed grid these arrays describe.
"""

from __future__ import annotations

import time
from typing import Any, Protocol

import numpy as np

from quadsmc.sim import lanes
from quadsmc.sim import scalar as kernel

#: Compile (or cache-load) time per option set, s, once per process.
_COMPILE: dict = {}


class Backend(Protocol):
    """What the engine asks of an integrator."""

    name: str

    def option_key(self, packs, solver) -> Any:
        """The compile-time option set for these runs, or None when it cannot run them."""

    def warm_up(self, packs, solver, key) -> float:
        """Compile (or load) the kernel of ``key`` once per process; the seconds it took."""

    def run(self, packs, solver, key, rtab, dtab, save_every, saved, means, info) -> float:
        """Integrate ``packs`` into ``saved``, ``means`` and ``info``; the wall time, s."""


class ScalarBackend:
    """`quadsmc.sim.scalar.integrate_batch`: one compiled closed loop per run, runs in
    parallel over the cores."""

    name = "scalar"

    def option_key(self, packs, solver) -> Any:
        return (packs[0].cid, solver.sign_evaluation == "held")

    def warm_up(self, packs, solver, key) -> float:
        key = ("scalar", *(key or self.option_key(packs, solver)))
        if key in _COMPILE:
            return _COMPILE[key]
        p = packs[0]
        t0 = time.perf_counter()
        kernel.integrate_batch(
            p.y0[None],
            p.cid,
            p.pp[None],
            p.cp[None],
            p.rtab[None],
            p.dtab[None],
            0.0,
            1e-6,
            1,
            1,
            key[2],
            p.limits,
            np.zeros((1, 2, p.y0.size)),
            np.zeros((1, 2, kernel.N_MEANS)),
            np.zeros((1, 4)),
        )
        _COMPILE[key] = time.perf_counter() - t0
        return _COMPILE[key]

    def run(self, packs, solver, key, rtab, dtab, save_every, saved, means, info) -> float:
        key = key or self.option_key(packs, solver)
        self.warm_up(packs, solver, key)
        y0 = np.stack([p.y0 for p in packs])
        pp = np.stack([p.pp for p in packs])
        cp = np.stack([p.cp for p in packs])
        t0 = time.perf_counter()
        kernel.integrate_batch(
            y0,
            packs[0].cid,
            pp,
            cp,
            rtab,
            dtab,
            float(solver.t_start),
            float(solver.dt),
            solver.n_steps,
            save_every,
            key[1],
            packs[0].limits,
            saved,
            means,
            info,
        )
        return time.perf_counter() - t0


class LaneBackend:
    """`quadsmc.sim.lanes.kernel_for`: the lane kernel of the batch's option set."""

    name = "lanes"

    def option_key(self, packs, solver) -> Any:
        return lanes.batch_key(packs, solver.sign_evaluation == "held")

    def warm_up(self, packs, solver, key) -> float:
        if key in _COMPILE:
            return _COMPILE[key]
        t0 = time.perf_counter()
        fn = lanes.kernel_for(key)
        p = packs[:1]
        fn(
            lanes.pack_blocks(p),
            p[0].rtab[None],
            p[0].dtab[None],
            True,
            1,
            0.0,
            1e-6,
            1,
            1,
            np.zeros((1, 2, p[0].y0.size)),
            np.zeros((1, 2, kernel.N_MEANS)),
            np.zeros((1, 4)),
            lanes.no_record(),
            lanes.no_table(),
        )
        _COMPILE[key] = time.perf_counter() - t0
        return _COMPILE[key]

    def run(self, packs, solver, key, rtab, dtab, save_every, saved, means, info) -> float:
        self.warm_up(packs, solver, key)
        W = lanes.pack_blocks(packs)
        dshared = shared_tables(dtab, free_cols=(4,))  # amplitudes may differ
        t0 = time.perf_counter()
        lanes.kernel_for(key)(
            W,
            rtab,
            dtab,
            dshared,
            len(packs),
            float(solver.t_start),
            float(solver.dt),
            solver.n_steps,
            save_every,
            saved,
            means,
            info,
            lanes.no_record(),
            lanes.no_table(),
        )
        return time.perf_counter() - t0


def shared_tables(tabs, free_cols=()) -> bool:
    """Whether every run's table equals the first's (columns ``free_cols`` aside)."""
    keep = np.ones(tabs.shape[2], dtype=bool)
    keep[list(free_cols)] = False
    first = tabs[0][:, keep]
    return bool(all(np.array_equal(t[:, keep], first) for t in tabs[1:]))


#: The backends by name (``solver.kernel`` names one, or ``auto``).
BACKENDS: dict[str, Backend] = {"scalar": ScalarBackend(), "lanes": LaneBackend()}
