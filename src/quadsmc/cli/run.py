"""The commands that simulate one scenario and report on it: ``run`` and ``errata``."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from quadsmc.cli.common import EXIT_DIVERGED, _fail, emit_json, say
from quadsmc.core.outdir import claim
from quadsmc.scenario import model as sc

# The reports and studies are imported in the commands that use them (matplotlib, plotly,
# pandas, pyarrow, dask): ``quadsmc --version`` and a mistyped option answer at once.


def _run(args: argparse.Namespace, argv: list[str] | None) -> int:
    """``quadsmc run``: simulate, then write the result, figures, metrics and reports."""
    # Validate everything before any work starts.
    scenario = sc.load_scenario(args.scenario, args.set)
    if args.controller and args.gains:
        raise ValueError("give either --controller or --gains (a gains file names its controller)")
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
    text = "\n".join(sc.scenario_texts(args.scenario))
    if args.controller or args.gains:
        from quadsmc.reports.run_report import without_section

        # the file's [controller] assumptions are not those of the controller that ran
        text = without_section(text, "controller")
    from quadsmc.reports.run import run_and_report

    command = "quadsmc " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:]))
    quick = args.quick or scenario.solver.method != "rk4"
    from quadsmc.core.progress import Progress

    progress = Progress(quiet=args.quiet)
    with claim(out, "run", force=args.force):
        results = run_and_report(
            scenario,
            out,
            scenario_text=text,
            command=command,
            variants=not quick,
            steps=not quick,
            scipy_seconds=0 if quick else args.scipy_seconds,
            formats=args.format,
            progress=progress,
        )
    emit_json(
        args,
        {
            "out": str(out),
            "report": str(out / "report.md"),
            "formats": list(args.format),
            "results": [
                {
                    "scenario": r.scenario.name,
                    "controller": r.scenario.controller.name,
                    "acceleration_source": getattr(
                        r.scenario.controller, "acceleration_source", None
                    ),
                    "status": r.status,
                    "message": r.message,
                }
                for r in results
            ],
        },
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


def _export_c(args: argparse.Namespace) -> int:
    """``quadsmc export-c``: the C flight code with the scenario's gains."""
    from quadsmc.interop.flight_c import c_params, export_c

    scenario = sc.load_scenario(args.scenario, args.set)
    c_params(scenario)  # what the C code lacks is refused before the folder is touched
    out = Path(args.out)
    with claim(out, "export-c", force=args.force):
        files = export_c(scenario, out)
    say(args)(f"wrote {len(files)} files to {out} (README.md says how to build them)")
    return 0


def _errata(args: argparse.Namespace) -> int:
    """``quadsmc errata``: the scenario once per printed form of the paper."""
    from quadsmc.reports.errata import run_errata

    scenario = sc.load_scenario(args.scenario, args.set)
    out = Path(args.out)
    with claim(out, "errata", force=args.force):
        run_errata(scenario, out, log=say(args))
    return 0
