"""The command line's grammar: every command, option and help text (argparse).

One function, `_parser`, declares it straight through, one block per command, so the
options read as ``quadsmc COMMAND --help`` prints them.
"""

from __future__ import annotations

import argparse

from quadsmc.cli.common import (
    OneLineParser,
    finite_float,
    out_path,
    positive_int,
    result_formats,
)


def _parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="quadsmc",
        description="Adaptive second-order terminal backstepping sliding-mode control of "
        "quadrotors: reproduce the paper, simulate, measure.",
    )
    p.add_argument("--version", action="store_true", help="print the version and exit")
    p.add_argument(
        "--debug",
        action="store_true",
        help="on an unexpected error, print its traceback (a bug report's) instead of one line",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser(
        "run",
        help="simulate a scenario; write result, figures, metrics.json, report.md and report.html",
        description="Simulate SCENARIO (a built-in name or a TOML file) and "
        "write result.{npz,csv,mat}, figures/, metrics.json, "
        "report.md and report.html (the same report, interactive, "
        "self-contained) into DIR. The report also reruns the "
        "scenario under the other acceleration sources "
        "(subfolders), at "
        "several step sizes, and through scipy for a short "
        "horizon.",
    )
    run.add_argument(
        "scenario", help="built-in scenario name (see 'quadsmc scenarios') or a path to a TOML file"
    )
    run.add_argument("--out", type=out_path, required=True, metavar="DIR", help="output directory")
    _add_set(run)
    _add_force(run)
    _add_output_mode(run)
    run.add_argument(
        "--method",
        choices=("rk4", "RK45", "DOP853", "LSODA"),
        help="integrator (default: the scenario's solver.method)",
    )
    run.add_argument(
        "--quick",
        action="store_true",
        help="only the scenario itself: no other acceleration sources, no "
        "step-size study, no scipy cross-check",
    )
    run.add_argument(
        "--controller",
        metavar="NAME",
        help="run another controller on the scenario: a name from 'quadsmc "
        "controllers' (baselines with their shipped tuned gains, ablations "
        "with the scenario's gains), replacing the scenario's [controller]",
    )
    run.add_argument(
        "--gains",
        metavar="FILE.toml",
        help="run with the controller table of a gains file (as written by "
        "'quadsmc tune'), replacing the scenario's [controller]",
    )
    run.add_argument(
        "--scipy-seconds",
        type=float,
        default=1.0,
        metavar="T",
        help="horizon of the scipy cross-check in s (0 skips it; default 1)",
    )
    run.add_argument(
        "--format",
        type=result_formats,
        default=("npz",),
        metavar="LIST",
        help="result files besides scenario.toml and provenance.json: any of npz (compressed, "
        "what 'quadsmc metrics' and Result.load read; always written), csv, mat, "
        "comma-separated (default: npz)",
    )

    met = sub.add_parser(
        "metrics",
        help="print metrics of a saved run as JSON",
        description="Print {channel: {metric: value}} for the run saved in DIR over a time window.",
    )
    met.add_argument("dir", help="directory written by 'quadsmc run'")
    met.add_argument("--window", metavar="T0:T1", help="time window in s (default: the whole run)")

    cmp_ = sub.add_parser(
        "compare",
        help="run a scenario under several controllers; write a metrics table, "
        "overlay plots and a ranking report",
        description="Run SCENARIO under each controller (batched on the compiled engine) and "
        "write metrics.csv, table.md, metrics.json, figures/, report.md and "
        "report.html into DIR. Without --controllers every controller runs: the "
        "proposed one with "
        "the scenario's gains, its ablations, and every baseline with the tuned "
        "gains shipped with quadsmc.",
    )
    cmp_.add_argument("scenario", help="built-in scenario name or a TOML file")
    cmp_.add_argument("--out", type=out_path, required=True, metavar="DIR", help="output directory")
    cmp_.add_argument(
        "--controllers",
        metavar="A,B,...",
        help="comma-separated comparison entries (default: all); see 'quadsmc controllers'",
    )
    cmp_.add_argument(
        "--gains",
        action="append",
        default=[],
        metavar="FILE.toml",
        help="gains file (as written by 'quadsmc tune') for its controller, "
        "replacing the shipped gains (repeatable)",
    )
    cmp_.add_argument(
        "--sweep",
        metavar="FIELD=V1,V2,...",
        help="run every controller at each value of a scenario field, e.g. "
        "disturbance.3.amplitude=0,10,20,30",
    )
    cmp_.add_argument(
        "--window",
        metavar="T0:T1",
        help="metrics window in s (default: the scenario's report window)",
    )
    _add_set(cmp_)
    _add_force(cmp_)
    _add_output_mode(cmp_)

    ani = sub.add_parser(
        "animate",
        help="render a saved run as a 3D animation (MP4 or GIF)",
        description="Render the run saved in RESULT (a directory written by "
        "'quadsmc run') as a 3D view of the vehicle (body axes "
        "and rotors) along its path with the reference: MP4 when "
        "ffmpeg is installed, GIF otherwise.",
    )
    ani.add_argument("result", help="directory written by 'quadsmc run'")
    _add_output_mode(ani, json=False)
    ani.add_argument(
        "--out",
        type=out_path,
        metavar="FILE",
        help="output file, .mp4 or .gif (default: RESULT/animation.mp4, or .gif without ffmpeg)",
    )
    ani.add_argument("--fps", type=positive_int, default=15, help="frames per second (default 15)")
    ani.add_argument(
        "--speed", type=float, default=2.0, help="playback speed, times real time (default 2)"
    )
    ani.add_argument(
        "--max-frames",
        type=int,
        default=400,
        help="at most this many frames; the speed rises to fit (default 400)",
    )
    ani.add_argument(
        "--frame",
        type=finite_float,
        metavar="T",
        help="write only the frame at time T (s) as a PNG instead",
    )

    mc = sub.add_parser(
        "montecarlo",
        help="Monte Carlo robustness study of a scenario",
        description="Run SCENARIO N times per controller with fields sampled "
        "per run (seeded: run i is regenerated from the seed and "
        "i), stream status and metrics to Parquet files in DIR "
        "(a killed study resumes), and write report.md and "
        "report.html.",
    )
    mc.add_argument("scenario", help="built-in scenario name or a TOML file (the nominal scenario)")
    mc.add_argument(
        "--runs",
        type=positive_int,
        required=True,
        metavar="N",
        help="runs per controller (each on its own seeded sample)",
    )
    mc.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="FIELD=SPEC",
        help="sampled field: A..B (uniform), ±P%% (within P %% of the scenario's "
        "value) or N(MU,SIGMA) (normal); repeatable",
    )
    mc.add_argument(
        "--out",
        type=out_path,
        required=True,
        metavar="DIR",
        help="study folder (study.json, runs/*.parquet, report.md, report.html); "
        "the same command again resumes a killed study",
    )
    mc.add_argument(
        "--controllers",
        metavar="A,B,...",
        help="comparison entries on identical samples (default: asotbsmc)",
    )
    mc.add_argument("--seed", type=int, default=0, help="study seed (default 0)")
    mc.add_argument(
        "--chunk",
        type=int,
        default=None,
        help="runs per compiled batch and per Parquet file (default 128 on the "
        "fast path of the proposed controller on the ideal plant, else 32)",
    )
    mc.add_argument("--window", metavar="T0:T1", help="metrics window in s")
    mc.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the chunks on an existing Dask cluster (e.g. tcp://host:8786)",
    )
    mc.add_argument(
        "--scheduler-file",
        metavar="FILE",
        help="run the chunks on the Dask cluster whose scheduler wrote FILE (`dask "
        "scheduler --scheduler-file FILE`; docs/cluster.md)",
    )
    mc.add_argument(
        "--local-cluster",
        type=positive_int,
        metavar="WORKERS",
        help="start an in-process Dask LocalCluster with this many worker processes, one "
        "thread (one core) each",
    )
    _add_set(mc)
    _add_force(mc)
    _add_output_mode(mc)

    cmpl = sub.add_parser(
        "compile",
        help="compile the simulation kernels into the cache now (make install does)",
        description="Compile the common simulation kernels into numba's cache, so the "
        "next commands load them in about a second (quadsmc.cli.compile).",
    )
    _add_output_mode(cmpl, json=False)

    exc = sub.add_parser(
        "export-c",
        help="write the proposed controller as C flight code with a scenario's gains",
        description="Check that SCENARIO's controller is one the C flight code implements "
        "(the proposed law with the observer, a fixed control.rate), then write into DIR "
        "the C99 sources, quadsmc_gains.h with its gains, a Crazyflie out-of-tree "
        "controller app and a README (quadsmc.interop.flight_c).",
    )
    exc.add_argument(
        "scenario", help="built-in scenario name (e.g. paper-realistic) or a TOML file"
    )
    exc.add_argument("--out", type=out_path, required=True, metavar="DIR", help="output directory")
    _add_set(exc)
    _add_force(exc)
    _add_output_mode(exc, json=False)

    ctl = sub.add_parser(
        "controllers",
        help="list the controllers and ablations to compare",
        description="List every comparison entry and where its gains come from.",
    )
    ctl.set_defaults()

    sc = sub.add_parser(
        "scenarios",
        help="list the built-in scenarios",
        description="List the scenarios shipped with quadsmc.",
    )
    sc.set_defaults()

    err = sub.add_parser(
        "errata",
        help="run a scenario once per printed form of the paper "
        "(docs/errata.md) against the corrected controller",
        description="Run SCENARIO with the corrected controller, then once "
        "per equation the paper prints differently "
        "(controller.as_printed, plant/model.as_printed, eq. 61's "
        "remedy) and once with all of them; write errata.md (which "
        "claims each breaks, the headline numbers), errata.json and "
        "figures/errata.png into DIR.",
    )
    err.add_argument("scenario", help="built-in scenario name (e.g. paper) or a TOML file")
    err.add_argument("--out", type=out_path, required=True, metavar="DIR", help="output directory")
    _add_set(err)
    _add_force(err)
    _add_output_mode(err, json=False)

    show = sub.add_parser(
        "show",
        help="print a scenario's full configuration as TOML, with its file's comments",
        description="Validate SCENARIO (with overrides) and print every "
        "field, defaults included, as TOML: the scenario file's text (its bases' merged "
        "in), its comments (the ASSUMPTIONs) kept, each --set field with its new value "
        "marked '# --set', the defaults after the file's fields. The text loads back to "
        "the same scenario.",
    )
    show.add_argument(
        "scenario", help="built-in scenario name (see 'quadsmc scenarios') or a path to a TOML file"
    )
    _add_set(show)

    # the tuning study declares its own command; imported here, at the end, to keep
    # ``import quadsmc.cli`` light
    from quadsmc.studies.tuning import add_parser as add_tune_parser

    add_tune_parser(sub)
    _add_completers(p)
    return p


def complete_scenario(prefix: str, **kwargs) -> list[str]:
    """Shell completions of a scenario argument (argcomplete's completer): the built-in
    scenario names and the ``.toml`` files (and folders) that start with ``prefix``.

    Examples
    --------
    >>> complete_scenario("paper")
    ['paper', 'paper-realistic']
    """
    from pathlib import Path

    from quadsmc.scenario.loading import builtin_scenarios

    names = [n for n in builtin_scenarios() if n.startswith(prefix)]
    folder, _, start = prefix.rpartition("/")
    where = Path(folder or ".")
    try:
        entries = sorted(where.iterdir()) if where.is_dir() else []
    except OSError:
        entries = []
    found = [
        (f"{folder}/{e.name}" if folder else e.name) + ("/" if e.is_dir() else "")
        for e in entries
        if e.name.startswith(start)
        and not e.name.startswith(".")
        and (e.is_dir() or e.suffix == ".toml")
    ]
    return names + found


def _add_completers(parser: argparse.ArgumentParser) -> None:
    """Give every scenario argument (``SCENARIO``, ``tune --scenario``) `complete_scenario`
    (an attribute argcomplete reads; argparse ignores it)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _add_completers(sub)
        elif action.dest == "scenario":
            action.completer = complete_scenario  # type: ignore[attr-defined]


def _add_output_mode(p: argparse.ArgumentParser, json: bool = True) -> None:
    """``--quiet`` (only errors on stderr) and, where a command has a summary to give,
    ``--json`` (that summary as one JSON object on stdout, for scripts)."""
    p.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="say nothing but errors: no progress bar, phase lines or compile notice",
    )
    if json:
        p.add_argument(
            "--json",
            action="store_true",
            help="print a summary as one JSON object on stdout when done (what ran, its "
            "status, the files written); stderr keeps the progress unless --quiet",
        )


def _add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--force",
        action="store_true",
        help="write into --out even when another command wrote it or it holds files "
        "quadsmc did not write (quadsmc.core.outdir)",
    )


def _add_set(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a scenario field, e.g. --set controller.acceleration_source="
        "nominal, --set solver.dt=5e-4, --set disturbance.3.amplitude=10 "
        "(repeatable)",
    )
