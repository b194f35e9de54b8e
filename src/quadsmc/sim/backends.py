"""The integrators behind `quadsmc.sim.engine`: one protocol, four backends.

A backend integrates a batch of packed runs (`quadsmc.sim.engine.Packed`). It says
whether it can run a batch (`Backend.option_key`: its compile-time option set, or None),
compiles once per process (`Backend.warm_up`, timed so that a run's wall time measures
integration only) and integrates into the arrays the engine allocates (`Backend.run`):
the saved states on the grid ``t_start + k save_every dt``, the input the plant
integrated over each saved interval (`quadsmc.sim.scalar.N_MEANS` per sample) and one
info row per run (status code of `quadsmc.sim.status`, failing state, failing time,
steps or right-hand-side evaluations). What a backend can save is its ``saves``: the
trajectory (`SAVE_TRAJECTORY`, every backend), or, for the lane kernel, a compact record
of every saved sample from which the Monte Carlo metrics are computed (`Record`,
`quadsmc.sim.engine.run_record`).

- `ScalarBackend` (`quadsmc.sim.scalar`): RK4, every option of the vehicle, every
  controller.
- `LaneBackend` (`quadsmc.sim.lanes`): RK4 on the ideal paper plant under the proposed
  controller or a baseline (`quadsmc.sim.lanes.baselines`), 16 runs per SIMD block,
  specialised per option set; the measured speed win, held equal to the scalar kernel by
  tests/sim/test_lanes.py and tests/sim/test_lane_baselines.py.
- `quadsmc.sim.gpu.GpuBackend`: the scalar kernel's source compiled for a CUDA GPU (or
  run in numba's CUDA simulator), one thread per run; only when ``solver.kernel = "gpu"``.
- `ScipyBackend`: `scipy.integrate.solve_ivp` (RK45, DOP853, LSODA) over the same
  compiled right-hand side, one run at a time, for cross-checks; it saves the states on
  the same grid and leaves the interval means to the instant (NaN).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from quadsmc.inputs.disturbances import DIST_AMPLITUDE
from quadsmc.sim import lanes
from quadsmc.sim import scalar as kernel
from quadsmc.sim.gpu import GpuBackend
from quadsmc.sim.status import STATUS_LIMIT, STATUS_NONFINITE, STATUS_OK
from quadsmc.vehicle.assembly import E

#: Compile (or cache-load) time per option set, s, once per process.
_COMPILE: dict = {}


#: What a run saves: its trajectory (states on the save grid and the interval means).
SAVE_TRAJECTORY = "trajectory"
#: ... or the lane kernel's record of every saved sample (`Record`).
SAVE_RECORD = "record"


class Backend(Protocol):
    """What the engine asks of an integrator."""

    name: str
    #: What it can save (`SAVE_TRAJECTORY`, `SAVE_RECORD`).
    saves: frozenset

    def option_key(self, packs, solver) -> Any:
        """The compile-time option set for these runs, or None when it cannot run them."""

    def warm_up(self, packs, solver, key) -> float:
        """Compile (or load) the kernel of ``key`` once per process; the seconds it took."""

    def run(self, packs, solver, key, rtab, dtab, save_every, saved, means, info) -> float:
        """Integrate ``packs`` into ``saved``, ``means`` and ``info``; the wall time, s."""


class ScalarOptions(NamedTuple):
    """The scalar kernel's options for a batch (the law is chosen at run time; sgn()'s
    evaluation is the one compile-time choice)."""

    controller: int  #: the law's kernel id (`quadsmc.controllers.registry`)
    held: bool  #: sgn() held over each RK4 step


class ScalarBackend:
    """`quadsmc.sim.scalar.integrate_batch`: one compiled closed loop per run, runs in
    parallel over the cores."""

    name = "scalar"
    saves = frozenset({SAVE_TRAJECTORY})

    def option_key(self, packs, solver) -> ScalarOptions:
        return ScalarOptions(packs[0].cid, solver.sign_evaluation == "held")

    def warm_up(self, packs, solver, key) -> float:
        key = ScalarOptions(*(key or self.option_key(packs, solver)))
        if ("scalar", key) in _COMPILE:
            return _COMPILE[("scalar", key)]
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
            key.held,
            p.limits,
            np.zeros((1, 2, p.y0.size)),
            np.zeros((1, 2, kernel.N_MEANS)),
            np.zeros((1, 4)),
        )
        _COMPILE[("scalar", key)] = time.perf_counter() - t0
        return _COMPILE[("scalar", key)]

    def run(self, packs, solver, key, rtab, dtab, save_every, saved, means, info) -> float:
        key = ScalarOptions(*(key or self.option_key(packs, solver)))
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
            key.held,
            packs[0].limits,
            saved,
            means,
            info,
        )
        return time.perf_counter() - t0


class LaneBackend:
    """`quadsmc.sim.lanes.kernel_for`: the lane kernel of the batch's option set."""

    name = "lanes"
    saves = frozenset({SAVE_TRAJECTORY, SAVE_RECORD})

    def option_key(self, packs, solver) -> Any:
        """`quadsmc.sim.lanes.batch_key` (the proposed controller), else
        `quadsmc.sim.lanes.baseline_key` (a baseline law), else None."""
        held = solver.sign_evaluation == "held"
        return lanes.batch_key(packs, held) or lanes.baseline_key(packs, held)

    @staticmethod
    def kernel(key):
        """The compiled kernel of ``key``: the proposed controller's or a baseline's."""
        if isinstance(key, tuple) and key and key[0] == "baseline":
            return lanes.baseline_kernel_for(key)
        return lanes.kernel_for(key)

    @staticmethod
    def blocks(key, packs):
        """The block arrays of ``packs`` for the kernel of ``key``."""
        if isinstance(key, tuple) and key and key[0] == "baseline":
            return lanes.baseline_blocks(packs)
        return lanes.pack_blocks(packs)

    def warm_up(self, packs, solver, key) -> float:
        if key in _COMPILE:
            return _COMPILE[key]
        t0 = time.perf_counter()
        fn = self.kernel(key)
        p = packs[:1]
        fn(
            self.blocks(key, p),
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
        W = self.blocks(key, packs)
        dshared = shared_tables(dtab, free_cols=(DIST_AMPLITUDE,))  # amplitudes may differ
        t0 = time.perf_counter()
        self.kernel(key)(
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

    def record(
        self, key, W, rtab, dtab, dshared, n_runs, solver, save_every, info, record, serial
    ) -> None:
        """Integrate the block arrays ``W`` (`quadsmc.sim.lanes.block_arrays`) saving
        `Record` ``record`` instead of the trajectory (`SAVE_RECORD`); ``serial``: on the
        calling thread only, the GIL released."""
        fn = lanes.kernel_for(key)
        fn = fn.serial if serial else fn
        fn(
            W,
            rtab,
            dtab,
            dshared,
            n_runs,
            float(solver.t_start),
            float(solver.dt),
            solver.n_steps,
            save_every,
            np.zeros((n_runs, 1, lanes.NY)),
            lanes.no_means(),
            info,
            record.buffer,
            record.time_table if dshared and record.time_table is not None else lanes.no_table(),
        )


class ScipyBackend:
    """`scipy.integrate.solve_ivp` with ``solver.method`` over the compiled right-hand
    side (`quadsmc.sim.scalar.rhs_single`, sgn() per call), one run at a time, the run
    stopped by an event where a state leaves its divergence limit. ``info``'s last entry
    is the number of right-hand-side evaluations; ``messages``, when given, gets each
    run's solver message."""

    name = "scipy"
    saves = frozenset({SAVE_TRAJECTORY})

    def option_key(self, packs, solver) -> Any:
        """The method, or None for the fixed-step method or a sampled controller (its
        discrete updates happen only in the fixed-step kernels)."""
        if solver.method == "rk4" or any(p.pp[E.ctrl_every] > 0.0 for p in packs):
            return None
        return solver.method

    def warm_up(self, packs, solver, key) -> float:
        if ("scipy",) in _COMPILE:
            return _COMPILE[("scipy",)]
        p = packs[0]
        t0 = time.perf_counter()
        kernel.rhs_single(0.0, p.y0, p.cid, p.pp, p.cp, p.rtab, p.dtab)
        _COMPILE[("scipy",)] = time.perf_counter() - t0
        return _COMPILE[("scipy",)]

    def run(
        self, packs, solver, key, rtab, dtab, save_every, saved, means, info, messages=None
    ) -> float:
        # scipy is imported here: a dependency of the cross-check only, heavy to import
        from scipy.integrate import solve_ivp

        self.warm_up(packs, solver, key)
        t_eval = scipy_times(solver, save_every)
        wall = 0.0
        for r, p in enumerate(packs):
            args = (p.cid, p.pp, p.cp, p.rtab, p.dtab)

            def fun(t, y, args=args):
                return kernel.rhs_single(t, y, *args)

            def escape(t, y, limits=p.limits):
                return float(np.min(limits - np.abs(y))) if np.all(np.isfinite(y)) else -1.0

            escape.terminal = True  # type: ignore[attr-defined]
            t0 = time.perf_counter()
            sol = solve_ivp(
                fun,
                (solver.t_start, solver.t_final),
                p.y0,
                method=key,
                t_eval=t_eval,
                rtol=solver.rtol,
                atol=solver.atol,
                max_step=solver.max_step or solver.dt,
                events=escape,
            )
            wall += time.perf_counter() - t0
            saved[r, : sol.y.shape[1]] = sol.y.T
            info[r] = (STATUS_OK, -1.0, np.nan, float(sol.nfev))
            if sol.status == 1 and sol.t_events[0].size:
                yev = sol.y_events[0][0]
                bad = int(np.argmax(~(np.abs(yev) < p.limits)))
                info[r, :3] = (STATUS_LIMIT, bad, sol.t_events[0][0])
            elif sol.status < 0:
                info[r, :3] = (STATUS_NONFINITE, 0, sol.t[-1])
            if messages is not None:
                messages.append(sol.message)
        return wall


def scipy_times(solver, save_every: int) -> np.ndarray:
    """The times at which `ScipyBackend` saves, s: the fixed-step grid (as scipy's
    ``t_eval``, the last clipped to ``t_final``)."""
    n_save = solver.n_steps // save_every + 1
    t_eval = solver.t_start + np.arange(n_save) * solver.dt * save_every
    t_eval = t_eval[t_eval <= solver.t_final + 1e-12]
    t_eval[-1] = min(t_eval[-1], solver.t_final)
    return t_eval


@dataclass(frozen=True)
class Record:
    """What to save instead of the trajectory (`SAVE_RECORD`): the lane kernel's record
    of every saved sample (outputs, inputs, sigma: `quadsmc.sim.lanes.REC_Y` and its
    siblings), into ``buffer``; ``time_table``, when given, the reference and the
    disturbances' time factors tabulated once for every run
    (`quadsmc.sim.lanes.time_table`), used where the runs' tables differ only in their
    amplitudes."""

    buffer: np.ndarray
    time_table: np.ndarray | None = None


def shared_tables(tabs, free_cols=()) -> bool:
    """Whether every run's table equals the first's (columns ``free_cols`` aside)."""
    keep = np.ones(tabs.shape[2], dtype=bool)
    keep[list(free_cols)] = False
    first = tabs[0][:, keep]
    return bool(all(np.array_equal(t[:, keep], first) for t in tabs[1:]))


#: The backends by name (``solver.kernel`` names a fixed-step one, or ``auto``; a
#: ``solver.method`` other than rk4 takes ``scipy``).
#: The lane backend (`run_record` saves a `Record` through it).
LANES_BACKEND = LaneBackend()
BACKENDS: dict[str, Backend] = {
    "scalar": ScalarBackend(),
    "lanes": LANES_BACKEND,
    "scipy": ScipyBackend(),
    "gpu": GpuBackend(),
}
