"""How close a run's numbers are to converged: the step-size study (the scenario rerun at
several steps, each headline number's observed order and Richardson estimate as dt -> 0)
and the cross-check of the RK4 result against scipy over a short horizon."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from quadsmc.core.schema import ConfigError
from quadsmc.metrics.formulas import channel_metrics
from quadsmc.reports.run_metrics import metric_windows
from quadsmc.sim.engine import simulate
from quadsmc.studies.claims import calm_start

if TYPE_CHECKING:
    from quadsmc.scenario.model import Scenario
    from quadsmc.sim.result import Result

STEP_FACTORS = (2.0, 1.0, 0.5, 0.25)


#: The project's target for its headline numbers: within this fraction of their values as
#: dt -> 0 at the default step (the step-size study reports how far each is).
CONVERGENCE_TARGET = 0.02


def headline_measures(scenario: Scenario) -> dict[str, Callable[[Result], float]]:
    """The headline numbers of a run of ``scenario``: name (with window and unit) ->
    function of a Result. The altitude RMSE while d_z acts, the roll RMSE over the roll
    manoeuvre, the larger pitch/yaw RMSE after the initial transient and the final k_hat_4,
    where the scenario has them."""
    win = metric_windows(scenario)
    calm = (calm_start(scenario), scenario.solver.t_final)
    out = {}

    def rmse(c, w):
        return lambda r: channel_metrics(r, w)[c]["rmse"]

    if "while d_z acts" in win:
        w = win["while d_z acts"]
        out[f"altitude RMSE [{w[0]:g}, {w[1]:g}) s (m)"] = rmse("altitude", w)
    if "roll manoeuvre" in win:
        w = win["roll manoeuvre"]
        out[f"roll RMSE [{w[0]:g}, {w[1]:g}) s (rad)"] = rmse("roll", w)
    out[f"pitch/yaw RMSE [{calm[0]:g}, {calm[1]:g}) s (rad)"] = lambda r: max(
        channel_metrics(r, calm)[c]["rmse"] for c in ("pitch", "yaw")
    )
    if scenario.controller.name == "asotbsmc":
        out["k_hat_4 at the end"] = lambda r: float(r["k_hat_altitude"][-1])
    return out


#: Observed orders outside this range are not trusted for an extrapolation (the
#: differences do not shrink like a power of the step there).
ORDER_RANGE = (0.5, 6.0)


def richardson(values: Sequence[float]) -> tuple[float, float]:
    """(observed order, converged value) from a measure at steps h, h/2, h/4 (coarse
    first): p = log2((m1 - m2) / (m2 - m3)), m = m3 + (m3 - m2) / (2^p - 1). Where the
    differences do not shrink like a power of the step (p outside `ORDER_RANGE`), p is NaN
    and the finest value is returned.

    Examples
    --------
    >>> p, m = richardson([1 + 0.5 * h for h in (4.0, 2.0, 1.0)])    # first order
    >>> round(p, 12), round(m, 12)
    (1.0, 1.0)
    >>> p, m = richardson([3 - h ** 2 for h in (0.4, 0.2, 0.1)])      # second order
    >>> round(p, 12), round(m, 12)
    (2.0, 3.0)
    """
    m1, m2, m3 = values
    d1, d2 = m1 - m2, m2 - m3
    if d2 == 0.0 or not d1 / d2 > 0.0:
        return float("nan"), m3
    p = math.log2(d1 / d2)
    if not ORDER_RANGE[0] <= p <= ORDER_RANGE[1]:
        return float("nan"), m3
    return p, m3 - d2 / (2.0**p - 1.0)


def step_study(
    scenario: Scenario,
    factors: Sequence[float] = STEP_FACTORS,
    runs: Mapping[float, Result] | None = None,
) -> dict:
    """Rerun ``scenario`` at ``dt * factor`` for each factor (saved at the scenario's own
    instants where the step divides its interval; a coarser step than that is saved at
    every step) and measure its headline numbers (`headline_measures`) at each step: each
    number's observed order, its Richardson estimate as dt -> 0 from the three finest
    steps, and the default step's relative error against it. ``runs``: step -> Result of
    the steps the caller has already (the main run)."""
    dt = scenario.solver.dt
    interval = dt * scenario.solver.save_every  # every run saved at the scenario's instants
    runs = dict(runs or {})
    for f in factors:
        if any(math.isclose(dt * f, h) for h in runs):
            continue
        every = max(1, int(round(interval / (dt * f))))
        try:
            s = scenario.with_overrides([f"solver.dt={dt * f!r}", f"solver.save_every={every}"])
        except ConfigError:
            continue  # e.g. a sensor or control rate this step cannot carry
        runs[dt * f] = simulate(s)
    measures = headline_measures(scenario)
    ok = {h: r for h, r in runs.items() if r.ok}
    values = {h: {k: fn(r) for k, fn in measures.items()} for h, r in ok.items()}
    steps = sorted(values)
    order, converged, error = {}, {}, {}
    default = next((h for h in steps if math.isclose(h, dt)), None)
    for k in measures:
        if len(steps) >= 3:
            p, m = richardson([values[h][k] for h in steps[2::-1]])
        else:
            p, m = float("nan"), values[steps[0]][k] if steps else float("nan")
        order[k], converged[k] = p, m
        error[k] = (values[default][k] - m) / m if default is not None and m != 0 else float("nan")
    return {
        "runs": runs,
        "values": values,
        "order": order,
        "converged": converged,
        "default_error": error,
        "target": CONVERGENCE_TARGET,
    }


def cross_check(
    scenario: Scenario, rk4_result: Result, seconds: float = 1.0, method: str = "RK45"
) -> dict:
    """Integrate the first ``seconds`` with scipy and compare with the RK4 result."""
    t_final = min(scenario.solver.t_start + seconds, scenario.solver.t_final)
    s = scenario.with_overrides([f"solver.t_final={t_final!r}"])
    ref = simulate(s, method=method)
    n = ref.t.size
    diffs = {
        k: float(np.max(np.abs(ref[k] - rk4_result[k][:n])))
        for k in ("altitude", "roll", "pitch", "yaw", "thrust", "k_hat_roll")
        if k in ref.signals
    }
    return {
        "method": method,
        "rtol": s.solver.rtol,
        "atol": s.solver.atol,
        "max_step": s.solver.max_step or s.solver.dt,
        "t_final": t_final,
        "nfev": ref.provenance.get("nfev"),
        "wall_s": ref.provenance["wall_time_s"],
        "rk4_wall_s": rk4_result.provenance["wall_time_s"],
        "differences": diffs,
    }
