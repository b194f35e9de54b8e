"""Command-line interface: parse, validate, call the library, write files.

Exit status: 0 success, 2 bad input (one line on stderr), 3 a diverged run.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="quadsmc",
        description="Adaptive second-order terminal backstepping sliding-mode control of "
        "quadrotors: reproduce the paper, simulate, measure.",
    )
    p.add_argument("--version", action="store_true", help="print the version and exit")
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
    run.add_argument("--out", required=True, metavar="DIR", help="output directory")
    _add_set(run)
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
    cmp_.add_argument("--out", required=True, metavar="DIR", help="output directory")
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

    ani = sub.add_parser(
        "animate",
        help="render a saved run as a 3D animation (MP4 or GIF)",
        description="Render the run saved in RESULT (a directory written by "
        "'quadsmc run') as a 3D view of the vehicle (body axes "
        "and rotors) along its path with the reference: MP4 when "
        "ffmpeg is installed, GIF otherwise.",
    )
    ani.add_argument("result", help="directory written by 'quadsmc run'")
    ani.add_argument(
        "--out",
        metavar="FILE",
        help="output file, .mp4 or .gif (default: RESULT/animation.mp4, or .gif without ffmpeg)",
    )
    ani.add_argument("--fps", type=int, default=15, help="frames per second (default 15)")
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
        type=float,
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
    mc.add_argument("scenario")
    mc.add_argument("--runs", type=int, required=True, metavar="N")
    mc.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="FIELD=SPEC",
        help="sampled field: A..B (uniform), ±P%% (within P %% of the scenario's "
        "value) or N(MU,SIGMA) (normal); repeatable",
    )
    mc.add_argument("--out", required=True, metavar="DIR")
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
        "--local-cluster",
        type=int,
        metavar="WORKERS",
        help="start an in-process Dask LocalCluster with this many workers",
    )
    _add_set(mc)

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
    err.add_argument("--out", required=True, metavar="DIR", help="output directory")
    _add_set(err)

    show = sub.add_parser(
        "show",
        help="print a scenario's full configuration as TOML",
        description="Validate SCENARIO (with overrides) and print every "
        "field, defaults included, as TOML.",
    )
    show.add_argument("scenario")
    _add_set(show)

    from quadsmc.studies.tuning import add_parser as add_tune_parser

    add_tune_parser(sub)
    return p


def _add_set(p):
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a scenario field, e.g. --set controller.acceleration_source="
        "nominal, --set solver.dt=5e-4, --set disturbance.3.amplitude=10 "
        "(repeatable)",
    )


def _fail(msg: str, code: int = EXIT_BAD_INPUT) -> int:
    print(f"quadsmc: error: {msg}", file=sys.stderr)
    return code


def _window(text):
    if text is None:
        return None
    try:
        t0, t1 = (float(v) for v in text.split(":"))
    except ValueError:
        raise ValueError(f"--window {text!r} must be T0:T1 in seconds, e.g. 20:30") from None
    if not t0 < t1:
        raise ValueError(f"--window {text!r}: T0 must be smaller than T1")
    return t0, t1


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.version:
        from quadsmc import __version__

        print(__version__)
        return 0
    if args.command is None:
        _parser().print_help()
        return 0
    from quadsmc.core.schema import ConfigError

    try:
        return _dispatch(args, argv)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        return _fail(str(exc).splitlines()[0])
    except KeyboardInterrupt:
        return _fail("interrupted", 130)


def _dispatch(args, argv) -> int:
    from quadsmc.scenario import model as sc

    if args.command == "scenarios":
        for name, desc in sc.builtin_scenarios().items():
            print(f"{name:16s} {desc}")
        return 0
    if args.command == "show":
        scenario = sc.load_scenario(args.scenario, args.set)
        print(f"# {sc.describe_mismatch(scenario)}")
        print(scenario.to_toml(), end="")
        return 0
    if args.command == "errata":
        from quadsmc.reports.errata import run_errata

        scenario = sc.load_scenario(args.scenario, args.set)
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise ValueError(f"--out {args.out!r} exists and is not a directory")
        run_errata(scenario, out, log=lambda m: print(m, file=sys.stderr))
        return 0
    if args.command == "metrics":
        from quadsmc.metrics.formulas import channel_metrics, jsonable
        from quadsmc.sim.result import Result

        window = _window(args.window)
        result = Result.load(args.dir)
        print(json.dumps(jsonable(channel_metrics(result, window)), indent=2))
        return 0
    if args.command == "controllers":
        from quadsmc.controllers import CONTROLLERS
        from quadsmc.studies.comparison import ABLATIONS, controller_names, shipped_gains

        for name in controller_names():
            if name in ABLATIONS:
                what = ABLATIONS[name][1]
            else:
                what = CONTROLLERS[name].title + (
                    "  [tuned gains shipped]" if shipped_gains(name) else ""
                )
            print(f"{name:24s} {what}")
        return 0
    if args.command == "compare":
        return _compare(args, argv)
    if args.command == "animate":
        return _animate(args)
    if args.command == "montecarlo":
        from quadsmc.reports.montecarlo import report
        from quadsmc.studies.comparison import parse_controllers
        from quadsmc.studies.montecarlo import Study, parse_vary, run_study

        scenario = sc.load_scenario(args.scenario, args.set)
        if args.seed < 0:
            raise ValueError(f"--seed = {args.seed} must be >= 0")
        chunk = args.chunk
        stored = Path(args.out) / "study.json"
        if chunk is None and stored.exists():  # resuming: the chunking the study began with
            chunk = json.loads(stored.read_text()).get("config", {}).get("chunk")
        study = Study(
            scenario,
            tuple(parse_vary(v) for v in args.vary),
            args.runs,
            parse_controllers(args.controllers or "asotbsmc"),
            args.seed,
            chunk,
            _window(args.window),
        )
        client = None
        if args.scheduler or args.local_cluster:
            from distributed import Client, LocalCluster

            if args.scheduler:
                try:
                    client = Client(args.scheduler, timeout=10)
                except (OSError, TimeoutError) as exc:
                    raise ValueError(
                        f"--scheduler {args.scheduler!r} is unreachable: {exc}"
                    ) from None
            else:
                if args.local_cluster < 1:
                    raise ValueError(f"--local-cluster = {args.local_cluster} must be >= 1")
                client = Client(
                    LocalCluster(n_workers=args.local_cluster, threads_per_worker=1, processes=True)
                )
        try:
            done = run_study(
                study, args.out, log=lambda m: print(m, file=sys.stderr), client=client
            )
        finally:
            if client is not None:
                client.close()
        report(args.out)
        print(
            f"wrote {args.out}/report.md and report.html ({done['chunks_run']} of "
            f"{done['chunks_total']} "
            "chunks run now, the rest kept)",
            file=sys.stderr,
        )
        return 0
    if args.command == "tune":
        from quadsmc.studies.tuning import run_cli

        return run_cli(args)
    if args.command == "run":
        # Validate everything before any work starts.
        scenario = sc.load_scenario(args.scenario, args.set)
        if args.controller and args.gains:
            raise ValueError(
                "give either --controller or --gains (a gains file names its controller)"
            )
        if args.controller:
            from quadsmc.studies.comparison import controller_table, parse_controllers

            parse_controllers(args.controller)
            scenario = scenario.with_controller(controller_table(args.controller, scenario)[0])
        if args.gains:
            from quadsmc.studies.tuning import load_gains

            scenario = scenario.with_controller(load_gains(args.gains))
        if args.method:
            scenario = scenario.with_overrides([f"solver.method={args.method}"])
        if args.scipy_seconds < 0:
            raise ValueError(f"--scipy-seconds = {args.scipy_seconds} must be >= 0")
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise ValueError(f"--out {args.out!r} exists and is not a directory")
        text = "\n".join(sc.scenario_texts(args.scenario))
        if args.controller or args.gains:
            from quadsmc.reports.run_report import without_section

            # the file's [controller] assumptions are not those of the controller that ran
            text = without_section(text, "controller")
        from quadsmc.reports.run import run_and_report

        command = "quadsmc " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:]))
        quick = args.quick or scenario.solver.method != "rk4"
        results = run_and_report(
            scenario,
            out,
            scenario_text=text,
            command=command,
            variants=not quick,
            steps=not quick,
            scipy_seconds=0 if quick else args.scipy_seconds,
            log=lambda m: print(m, file=sys.stderr),
        )
        bad = [r for r in results if not r.ok]
        if bad:
            names = "; ".join(
                f"{r.scenario.name} ({getattr(r.scenario.controller, 'acceleration_source', '')})"
                f" {r.message}"
                for r in bad
            )
            return _fail(names, EXIT_DIVERGED)
        return 0
    raise AssertionError(args.command)


def _animate(args) -> int:
    from quadsmc.reports.animate import animate, ffmpeg_available, render_frame
    from quadsmc.sim.result import Result

    for name, value, low in (("--fps", args.fps, 1), ("--max-frames", args.max_frames, 2)):
        if value < low:
            raise ValueError(f"{name} = {value} must be >= {low}")
    if not args.speed > 0:
        raise ValueError(f"--speed = {args.speed} must be > 0")
    if not Path(args.result).is_dir():
        raise ValueError(f"result {args.result!r} is not a directory written by 'quadsmc run'")
    result = Result.load(args.result)
    if args.frame is not None:
        out = Path(args.out or Path(args.result) / f"frame_{args.frame:g}s.png")
        if out.suffix.lower() != ".png":
            raise ValueError(f"--out {str(out)!r}: a single frame is written as .png")
        print(f"wrote {render_frame(result, args.frame, out)}", file=sys.stderr)
        return 0
    default = "animation.mp4" if ffmpeg_available() else "animation.gif"
    out = Path(args.out or Path(args.result) / default)
    if out.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"--out {str(out)!r} must end in .mp4 or .gif")
    written = animate(result, out, fps=args.fps, speed=args.speed, max_frames=args.max_frames)
    note = "" if written == out else " (no ffmpeg here: GIF instead of MP4)"
    print(f"wrote {written}{note}", file=sys.stderr)
    return 0


def _compare(args, argv) -> int:
    from quadsmc.reports.compare_report import write_comparison
    from quadsmc.scenario import model as sc
    from quadsmc.studies.comparison import compare, parse_controllers, parse_sweep

    scenario = sc.load_scenario(args.scenario, args.set)
    names = parse_controllers(args.controllers)
    gains = {}
    for path in args.gains:
        from quadsmc.studies.tuning import load_gains

        table = load_gains(path)
        kind = table["kind"]
        if kind in gains:
            raise ValueError(
                f"--gains {path!r}: a second gains file for {kind!r}; give one per controller"
            )
        if not any(n == kind or (kind == "asotbsmc" and n.startswith("asotbsmc")) for n in names):
            raise ValueError(
                f"--gains {path!r} is for {kind!r}, which is not among the "
                f"compared controllers ({', '.join(names)})"
            )
        gains[kind] = table
    sweep = parse_sweep(args.sweep)
    if sweep:
        for v in sweep[1]:  # validate every value before the first run
            scenario.with_overrides([f"{sweep[0]}={v}"])
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {args.out!r} exists and is not a directory")
    log = lambda m: print(m, file=sys.stderr)  # noqa: E731
    comp = compare(scenario, names, gains=gains, sweep=sweep, window=_window(args.window), log=log)
    command = "quadsmc " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:]))
    write_comparison(comp, out, command=command, log=log)
    print(
        f"wrote {out}/report.md, report.html, table.md, metrics.csv, metrics.json, figures/",
        file=sys.stderr,
    )
    bad = [r for r in comp.rows if r["status"] != "ok"]
    for r in bad:
        print(f"quadsmc: note: {r['controller']} diverged: {r['message']}", file=sys.stderr)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
