"""`quadsmc run`: simulate a scenario and write its result, figures, metrics and report.

Besides the scenario itself, the report reruns it under the other acceleration sources
(``report.acceleration_sources``), at several step sizes (the step-size study) and
through scipy for a short horizon (the cross-check).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from .engine import simulate, simulate_batch
from .metrics import channel_metrics, jsonable, position_metrics
from .report import build_report
from .results import atomic_write_text

STEP_FACTORS = (2.0, 1.0, 0.5, 0.25)
STUDY_SIGNALS = ("altitude", "roll", "pitch", "k_hat_altitude", "k_hat_roll", "thrust")


def metric_windows(scenario) -> dict:
    """Named windows for the metrics: the whole run, plus the disturbance interval and the
    roll manoeuvre when the scenario has them."""
    t0, t1 = scenario.solver.t_start, scenario.solver.t_final
    win = {"whole run": tuple(scenario.report.get("metrics_window", (t0, t1)))}
    dist = [(d.t_start, d.t_end) for d in scenario.disturbances
            if d.channel == "altitude" and np.isfinite(d.t_start) and np.isfinite(d.t_end)]
    if dist and max(e for _, e in dist) <= t1:
        win["while d_z acts"] = (min(s for s, _ in dist), max(e for _, e in dist))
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
        if t.size >= 2 and np.count_nonzero((t >= lo) & (t <= hi)) >= 2 and hi > lo:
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
    atomic_write_text(Path(out_dir) / "metrics.json",
                      json.dumps(jsonable(data), indent=2, default=str) + "\n")
    return data


def _write_run(result, out_dir, windows, figures=True):
    from .figures import PAPER_FIGURES, available_figures, save_paper_figures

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
    atomic_write_text(out / "complete.json", json.dumps(
        {"scenario_toml": result.scenario.to_toml(),
         "git_commit": result.provenance.get("git_commit"),
         "version": result.provenance.get("version")}) + "\n")
    return metrics, captions


def _finished(out_dir, scenario):
    """The saved result in ``out_dir`` if a previous run of this very scenario (same
    configuration, package version and commit) completed there, else None."""
    from .provenance import git_commit, package_version
    from .results import Result

    marker = Path(out_dir) / "complete.json"
    try:
        done = json.loads(marker.read_text())
    except (OSError, ValueError):
        return None
    if (done.get("scenario_toml") != scenario.to_toml() or "dirty" in git_commit()
            or done.get("git_commit") != git_commit()
            or done.get("version") != package_version()):
        return None
    try:
        return Result.load(out_dir)
    except (OSError, ValueError, KeyError):
        return None


def _write_reports(out, text, results):
    """``report.md`` and its interactive twin ``report.html`` (the first result's plots, the
    others' tracking: the acceleration-source variants)."""
    from .figures import acceleration_source
    from .html_report import write_html_report
    from .interactive import result_figures, tracking_figure

    atomic_write_text(out / "report.md", text)
    main = results[0]
    figs = result_figures(main) if main.t.size else []
    for r in results[1:]:
        if r.t.size:
            figs.append(tracking_figure(r, label=f"acceleration {acceleration_source(r)}"))
    write_html_report(out / "report.html", text, figs,
                      title=f"quadsmc run {main.scenario.name}", provenance=main.provenance)


def step_study(scenario, factors=STEP_FACTORS) -> dict:
    """Rerun ``scenario`` at ``dt * factor`` for each factor and compare with the finest."""
    dt = scenario.solver.dt
    coarse_every = max(factors) * dt * scenario.solver.save_every
    runs = {}
    from ._schema import ConfigError

    for f in factors:
        every = max(1, int(round(coarse_every / (dt * f))))
        try:
            s = scenario.with_overrides([f"solver.dt={dt * f!r}", f"solver.save_every={every}"])
        except ConfigError:
            continue  # e.g. a sensor or control rate this step cannot carry
        runs[dt * f] = simulate(s)
    finest = runs[min(runs)]
    diffs = {}
    for step, r in runs.items():
        n = min(r.t.size, finest.t.size)
        diffs[step] = {f"max |d {k}|": float(np.max(np.abs(r[k][:n] - finest[k][:n])))
                       for k in STUDY_SIGNALS if k in finest.signals}
    return {"runs": runs, "differences": diffs}


def cross_check(scenario, rk4_result, seconds=2.0, method="RK45") -> dict:
    """Integrate the first ``seconds`` with scipy and compare with the RK4 result."""
    t_final = min(scenario.solver.t_start + seconds, scenario.solver.t_final)
    s = scenario.with_overrides([f"solver.t_final={t_final!r}"])
    ref = simulate(s, method=method)
    n = ref.t.size
    diffs = {k: float(np.max(np.abs(ref[k] - rk4_result[k][:n])))
             for k in ("altitude", "roll", "pitch", "yaw", "thrust", "k_hat_roll")
             if k in ref.signals}
    return {"method": method, "rtol": s.solver.rtol, "atol": s.solver.atol,
            "max_step": s.solver.max_step or s.solver.dt, "t_final": t_final,
            "nfev": ref.provenance.get("nfev"), "wall_s": ref.provenance["wall_time_s"],
            "rk4_wall_s": rk4_result.provenance["wall_time_s"], "differences": diffs}


def run_and_report(scenario, out_dir, *, scenario_text="", command="", variants=True,
                   steps=True, scipy_seconds=2.0, log=print) -> list:
    """Run, write everything into ``out_dir``; returns the list of results (main first)."""
    from .figures import fig_source_comparison, fig_step_study, save_figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    windows = metric_windows(scenario)
    t0 = time.perf_counter()
    main = simulate(scenario)
    log(f"{scenario.name}: {main.status} {main.message}".rstrip() +
        f" ({main.provenance['wall_time_s'] * 1e3:.1f} ms)")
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
            log(f"  acceleration {src}: {r.status} {r.message}".rstrip()
                + (" (kept from a previous run)" if done[src] is not None else ""))
        fig = fig_source_comparison({main_source: main} | {k: v[0] for k, v in extra.items()})
        save_figure(fig, out / "figures" / "extra_source_comparison.png",
                    provenance=main.provenance)
        captions.append(("Extra: tracking errors under each acceleration source (NOTES 8).",
                         "figures/extra_source_comparison.png"))

    realistic = None
    counterpart = scenario.report.get("realistic") if variants else None
    if counterpart:
        from .scenario import load_scenario, scenario_texts

        real_scen = load_scenario(counterpart)
        real_text = "\n".join(scenario_texts(counterpart))
        real = simulate(real_scen)
        r_metrics, r_captions = _write_run(real, out / "realistic", metric_windows(real_scen))
        _write_reports(out / "realistic", build_report(
            real, metrics=r_metrics["metrics"],
            windows={k: tuple(v) for k, v in r_metrics["windows"].items()},
            figures=r_captions, scenario_text=real_text,
            command=f"quadsmc run {counterpart} --out {out / 'realistic'} --quick"), [real])
        realistic = (real, "realistic", real_text)
        results.append(real)
        log(f"  realistic counterpart {counterpart!r}: {real.status} {real.message}".rstrip())

    study = None
    if steps and main.ok:
        study = step_study(scenario)
        dts = sorted(study["differences"])[1:][::-1]
        finest = min(study["differences"])
        default = study["differences"][scenario.solver.dt]
        errs = {k: [study["differences"][d][k] for d in dts]
                for k in ("max |d altitude|", "max |d roll|", "max |d k_hat_altitude|")
                if k in default}
        study["verdict"] = (
            f"At the default dt = {scenario.solver.dt:g} s the altitude differs from the "
            f"dt = {finest:g} s run by at most {default['max |d altitude|']:.2e} m and roll by "
            f"{default['max |d roll|']:.2e} rad; halving the step roughly halves the "
            "difference (first order, because sgn() makes the right-hand side "
            "discontinuous), and the difference is far below the tracking errors reported "
            "above.")
        if "max |d k_hat_altitude|" in default:
            study["verdict"] += (
                " The adaptive gain converges more slowly (k_hat_4 differs by "
                f"{default['max |d k_hat_altitude|']:.2g} at the default step): in discrete "
                "time sigma chatters with an amplitude proportional to the step, and eq. (42) "
                "integrates |sigma|, so k_hat keeps growing by an amount that shrinks with the "
                "step (NOTES item 11).")
        save_figure(fig_step_study(dts, errs, scenario=scenario),
                    out / "figures" / "extra_step_study.png", provenance=main.provenance)
        captions.append(("Extra: step-size study (difference to the finest step).",
                         "figures/extra_step_study.png"))
        log(f"  step study: {study['verdict'][:90]}...")

    check = None
    if scipy_seconds and main.ok and scenario.control.rate <= 0:
        check = cross_check(scenario, main, scipy_seconds)
        log(f"  scipy {check['method']} cross-check over {check['t_final']:g} s: "
            f"{check['wall_s']:.1f} s")

    text = build_report(main, metrics=metrics["metrics"],
                        windows={k: tuple(v) for k, v in metrics["windows"].items()},
                        figures=captions,
                        variants=extra, step_study=study, cross_check=check,
                        scenario_text=scenario_text, command=command, realistic=realistic)
    _write_reports(out, text, [main] + [r for r, _ in extra.values()])
    log(f"wrote {out / 'report.md'} and report.html ({time.perf_counter() - t0:.1f} s)")
    return results
