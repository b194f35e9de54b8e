"""The ``compare`` command: one scenario under several controllers, ranked."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from quadsmc.cli.common import _window, emit_json
from quadsmc.core.outdir import claim
from quadsmc.scenario import model as sc

# The reports and studies are imported in the commands that use them (matplotlib, plotly,
# pandas, pyarrow, dask): ``quadsmc --version`` and a mistyped option answer at once.


def _compare(args: argparse.Namespace, argv: list[str] | None) -> int:
    """``quadsmc compare``: every controller on the scenario, then the table and report."""
    from quadsmc.reports.compare_report import write_comparison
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
    from quadsmc.core.progress import Progress

    progress = Progress(quiet=args.quiet, unit="run")
    log = progress.say
    window = _window(args.window)
    command = "quadsmc " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:]))
    with claim(out, "compare", force=args.force):
        comp = compare(
            scenario, names, gains=gains, sweep=sweep, window=window, log=log, progress=progress
        )
        write_comparison(comp, out, command=command, log=log, progress=progress)
    progress.close()
    log(f"wrote {out}/report.md, report.html, table.md, metrics.csv, metrics.json, figures/")
    bad = [r for r in comp.rows if r["status"] != "ok"]
    for r in bad:
        log(f"quadsmc: note: {r['controller']} diverged: {r['message']}")
    emit_json(
        args,
        {
            "out": str(out),
            "report": str(out / "report.md"),
            "scenario": scenario.name,
            "window": list(comp.window),
            "rows": comp.rows,
        },
    )
    return 0
