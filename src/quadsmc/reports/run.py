"""`quadsmc run`: simulate a scenario and write its result, figures, metrics and report.

Besides the scenario itself, the report reruns it under the other acceleration sources
(``report.acceleration_sources``), at several step sizes (the step-size study) and
through scipy for a short horizon (the cross-check).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from quadsmc.core.schema import ConfigError
from quadsmc.metrics.formulas import WINDOW_EDGE_S, channel_metrics, jsonable, position_metrics
from quadsmc.reports.run_report import build_report
from quadsmc.sim.engine import simulate, simulate_batch
from quadsmc.sim.result import atomic_write_text
from quadsmc.studies.claims import calm_start, disturbance_interval, is_design, reference_runs

STEP_FACTORS = (2.0, 1.0, 0.5, 0.25)


def metric_windows(scenario) -> dict:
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


def clip_windows(windows, t) -> dict:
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


def write_metrics(result, out_dir, windows) -> dict:
    windows = clip_windows(windows, result.t)
    data = {
        "status": result.status,
        "message": result.message,
        "windows": {k: list(v) for k, v in windows.items()},
        "metrics": {k: channel_metrics(result, v) for k, v in windows.items()},
        "position": {k: position_metrics(result, v) for k, v in windows.items()},
        "provenance": result.provenance,
        "scenario": result.scenario.to_dict(),
    }
    atomic_write_text(
        Path(out_dir) / "metrics.json", json.dumps(jsonable(data), indent=2, default=str) + "\n"
    )
    return data


def _write_run(result, out_dir, windows, figures=True):
    from quadsmc.reports.figures import PAPER_FIGURES, available_figures, save_paper_figures

    out = Path(out_dir)
    result.save(out)
    metrics = write_metrics(result, out, windows)
    captions = []
    if figures:
        keys = available_figures(result)  # no k_hat or sigma figures for a baseline
        paths = save_paper_figures(result, out / "figures", keys=keys)
        for key, path in zip(keys, paths):
            captions.append((PAPER_FIGURES[key][2], str(path.relative_to(out))))
    # Written last: its presence marks the folder complete for a resumed rerun.
    atomic_write_text(
        out / "complete.json",
        json.dumps(
            {
                "scenario_toml": result.scenario.to_toml(),
                "git_commit": result.provenance.get("git_commit"),
                "version": result.provenance.get("version"),
            }
        )
        + "\n",
    )
    return metrics, captions


def _finished(out_dir, scenario):
    """The saved result in ``out_dir`` if a previous run of this very scenario (same
    configuration, package version and commit) completed there, else None."""
    from quadsmc.core.provenance import git_commit, package_version
    from quadsmc.sim.result import Result

    marker = Path(out_dir) / "complete.json"
    try:
        done = json.loads(marker.read_text())
    except (OSError, ValueError):
        return None
    if (
        done.get("scenario_toml") != scenario.to_toml()
        or "dirty" in git_commit()
        or done.get("git_commit") != git_commit()
        or done.get("version") != package_version()
    ):
        return None
    try:
        return Result.load(out_dir)
    except (OSError, ValueError, KeyError):
        return None


def _write_reports(out, text, results):
    """``report.md`` and its interactive twin ``report.html`` (the first result's plots, the
    others' tracking: the acceleration-source variants)."""
    from quadsmc.reports.figures import acceleration_source
    from quadsmc.reports.html import write_html_report
    from quadsmc.reports.interactive import result_figures, tracking_figure

    atomic_write_text(out / "report.md", text)
    main = results[0]
    figs = result_figures(main) if main.t.size else []
    for r in results[1:]:
        if r.t.size:
            figs.append(tracking_figure(r, label=f"acceleration {acceleration_source(r)}"))
    write_html_report(
        out / "report.html",
        text,
        figs,
        title=f"quadsmc run {main.scenario.name}",
        provenance=main.provenance,
    )


#: The project's target for its headline numbers: within this fraction of their values as
#: dt -> 0 at the default step (the step-size study reports how far each is).
CONVERGENCE_TARGET = 0.02


def headline_measures(scenario) -> dict:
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


def richardson(values):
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


def step_study(scenario, factors=STEP_FACTORS, runs=None) -> dict:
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


def cross_check(scenario, rk4_result, seconds=1.0, method="RK45") -> dict:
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


def run_and_report(
    scenario,
    out_dir,
    *,
    scenario_text="",
    command="",
    variants=True,
    steps=True,
    scipy_seconds=1.0,
    log=print,
) -> list:
    """Run, write everything into ``out_dir``; returns the list of results (main first)."""
    from quadsmc.reports.figures import fig_source_comparison, fig_step_study, save_figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    windows = metric_windows(scenario)
    t0 = time.perf_counter()
    main = simulate(scenario)
    log(
        f"{scenario.name}: {main.status} {main.message}".rstrip()
        + f" ({main.provenance['wall_time_s'] * 1e3:.1f} ms)"
    )
    metrics, captions = _write_run(main, out, windows)
    results = [main]

    extra = {}
    # Only controllers that take an acceleration source have variants to run.
    has_source = hasattr(scenario.controller, "acceleration_source")
    sources = scenario.report.get("acceleration_sources", []) if variants and has_source else []
    main_source = getattr(scenario.controller, "acceleration_source", "main")
    others = [src for src in sources if src != main_source]
    if others:
        scen = {src: scenario.replace_controller(acceleration_source=src) for src in others}
        done = {src: _finished(out / f"acceleration-{src}", s) for src, s in scen.items()}
        todo = [src for src in others if done[src] is None]
        fresh = dict(zip(todo, simulate_batch([scen[src] for src in todo])))
        for src in others:
            folder = f"acceleration-{src}"
            r = done[src] or fresh[src]
            if done[src] is None:
                _write_run(r, out / folder, windows)
            extra[src] = (r, folder)
            results.append(r)
            log(
                f"  acceleration {src}: {r.status} {r.message}".rstrip()
                + (" (kept from a previous run)" if done[src] is not None else "")
            )
        fig = fig_source_comparison({main_source: main} | {k: v[0] for k, v in extra.items()})
        save_figure(
            fig, out / "figures" / "extra_source_comparison.png", provenance=main.provenance
        )
        captions.append(
            (
                "Extra: tracking errors under each acceleration source (erratum E8).",
                "figures/extra_source_comparison.png",
            )
        )

    realistic = None
    counterpart = scenario.report.get("realistic") if variants else None
    if counterpart:
        from quadsmc.scenario.model import load_scenario, scenario_texts

        real_scen = load_scenario(counterpart)
        real_text = "\n".join(scenario_texts(counterpart))
        real = simulate(real_scen)
        r_metrics, r_captions = _write_run(real, out / "realistic", metric_windows(real_scen))
        _write_reports(
            out / "realistic",
            build_report(
                real,
                metrics=r_metrics["metrics"],
                windows={k: tuple(v) for k, v in r_metrics["windows"].items()},
                figures=r_captions,
                scenario_text=real_text,
                command=f"quadsmc run {counterpart} --out {out / 'realistic'} --quick",
            ),
            [real],
        )
        realistic = (real, "realistic", real_text)
        results.append(real)
        log(f"  realistic counterpart {counterpart!r}: {real.status} {real.message}".rstrip())

    study = None
    reference = None
    if steps and main.ok:
        study = step_study(scenario, runs={scenario.solver.dt: main})
        half = next(
            (r for h, r in study["runs"].items() if math.isclose(h, scenario.solver.dt / 2)), None
        )
        if is_design(scenario) and half is not None and half.ok:
            # the claims' reference: the run and its half-step rerun are already there
            reference = reference_runs(scenario, coarse=main, fine=half)
        names = list(study["converged"])
        dts = sorted(h for h in study["values"])
        errs = {k: [abs(study["values"][h][k] - study["converged"][k]) for h in dts] for k in names}
        save_figure(
            fig_step_study(dts, errs, scenario=scenario, ylabel="|value - converged value|"),
            out / "figures" / "extra_step_study.png",
            provenance=main.provenance,
        )
        captions.append(
            (
                "Extra: step-size study (each headline number's distance to its "
                "Richardson estimate as dt -> 0).",
                "figures/extra_step_study.png",
            )
        )
        worst = max(
            names,
            key=lambda k: (
                abs(study["default_error"][k]) if np.isfinite(study["default_error"][k]) else -1.0
            ),
        )
        log(
            f"  step study: {len(dts)} steps; at the default step the largest error against "
            f"the converged value is {100 * study['default_error'][worst]:+.2g} % ({worst})"
        )

    check = None
    if scipy_seconds and main.ok and scenario.control.rate <= 0:
        check = cross_check(scenario, main, scipy_seconds)
        log(
            f"  scipy {check['method']} cross-check over {check['t_final']:g} s: "
            f"{check['wall_s']:.1f} s"
        )

    text = build_report(
        main,
        metrics=metrics["metrics"],
        windows={k: tuple(v) for k, v in metrics["windows"].items()},
        figures=captions,
        variants=extra,
        step_study=study,
        cross_check=check,
        scenario_text=scenario_text,
        command=command,
        realistic=realistic,
        reference=reference,
    )
    _write_reports(out, text, [main] + [r for r, _ in extra.values()])
    log(f"wrote {out / 'report.md'} and report.html ({time.perf_counter() - t0:.1f} s)")
    return results
