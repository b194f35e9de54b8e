"""The metrics of a run of `quadsmc run`: its named windows (the whole run, the
disturbance interval, the roll manoeuvre), cut to the span the run reached, and
``metrics.json``."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from quadsmc.metrics.formulas import WINDOW_EDGE_S, channel_metrics, jsonable, position_metrics
from quadsmc.sim.result import Result, atomic_write_text
from quadsmc.studies.claims import disturbance_interval

if TYPE_CHECKING:
    from quadsmc.scenario.model import Scenario


def metric_windows(scenario: Scenario) -> dict[str, tuple[float, float]]:
    """Named windows for the metrics: the whole run, plus the disturbance interval and the
    roll manoeuvre when the scenario has them."""
    t0, t1 = scenario.solver.t_start, scenario.solver.t_final
    win = {"whole run": tuple(scenario.report.get("metrics_window", (t0, t1)))}
    dist = disturbance_interval(scenario)
    if dist and dist[1] <= t1:
        win["while d_z acts"] = dist
    roll = [r for r in scenario.reference if r.channel == "roll" and r.kind == "sinusoid"]
    if roll and roll[0].t_start + 3 < min(roll[0].t_end, t1):
        win["roll manoeuvre"] = (roll[0].t_start + 3.0, min(roll[0].t_end, t1))
    return win


def clip_windows(
    windows: Mapping[str, tuple[float, float]], t: np.ndarray
) -> dict[str, tuple[float, float]]:
    """The windows cut to the run's span (a diverged run stops early); windows left with
    fewer than two samples are dropped."""
    out = {}
    for name, (t0, t1) in windows.items():
        lo, hi = max(t0, float(t[0])) if t.size else t0, min(t1, float(t[-1])) if t.size else t0
        if (
            t.size >= 2
            and hi > lo
            and np.count_nonzero((t >= lo - WINDOW_EDGE_S) & (t < hi - WINDOW_EDGE_S)) >= 2
        ):
            out[name] = (lo, hi)
    return out


def write_metrics(
    result: Result, out_dir: str | os.PathLike, windows: Mapping[str, tuple[float, float]]
) -> dict:
    """Write ``metrics.json`` into ``out_dir``: status, the windows cut to the run's span,
    each window's channel and position metrics, provenance and scenario; returns its data."""
    kept = clip_windows(windows, result.t)
    span = f"{result.t[0]:g} to {result.t[-1]:g} s" if result.t.size else "no sample"
    dropped = {
        k: f"[{v[0]:g}, {v[1]:g}] s holds fewer than two samples of the run ({span})"
        for k, v in windows.items()
        if k not in kept
    }
    windows = kept
    data = {
        "status": result.status,
        "message": result.message,
        "windows": {k: list(v) for k, v in windows.items()},
        # a window outside the run is said so, not left out in silence
        "windows_dropped": dropped,
        "metrics": {k: channel_metrics(result, v) for k, v in windows.items()},
        "position": {k: position_metrics(result, v) for k, v in windows.items()},
        "provenance": result.provenance,
        "scenario": result.scenario.to_dict(),
    }
    atomic_write_text(
        Path(out_dir) / "metrics.json", json.dumps(jsonable(data), indent=2, default=str) + "\n"
    )
    return data
