"""The ``montecarlo`` command: a seeded robustness study, optionally on a Dask cluster."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from quadsmc.cli.common import _window, emit_json, say
from quadsmc.core.outdir import claim
from quadsmc.scenario import model as sc

# The reports and studies are imported in the commands that use them (matplotlib, plotly,
# pandas, pyarrow, dask): ``quadsmc --version`` and a mistyped option answer at once.


def _montecarlo(args: argparse.Namespace) -> int:
    """``quadsmc montecarlo``: run (or resume) the study, then write its report."""
    from quadsmc.reports.montecarlo import report
    from quadsmc.studies.comparison import parse_controllers
    from quadsmc.studies.montecarlo import Study, parse_vary, run_study

    scenario = sc.load_scenario(args.scenario, args.set)
    if args.seed < 0:
        raise ValueError(f"--seed = {args.seed} must be >= 0")
    chunk = args.chunk
    stored = Path(args.out) / "study.json"
    if chunk is None and stored.exists():  # resuming: the chunking the study began with
        try:
            chunk = json.loads(stored.read_text()).get("config", {}).get("chunk")
        except (ValueError, AttributeError) as exc:
            raise ValueError(
                f"{stored} is corrupt ({exc}): move it away to start the study afresh"
            ) from None
    study = Study(
        scenario,
        tuple(parse_vary(v) for v in args.vary),
        args.runs,
        parse_controllers(args.controllers or "asotbsmc"),
        args.seed,
        chunk,
        _window(args.window),
    )
    client = _dask_client(args)
    try:
        if client is not None:  # before the folder is claimed: nothing written
            from quadsmc.studies.montecarlo.dask_workers import check_workers

            check_workers(client)
        with claim(args.out, "montecarlo", force=args.force):
            done = run_study(study, args.out, log=say(args), client=client, progress=not args.quiet)
            report(args.out)
    finally:
        if client is not None:
            client.close()
    kept = done["chunks_total"] - done["chunks_run"]
    how = (
        f"{done['chunks_run']} chunks run now, {kept} kept from before"
        if kept
        else f"{done['chunks_run']} chunks"
    )
    say(args)(f"wrote {args.out}/report.md and report.html ({how})")
    emit_json(args, {"out": str(args.out), "report": f"{args.out}/report.md", **done})
    return 0


def _dask_client(args: argparse.Namespace):
    """The Dask client of ``--scheduler``, ``--scheduler-file`` or ``--local-cluster`` (at
    most one of them), or None: the chunks then run in this process."""
    given = [
        f"--{name.replace('_', '-')}"
        for name in ("scheduler", "scheduler_file", "local_cluster")
        if getattr(args, name, None)
    ]
    if not given:
        return None
    if len(given) > 1:
        raise ValueError(f"{' and '.join(given)} were both given: choose one of them")
    from distributed import Client, LocalCluster

    if args.local_cluster:
        return Client(
            LocalCluster(n_workers=args.local_cluster, threads_per_worker=1, processes=True)
        )
    if args.scheduler_file:
        path = Path(args.scheduler_file)
        if not path.is_file():
            raise ValueError(
                f"--scheduler-file {str(path)!r} does not exist: it is the file that "
                "`dask scheduler --scheduler-file FILE` writes"
            )
        try:
            return Client(scheduler_file=str(path), timeout=10)
        except (OSError, TimeoutError, ValueError, KeyError) as exc:
            raise ValueError(
                f"--scheduler-file {str(path)!r}: its scheduler is unreachable or the file is "
                f"not a scheduler file ({type(exc).__name__}: {exc})"
            ) from None
    try:
        return Client(args.scheduler, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"--scheduler {args.scheduler!r} is unreachable: {exc}") from None
