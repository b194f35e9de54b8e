"""`quadsmc run`: simulate a scenario and write its result, figures, metrics and report.

Besides the scenario itself, the report reruns it under the other acceleration sources
(``report.acceleration_sources``), at several step sizes (the step-size study) and
through scipy for a short horizon (the cross-check).

The metric windows and ``metrics.json`` are in `quadsmc.reports.run_metrics`, the
step-size study and the cross-check in `quadsmc.reports.convergence`; their names stay
importable from here.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from quadsmc.core.progress import Progress
from quadsmc.core.provenance import git_commit, package_version
from quadsmc.reports.convergence import CONVERGENCE_TARGET as CONVERGENCE_TARGET
from quadsmc.reports.convergence import ORDER_RANGE as ORDER_RANGE
from quadsmc.reports.convergence import STEP_FACTORS as STEP_FACTORS
from quadsmc.reports.convergence import cross_check as cross_check
from quadsmc.reports.convergence import headline_measures as headline_measures
from quadsmc.reports.convergence import richardson as richardson
from quadsmc.reports.convergence import step_study
from quadsmc.reports.figure_jobs import FigureJobs
from quadsmc.reports.html import write_html_report
from quadsmc.reports.interactive import result_figures, tracking_figure
from quadsmc.reports.realistic import REALISTIC_SIGNALS, paper_choice_overrides
from quadsmc.reports.run_metrics import clip_windows as clip_windows
from quadsmc.reports.run_metrics import metric_windows, write_metrics
from quadsmc.reports.run_report import build_report, variant_storage
from quadsmc.scenario.model import Scenario, load_scenario, scenario_texts
from quadsmc.sim.engine import simulate, simulate_batch
from quadsmc.sim.result import Result, atomic_write_text
from quadsmc.studies.claims import CLAIM_SIGNALS, is_design, reference_runs

#: What an acceleration-source variant's folder keeps of its run by default (``compared``):
#: what the report reads of it (its claims, the tracking errors the source-comparison figure
#: draws); its metrics (``metrics.json``) come from the whole run.
VARIANT_KEPT_SIGNALS = CLAIM_SIGNALS


def _write_run(result, out_dir, windows, *args, **kwargs):
    """Write a run's folder (`_start_run`, the same arguments, then wait for its figures):
    (metrics, captions)."""
    pending = _start_run(result, out_dir, windows, *args, **kwargs)
    pending.finish()
    return pending.metrics, pending.captions


class _PendingRun:
    """A run folder whose data and metrics are written and whose figures may still be being
    drawn (`FigureJobs`); `finish` waits for them, then writes ``complete.json``."""

    def __init__(self, result, out, metrics, captions, wait):
        self.result, self.out, self.metrics, self.captions = result, out, metrics, captions
        self._wait = wait

    def finish(self):
        if self._wait is not None:
            self._wait()
            self._wait = None
        # Written last: its presence marks the folder complete for a resumed rerun.
        atomic_write_text(
            self.out / "complete.json",
            json.dumps(
                {
                    "scenario_toml": self.result.scenario.to_toml(),
                    "git_commit": self.result.provenance.get("git_commit"),
                    "version": self.result.provenance.get("version"),
                }
            )
            + "\n",
        )
        return self


def _start_run(
    result,
    out_dir,
    windows,
    figures=True,
    formats=("npz",),
    precision="float64",
    signals=None,
    progress=None,
    jobs=None,
) -> _PendingRun:
    """Write ``result`` (`Result.save`: ``formats``, ``precision``, ``signals``) and its
    ``metrics.json`` into ``out_dir``, and start its figure set (in ``jobs``, a
    `FigureJobs`, or here)."""
    # matplotlib is heavy: the figures are imported when a run writes them, not on import
    from quadsmc.reports.figures.registry import PAPER_FIGURES, available_figures

    out = Path(out_dir)
    # complete.json, written last, marks the folder complete: an earlier run's goes first,
    # so that a rewrite cut short is never taken for a finished run
    (out / "complete.json").unlink(missing_ok=True)
    for fmt in ("csv", "mat"):  # an earlier run's other formats: not this run's data
        if fmt not in formats:
            (out / f"result.{fmt}").unlink(missing_ok=True)
    result.save(out, formats=formats, precision=precision, signals=signals)
    metrics = write_metrics(result, out, windows)  # from the run itself, not the file
    captions = []
    # the folder's figures are this run's: a previous run's (another controller's, a full
    # run's extras, a variant's from before variants had none) must not stay beside them
    shutil.rmtree(out / "figures", ignore_errors=True)
    wait = None
    if figures:
        keys = available_figures(result)  # no k_hat or sigma figures for a baseline
        on_saved = None
        if progress is not None:
            progress.grow(len(keys))
            on_saved = lambda stem: progress.advance(what=stem)  # noqa: E731
        for key in keys:
            _fn, stem, caption = PAPER_FIGURES[key]
            captions.append((caption, f"figures/{stem}.png"))
        wait = (jobs or FigureJobs(workers=0)).submit(result, out / "figures", keys, on_saved)
    return _PendingRun(result, out, metrics, captions, wait)


def _finished(out_dir, scenario):
    """The saved result in ``out_dir`` if a previous run of this very scenario (same
    configuration, package version and commit) completed there, else None."""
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


def _remove_stale_variants(out: Path, kept: set, realistic: bool) -> None:
    """Remove the variant folders an earlier run wrote into ``out`` that this run does not
    write (a full run's ``acceleration-*`` and ``realistic`` beside a ``--quick`` rerun, or
    another source list's): the folder holds this run's results only. A folder is removed
    only when it is a finished quadsmc run (its ``complete.json``)."""
    stale = [p for p in out.glob("acceleration-*") if p.name not in kept]
    if not realistic:
        stale.append(out / "realistic")
    for folder in stale:
        if folder.is_dir() and (folder / "complete.json").is_file():
            shutil.rmtree(folder)


def _write_reports(out, text, results):
    """``report.md`` and its interactive twin ``report.html`` (the first result's plots, the
    others' tracking: the acceleration-source variants)."""
    from quadsmc.reports.figures import acceleration_source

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


def run_and_report(
    scenario: Scenario,
    out_dir: str | os.PathLike,
    *,
    scenario_text: str = "",
    command: str = "",
    variants: bool = True,
    steps: bool = True,
    scipy_seconds: float = 1.0,
    formats: tuple[str, ...] = ("npz",),
    log: Callable[[str], object] = print,
    progress: Progress | None = None,
    figure_workers: int | None = None,
) -> list[Result]:
    """Run, write everything into ``out_dir``; returns the list of results (main first).
    ``formats``: the result files of each run (`Result.save`; ``npz`` is what a resumed
    run and ``quadsmc metrics`` read). ``progress``: where each phase is said (a bar on a
    terminal, `quadsmc.core.progress`); by default a line per phase through ``log``.
    ``figure_workers``: processes that draw the figure sets meanwhile
    (`quadsmc.reports.figure_jobs`; default one where there is a second core)."""
    with FigureJobs(figure_workers) as jobs:
        return _run_and_report(
            scenario,
            out_dir,
            scenario_text=scenario_text,
            command=command,
            variants=variants,
            steps=steps,
            scipy_seconds=scipy_seconds,
            formats=formats,
            log=log,
            progress=progress,
            jobs=jobs,
        )


def _run_and_report(
    scenario,
    out_dir,
    *,
    scenario_text,
    command,
    variants,
    steps,
    scipy_seconds,
    formats,
    log,
    progress,
    jobs,
):
    from quadsmc.reports.figures import fig_source_comparison, fig_step_study, save_figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in ("report.md", "report.html"):  # an earlier run's: written again at the end
        (out / name).unlink(missing_ok=True)
    windows = metric_windows(scenario)
    t0 = time.perf_counter()
    if progress is None:
        progress = Progress(log=log)
    log = progress.say
    has_source = hasattr(scenario.controller, "acceleration_source")
    sources = scenario.report.get("acceleration_sources", []) if variants and has_source else []
    main_source = getattr(scenario.controller, "acceleration_source", "main")
    others = [src for src in sources if src != main_source]
    counterpart = scenario.report.get("realistic") if variants else None
    # the phases of one step each: the run and its files; the variants and their figure;
    # the counterpart run and its report; the reports (the figures are added as known)
    progress.grow(2 + 2 * bool(others) + 2 * bool(counterpart) + 1)
    main = simulate(scenario)
    progress.advance(what="the run")
    do_steps = steps and main.ok
    do_check = bool(scipy_seconds) and main.ok and scenario.control.rate <= 0
    progress.grow(int(do_steps) + int(do_check))
    log(
        f"{scenario.name}: {main.status} {main.message}".rstrip()
        + f" ({main.provenance['wall_time_s'] * 1e3:.1f} ms)"
    )
    with progress.phase("result and metrics written, figures started"):
        pending = _start_run(main, out, windows, formats=formats, progress=progress, jobs=jobs)
    metrics, captions = pending.metrics, list(pending.captions)
    for name, why in metrics.get("windows_dropped", {}).items():
        log(f"note: no metrics over the window {name!r}: {why}")
    results = [main]

    extra = {}
    # Only controllers that take an acceleration source have variants to run (above).
    # the comparison runs are stored compactly (documented default: float32)
    precision, every = variant_storage(scenario)
    _remove_stale_variants(out, {f"acceleration-{src}" for src in others}, bool(counterpart))
    if others:
        scen = {src: scenario.replace_controller(acceleration_source=src) for src in others}
        done = {src: _finished(out / f"acceleration-{src}", s) for src, s in scen.items()}
        todo = [src for src in others if done[src] is None]
        fresh = dict(zip(todo, simulate_batch([scen[src] for src in todo])))
        progress.advance(what="the acceleration sources")
        for src in others:
            folder = f"acceleration-{src}"
            r = done[src] or fresh[src]
            if done[src] is None:
                # no figure set: the comparison figure below draws every source
                _write_run(
                    r,
                    out / folder,
                    windows,
                    figures=False,
                    formats=formats,
                    precision=precision,
                    signals=None if every else VARIANT_KEPT_SIGNALS,
                )
            extra[src] = (r, folder)
            results.append(r)
            log(
                f"  acceleration {src}: {r.status} {r.message}".rstrip()
                + (" (kept from a previous run)" if done[src] is not None else "")
            )
        with progress.phase("acceleration-source variants written, their figure drawn"):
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
    realistic_choices: dict = {}
    if counterpart:
        real_scen = load_scenario(counterpart)
        real_text = "\n".join(scenario_texts(counterpart))
        real = simulate(real_scen)
        progress.advance(what="the realistic counterpart")
        log(f"  realistic counterpart {counterpart!r}: {real.status} {real.message}".rstrip())
        real_pending = _start_run(
            real,
            out / "realistic",
            metric_windows(real_scen),
            formats=formats,
            precision=precision,
            signals=None if every else REALISTIC_SIGNALS,
            progress=progress,
            jobs=jobs,
        )
        realistic = (real, "realistic", real_text)
        results.append(real)
        # what its flight-ready choices change: each undone alone (numbers in the report)
        alternatives = paper_choice_overrides(real_scen)
        # one batch: the scalar kernel runs them side by side on the cores
        realistic_choices = dict(
            zip(
                alternatives,
                simulate_batch([real_scen.with_overrides(ov) for ov in alternatives.values()])
                if alternatives
                else [],
            )
        )

    study = None
    reference = None
    if do_steps:
        with progress.phase("step study") as ph:
            study = step_study(scenario, runs={scenario.solver.dt: main})
            half = next(
                (r for h, r in study["runs"].items() if math.isclose(h, scenario.solver.dt / 2)),
                None,
            )
            if is_design(scenario) and half is not None and half.ok:
                # the claims' reference: the run and its half-step rerun are already there
                reference = reference_runs(scenario, coarse=main, fine=half)
            names = list(study["converged"])
            dts = sorted(h for h in study["values"])
            errs = {
                k: [abs(study["values"][h][k] - study["converged"][k]) for h in dts] for k in names
            }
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
            default_error = study["default_error"]
            worst = max(
                names,
                key=lambda k: abs(default_error[k]) if np.isfinite(default_error[k]) else -1.0,
            )
            ph.line = (
                f"step study: {len(dts)} steps; at the default step the largest error against "
                f"the converged value is {100 * default_error[worst]:+.2g} % ({worst})"
            )

    check = None
    if do_check:
        with progress.phase("scipy cross-check") as ph:
            check = cross_check(scenario, main, scipy_seconds)
            ph.line = f"scipy {check['method']} cross-check over {check['t_final']:g} s"

    if counterpart:
        with progress.phase("realistic counterpart: figures and report written"):
            real_pending.finish()
            _write_reports(
                out / "realistic",
                build_report(
                    real,
                    metrics=real_pending.metrics["metrics"],
                    windows={k: tuple(v) for k, v in real_pending.metrics["windows"].items()},
                    figures=real_pending.captions,
                    scenario_text=real_text,
                    command=f"quadsmc run {counterpart} --out {out / 'realistic'} --quick",
                    formats=formats,
                    precision=precision,
                    kept_signals="all" if every else "compared",
                ),
                [real],
            )
    with progress.phase("figures, claims, report.md and report.html written"):
        pending.finish()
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
            realistic_choices=realistic_choices,
            reference=reference,
            formats=formats,
        )
        _write_reports(out, text, [main] + [r for r, _ in extra.values()])
    progress.close()
    log(f"wrote {out / 'report.md'} and report.html ({time.perf_counter() - t0:.1f} s)")
    return results
