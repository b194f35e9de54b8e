"""The single entry point that turns scenarios into results.

``simulate(scenario)`` runs one scenario; ``simulate_batch(scenarios)`` runs many with one
call of the same compiled kernel (a single run is a batch of one). ``method='rk4'`` uses the
compiled fixed-step integrator; scipy's methods integrate the same compiled right-hand side
through `scipy.integrate.solve_ivp`, for cross-checks.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from quadsmc.controllers.position import N_POSITION_STATE, POSITION_STATE_NAMES
from quadsmc.core.jit import COMPILE_NOTICE
from quadsmc.core.schema import ConfigError
from quadsmc.inputs.disturbances import DIST_AMPLITUDE, pack_disturbances
from quadsmc.inputs.references import evaluate_reference, pack_reference
from quadsmc.scenario.model import Scenario
from quadsmc.sim import gpu, lanes
from quadsmc.sim import scalar as kernel
from quadsmc.sim.backends import BACKENDS, LANES_BACKEND, scipy_times, shared_tables
from quadsmc.sim.result import Result
from quadsmc.vehicle.assembly import initial_plant_state, pack_vehicle, plant_labels

__all__ = ["simulate", "simulate_batch", "evaluate", "pack", "Packed"]


@dataclass(frozen=True)
class Packed:
    """A scenario as flat float arrays for the kernel."""

    y0: np.ndarray
    cid: int
    pp: np.ndarray
    cp: np.ndarray
    rtab: np.ndarray
    dtab: np.ndarray
    limits: np.ndarray
    labels: tuple


def pack(scenario) -> Packed:
    """Pack a scenario's plant, controller, reference, disturbances and limits."""
    x0 = np.asarray(scenario.initial, dtype=np.float64)
    rtab = pack_reference(scenario.reference)
    ref0 = evaluate_reference(rtab, scenario.solver.t_start)[0].ravel()
    ctrl = scenario.controller
    z0 = ctrl.initial_state(x0, ref0, scenario.model)
    dyn, act = scenario.dynamics, scenario.actuators
    xp0 = initial_plant_state(x0, scenario.plant, dyn, act, scenario.control)
    pos = scenario.position
    y0 = np.concatenate([xp0, z0, np.zeros(N_POSITION_STATE if pos.enabled else 0)])
    limits = np.full(y0.size, scenario.solver.divergence_limit)
    if dyn.model == "paper":
        limits[0:2] = scenario.solver.attitude_limit
    sv = scenario.solver
    pp = pack_vehicle(
        scenario.plant,
        dyn,
        act,
        scenario.sensors,
        scenario.seed,
        sv.t_start,
        sv.dt,
        scenario.control,
        scenario.wind,
        pos,
    )
    return Packed(
        y0,
        ctrl.kernel_id,
        pp,
        ctrl.pack(scenario.model),
        rtab,
        pack_disturbances(scenario.disturbances),
        limits,
        plant_labels(dyn, act, scenario.control)
        + tuple(ctrl.state_labels)
        + (POSITION_STATE_NAMES if pos.enabled else ()),
    )


def evaluate(scenario, t, y) -> dict:
    """Every named signal of the closed loop at given times and closed-loop states.

    ``y`` has shape (n, 12 + n_controller_states) in the order of `pack`'s labels
    (plant states, then ``controller.state_labels``); the controller's internals (sigma,
    mu-dot, f-dot, ...) are evaluated as the kernel does, with sgn() per call, and so are
    the inputs and accelerations: at each instant, not averaged over a step as a
    `Result` records them. Used to check the controller's derivatives against finite
    differences.
    """
    from quadsmc.sim.result import derive_signals

    p = pack(scenario)
    t = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=np.float64)))
    y = np.ascontiguousarray(np.atleast_2d(np.asarray(y, dtype=np.float64)))
    if y.shape != (t.size, p.y0.size):
        raise ValueError(f"evaluate: y must have shape ({t.size}, {p.y0.size}), got {y.shape}")
    return derive_signals(scenario, p, t, y)


def _stack_tables(tables, inert_row):
    n = max(t.shape[0] for t in tables)
    out = np.empty((len(tables), n, tables[0].shape[1]))
    for r, t in enumerate(tables):
        out[r, : t.shape[0]] = t
        out[r, t.shape[0] :] = inert_row
    return out


def _common_solver(scenarios):
    first = scenarios[0]
    for s in scenarios[1:]:
        if s.controller.kernel_id != first.controller.kernel_id:
            raise ValueError(
                "simulate_batch: every scenario must use the same controller kind "
                f"({first.controller.name!r} vs {s.controller.name!r})"
            )
        for f in ("dt", "t_start", "t_final", "save_every", "sign_evaluation", "method", "kernel"):
            if getattr(s.solver, f) != getattr(first.solver, f):
                raise ValueError(
                    f"simulate_batch: every scenario must share solver.{f} "
                    f"({getattr(first.solver, f)!r} vs {getattr(s.solver, f)!r})"
                )
    return first.solver


#: Smallest batch that ``solver.kernel = "auto"`` gives to the lane kernel (one block of
#: `quadsmc.sim.lanes.LANES` runs on one core is already faster than the scalar kernel on two).
AUTO_LANES_MIN_RUNS = lanes.LANES


def choose_kernel(packs, solver):
    """``("lanes", option set)``, ``("scalar", None)`` or ``("gpu", key)``: the backend
    (`quadsmc.sim.backends`) that ``solver.kernel`` selects for these packed runs (see
    `SolverSettings`)."""
    choice = solver.kernel
    if choice == "gpu":
        gpu.require()  # one line naming what is missing, before any work
        return "gpu", BACKENDS["gpu"].option_key(packs, solver)
    if choice == "scalar" or (choice == "auto" and len(packs) < AUTO_LANES_MIN_RUNS):
        return "scalar", None
    key = BACKENDS["lanes"].option_key(packs, solver)
    return ("scalar", None) if key is None else ("lanes", key)


def _warm_up(packs, held, cid):
    """The scalar backend's warm-up (`quadsmc.sim.backends.ScalarBackend.warm_up`)."""
    return BACKENDS["scalar"].warm_up(packs, None, (cid, held))


#: The former names of the backends' helpers (the benchmarks and tests use them).
_shared_tables = shared_tables


def run_kernel(packs, solver, save_every=None, choice=None, means=None):
    """Integrate packed runs with the backend ``solver.kernel`` selects (`choose_kernel`;
    ``choice``: its answer, when the caller has it already).

    Returns (saved states (runs, n_save, ny), info (runs, 4), wall time in s). ``means``,
    when given (runs, n_save, `quadsmc.sim.scalar.N_MEANS`, NaN), gets the inputs the plant
    integrated over each saved interval (`quadsmc.sim.scalar.integrate_one`).
    """
    save_every = save_every or solver.save_every
    rtab = _stack_tables([p.rtab for p in packs], pack_reference([])[0])
    dtab = _stack_tables([p.dtab for p in packs], pack_disturbances([])[0])
    n_save = solver.n_steps // save_every + 1
    ny = packs[0].y0.size
    saved = np.full((len(packs), n_save, ny), np.nan)
    if means is None:
        means = np.full((len(packs), n_save, kernel.N_MEANS), np.nan)
    info = np.zeros((len(packs), 4))
    which, key = choice or choose_kernel(packs, solver)
    wall = BACKENDS[which].run(packs, solver, key, rtab, dtab, save_every, saved, means, info)
    return saved, info, wall


def _checked(scenario, where: str):
    """``scenario`` validated (`quadsmc.Scenario.check`), or a ConfigError saying what
    ``where`` takes."""
    if not isinstance(scenario, Scenario):
        raise ConfigError(
            f"{where}: expected a quadsmc.Scenario (quadsmc.load_scenario('paper') makes one; "
            f"Scenario.from_dict a table), got {type(scenario).__name__} {scenario!r:.60}"
        )
    return scenario.check()


def run_record(arrays, solver, key, save_every, record, serial=False):
    """Integrate stacked packed runs of one lane option set ``key``
    (`quadsmc.sim.lanes.chunk_key`) saving `quadsmc.sim.backends.Record` ``record``
    instead of their trajectories: what the Monte Carlo fast path saves
    (`quadsmc.sim.backends.SAVE_RECORD`).

    ``arrays`` maps ``y0``, ``pp``, ``cp``, ``rtab``, ``dtab`` to the runs' stacked packed
    arrays (a leading run axis) and ``limits`` to the batch's divergence limits; ``record``
    is sized for ``lanes.n_blocks(runs)`` blocks. Returns (the block arrays after the run,
    the info rows (runs, 4)); `quadsmc.metrics.compiled.batch_metrics` reads both.
    """
    n = arrays["y0"].shape[0]
    W = lanes.block_arrays(arrays["y0"], arrays["pp"], arrays["cp"], arrays["limits"])
    dtab = np.ascontiguousarray(arrays["dtab"])
    dshared = shared_tables(dtab, free_cols=(DIST_AMPLITUDE,))
    info = np.zeros((n, 4))
    LANES_BACKEND.record(
        key, W, arrays["rtab"], dtab, dshared, n, solver, save_every, info, record, serial
    )
    return W, info


def sample_times(solver, every, n_save):
    """Times of the saved samples, s: ``t_start + (k every) dt``, the time of step k every
    exactly as the kernels compute it (so a disturbance switching on a sample is seen at
    the same instant by the integration and by the signals derived from its samples)."""
    return solver.t_start + (np.arange(n_save) * every) * solver.dt


def simulate(scenario, method: str | None = None) -> Result:
    """Simulate one scenario.

    Parameters
    ----------
    scenario : Scenario
        What to simulate (see `quadsmc.load_scenario`).
    method : str, optional
        Override ``scenario.solver.method``: ``rk4``, ``RK45``, ``DOP853`` or ``LSODA``.

    Returns
    -------
    Result
        With ``status`` ``'ok'`` or ``'diverged'`` (and a message naming the state and time).

    Examples
    --------
    >>> from quadsmc import load_scenario, simulate
    >>> r = simulate(load_scenario("paper", ["solver.t_final=1"]))
    >>> r.status, round(float(r["roll"][0]), 3)
    ('ok', 0.1)
    """
    scenario = _checked(scenario, "simulate")
    method = method or scenario.solver.method
    if method == "rk4":
        return simulate_batch([scenario])[0]
    return _simulate_scipy(scenario, method)


def simulate_batch(scenarios, save_every: int | None = None) -> list:
    """Simulate several scenarios in one kernel call (runs spread over the cores).

    All scenarios must share the controller kind and solver settings; plant, controller
    gains, reference, disturbances and initial state may differ. ``save_every`` overrides
    the output decimation (use ``solver.n_steps`` to keep only the first and last state).

    Parameters
    ----------
    scenarios : iterable of Scenario
        The runs, with one controller kind and equal ``solver`` settings (``method``
        ``rk4``).
    save_every : int, optional
        Keep every k-th RK4 step, steps; default each scenario's ``solver.save_every``.

    Returns
    -------
    list of Result
        One per scenario, in order (empty for no scenario).

    Raises
    ------
    ValueError
        Mixed controller kinds or solver settings, or a scipy ``solver.method``.

    Examples
    --------
    >>> import quadsmc
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> runs = quadsmc.simulate_batch([s, s.with_overrides(["initial.roll=0.2"])])
    >>> [(r.status, round(float(r["roll"][0]), 2)) for r in runs]
    [('ok', 0.1), ('ok', 0.2)]
    >>> quadsmc.simulate_batch([s], save_every=s.solver.n_steps)[0].t.tolist()
    [0.0, 0.5]
    """
    if isinstance(scenarios, (str, bytes, dict)) or not hasattr(scenarios, "__iter__"):
        raise ConfigError(
            "simulate_batch: scenarios must be a list of quadsmc.Scenario, got "
            f"{type(scenarios).__name__} {scenarios!r:.60}"
        )
    scenarios = [_checked(s, "simulate_batch") for s in scenarios]
    if not scenarios:
        return []
    solver = _common_solver(scenarios)
    if solver.method != "rk4":
        raise ValueError(
            f"simulate_batch runs the compiled RK4 kernel; solver.method is {solver.method!r}"
        )
    before = COMPILE_NOTICE.compiles
    t0 = time.perf_counter()
    packs = [pack(s) for s in scenarios]
    every = save_every or solver.save_every
    which, key = choose_kernel(packs, solver)
    means = np.full((len(packs), solver.n_steps // every + 1, kernel.N_MEANS), np.nan)
    saved, info, wall = run_kernel(packs, solver, every, (which, key), means)
    t = sample_times(solver, every, saved.shape[1])
    per_run = wall / len(scenarios)
    extra = {
        "batch_size": len(scenarios),
        "batch_wall_time_s": wall,
        "kernel": which,
        "compile_or_load_s": BACKENDS[which].warm_up(packs, solver, key),  # (cached)
    }
    results = [
        Result.from_run(s, p, t, saved[r], info[r], per_run, "rk4", extra=extra, means=means[r])
        for r, (s, p) in enumerate(zip(scenarios, packs))
    ]
    # the first batch of a process loads the compiled functions from numba's cache: said
    # once where noticeable (the time beyond the integration itself)
    COMPILE_NOTICE.warmed(time.perf_counter() - t0 - wall, before)
    return results


def _simulate_scipy(scenario, method: str) -> Result:
    """One run through the scipy backend (`quadsmc.sim.backends.ScipyBackend`)."""
    if scenario.control.rate > 0:
        raise ValueError(
            f"solver.method = {method!r}: a sampled controller (control.rate = "
            f"{scenario.control.rate:g} Hz) has discrete updates that only the "
            "compiled rk4 engine performs; use solver.method = rk4"
        )
    if method == "LSODA":
        warnings.warn(
            "LSODA switches to its stiff method on the discontinuous sgn() "
            "right-hand side and can take hours; prefer RK45 or DOP853",
            RuntimeWarning,
            stacklevel=3,
        )
    p = pack(scenario)
    sv = scenario.solver
    t_eval = scipy_times(sv, sv.save_every)
    saved = np.full((1, t_eval.size, p.y0.size), np.nan)
    info = np.zeros((1, 4))
    messages: list = []
    backend = BACKENDS["scipy"]
    wall = backend.run(  # type: ignore[call-arg]
        [p], sv, method, None, None, sv.save_every, saved, None, info, messages=messages
    )
    return Result.from_run(
        scenario,
        p,
        t_eval,
        saved[0],
        info[0],
        wall,
        method,
        extra={"nfev": int(info[0, 3]), "solver_message": messages[0]},
    )
