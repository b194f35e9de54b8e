"""Metrics of the whole vehicle: the extreme rotor thrusts the inputs demand."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from quadsmc.metrics.windows import window_mask

if TYPE_CHECKING:
    from quadsmc.sim.result import Result

#: Comparison metrics of the whole vehicle, from `vehicle_metrics`.
VEHICLE_METRICS = ("peak_rotor_thrust", "min_rotor_thrust")


def _rotor_thrusts(result: Result, window: tuple[float, float] | None) -> np.ndarray:
    t = result.t
    window = window or (float(t[0]), float(t[-1]))
    m = window_mask(t, window)
    return np.column_stack([result[f"thrust_{j}"][m] for j in range(1, 5)])


def peak_rotor_thrust(result: Result, window: tuple[float, float] | None = None) -> float:
    """Largest thrust of any rotor at any saved time in ``window``, N."""
    return float(_rotor_thrusts(result, window).max())


def min_rotor_thrust(result: Result, window: tuple[float, float] | None = None) -> float:
    """Smallest thrust of any rotor at any saved time in ``window``, N. A negative value is
    a thrust no fixed-pitch rotor can give: the paper's model leaves the inputs unsaturated,
    so it shows where the run is not physically realisable."""
    return float(_rotor_thrusts(result, window).min())


def vehicle_metrics(result: Result, window: tuple[float, float] | None = None) -> dict[str, float]:
    """``{"peak_rotor_thrust": N, "min_rotor_thrust": N}`` over ``window`` (whole run by
    default), the extremes over the four rotors and the saved times.

    Parameters
    ----------
    result : Result
        A run (its ``thrust_1`` ... ``thrust_4`` signals).
    window : (float, float), optional
        ``(t0, t1)``, s; the whole run by default.

    Returns
    -------
    dict
        ``peak_rotor_thrust`` and ``min_rotor_thrust``, N (`VEHICLE_METRICS`).

    Examples
    --------
    >>> import quadsmc
    >>> from quadsmc.metrics import vehicle_metrics
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=2"]))
    >>> {k: round(v, 3) for k, v in vehicle_metrics(r, (0.0, 2.0)).items()}
    {'peak_rotor_thrust': 1.654, 'min_rotor_thrust': 1.531}
    """
    f = _rotor_thrusts(result, window)
    return {"peak_rotor_thrust": float(f.max()), "min_rotor_thrust": float(f.min())}


def _thrust_bounds(result: Result) -> tuple[float, float]:
    c = result.scenario.controller
    return float(getattr(c, "thrust_min", -np.inf)), float(getattr(c, "thrust_max", np.inf))


def thrust_leaves_bounds_after(result: Result, t0: float, tol: float = 1e-6) -> float:
    """Seconds from ``t0`` until the recorded thrust is first off the controller's thrust
    bounds (``thrust_min``, ``thrust_max``, within ``tol`` N); 0 when it is off them at
    ``t0``, the time to the run's end when it never leaves them. s."""
    lo, hi = _thrust_bounds(result)
    thrust = result["thrust"]
    at_bound = (thrust <= lo + tol) | (thrust >= hi - tol)
    j = int(np.searchsorted(result.t, t0))
    off = np.flatnonzero(~at_bound[j:])
    end = j + int(off[0]) if off.size else result.t.size - 1
    return float(result.t[end] - t0)


def thrust_variation(result: Result, window: tuple[float, float]) -> float:
    """Total variation of the recorded thrust over ``window`` per second of it, N/s: how
    much the collective thrust moves, whatever its frequency (switching between idle and
    full at 100 Hz reads thousands; a smooth hover a few)."""
    m = window_mask(result.t, window)
    return float(np.sum(np.abs(np.diff(result["thrust"][m]))) / (window[1] - window[0]))
