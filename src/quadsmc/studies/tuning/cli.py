"""The ``quadsmc tune`` subcommand: its arguments (`add_parser`) and its run (`run_cli`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

from quadsmc.core.schema import ConfigError
from quadsmc.studies.tuning.cost import CHATTERING_WEIGHT, ENERGY_WEIGHT
from quadsmc.studies.tuning.scenario import prepare_scenario
from quadsmc.studies.tuning.storage import default_storage
from quadsmc.studies.tuning.study import tune


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``tune`` subcommand to the ``quadsmc`` command line's subparsers."""
    p = subparsers.add_parser(
        "tune",
        help="tune a controller's gains (Optuna TPE); write a gains file",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Search CONTROLLER's gains on a tuning scenario with Optuna's TPE "
        "sampler and write the best as a gains file (TOML with a [controller] "
        "table and [tuning] metadata).\n\n"
        "cost = 1/4 sum over roll, pitch, yaw, altitude of ITAE/ITAE0 + w_e "
        "energy/energy0 + w_c TV(u)/TV0(u),\nwhere 0 means the baseline gains "
        "(the scenario's own controller table when it is of kind CONTROLLER, "
        "else CONTROLLER's defaults) on the same scenario, so the baseline "
        "scores 1 + w_e + w_c; a diverged run costs 1e6-2e6. The baseline is "
        "trial 0.\n\n"
        "The study is kept in SQLite beside the gains file: rerunning the same "
        "command resumes it (--budget is the total; interrupted trials are "
        "evaluated again).",
        epilog="example: quadsmc tune pid --scenario tuning --budget 200 --out pid.toml\n"
        "then in Python: scenario.with_controller(quadsmc.studies.tuning.load_gains("
        "'pid.toml'))",
    )
    p.add_argument(
        "controller",
        metavar="CONTROLLER",
        help="registered controller name (e.g. pid, asotbsmc; an unknown name lists them)",
    )
    p.add_argument(
        "--scenario",
        default="tuning",
        metavar="S",
        help="tuning scenario: built-in name or TOML path (default: tuning, "
        "which differs from the paper scenario the gains are evaluated on)",
    )
    p.add_argument(
        "--budget",
        type=int,
        required=True,
        metavar="N",
        help="total number of complete trials of the study (a resumed study "
        "runs only the missing ones)",
    )
    p.add_argument(
        "--out",
        metavar="FILE.toml",
        help="gains file to write (default: tuned-CONTROLLER-SCENARIO.toml)",
    )
    p.add_argument(
        "--storage",
        metavar="URL",
        help="Optuna storage URL (default: sqlite:///FILE.db beside --out, "
        "FILE being --out without .toml)",
    )
    p.add_argument(
        "--study-name",
        metavar="NAME",
        help="study name in the storage (default: CONTROLLER-SCENARIO-seedK)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="K",
        help="TPE sampler seed (default 0); a fresh study with the same seed, "
        "budget and batch finds the same gains",
    )
    p.add_argument(
        "--batch",
        type=int,
        default=8,
        metavar="B",
        help="trials simulated per compiled batch call (default 8)",
    )
    p.add_argument(
        "--fields",
        metavar="a,b",
        help="tune only these controller fields, comma-separated (default: "
        "every tunable gain; an unknown name lists them)",
    )
    p.add_argument(
        "--energy-weight",
        type=float,
        default=ENERGY_WEIGHT,
        metavar="W",
        help=f"w_e, weight of the control-energy term (default {ENERGY_WEIGHT})",
    )
    p.add_argument(
        "--chattering-weight",
        type=float,
        default=CHATTERING_WEIGHT,
        metavar="W",
        help=f"w_c, weight of the control total-variation term (default {CHATTERING_WEIGHT})",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a field of the tuning scenario, e.g. --set "
        "solver.t_final=10, or the baseline: --set controller."
        "integral=[8,8,8,8] (repeatable)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="say nothing but errors (no progress bar, no summary lines)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the outcome (best cost, trials, gains file) as one JSON object on stdout",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite --out even when it holds gains of another study",
    )
    return p


def run_cli(args: argparse.Namespace) -> int:
    """Run ``quadsmc tune`` from parsed arguments; returns the exit status (0)."""
    fields = None
    if args.fields is not None:
        fields = [f.strip() for f in args.fields.split(",") if f.strip()]
        if not fields:
            raise ConfigError(f"--fields {args.fields!r} names no field")
    scenario = prepare_scenario(args.scenario, args.controller, args.set)
    out = Path(args.out or f"tuned-{args.controller}-{scenario.name}.toml")
    if args.out is not None and not args.out.strip():
        raise ConfigError("--out '' is empty: give the gains FILE.toml to write")
    if out.is_dir():
        raise ConfigError(f"--out {str(out)!r} is a directory; give a FILE.toml")
    if args.budget < 1:
        raise ConfigError(f"--budget = {args.budget} must be at least 1")
    storage = args.storage or default_storage(out)
    study_name = args.study_name or f"{args.controller}-{scenario.name}-seed{args.seed}"
    if out.exists() and not args.force:
        _check_own_gains(out, study_name, storage)
    result = tune(
        args.controller,
        scenario,
        args.budget,
        storage=storage,
        study_name=study_name,
        seed=args.seed,
        batch=args.batch,
        fields=fields,
        progress=not (args.no_progress or args.quiet),
        energy_weight=args.energy_weight,
        chattering_weight=args.chattering_weight,
    )
    if result.n_complete > args.budget and result.n_new == 0 and not args.quiet:
        print(
            f"quadsmc: note: the study already has {result.n_complete} complete trials, more "
            f"than --budget {args.budget}: no new trial; the gains are its best",
            file=sys.stderr,
        )
    result.write(out)
    summary = {
        "command": "tune",
        "controller": args.controller,
        "scenario": scenario.name,
        "best_cost": result.best_cost,
        "baseline_cost": result.baseline_cost,
        "best_trial": result.best_trial,
        "trials_complete": result.n_complete,
        "trials_new": result.n_new,
        "trials_diverged": result.n_diverged,
        "gains": str(out),
        "study": result.study_name,
        "storage": storage,
    }
    if args.json:
        import json

        print(json.dumps(summary, default=str), flush=True)
    elif not args.quiet:
        print(
            f"{args.controller} on {scenario.name!r}: best cost {result.best_cost:.6g} (baseline "
            f"{result.baseline_cost:.6g}), trial {result.best_trial}; {result.n_complete} "
            f"complete trials ({result.n_new} new, {result.n_diverged} diverged)"
        )
        print(f"wrote {out} (study {result.study_name!r} in {storage})")
    return 0


def _check_own_gains(out: Path, study_name: str, storage: str) -> None:
    """A gains file may be written over only by the study that wrote it (a resumed or
    longer study rewrites its own file); anything else needs --force."""
    try:
        meta = tomllib.loads(out.read_text(encoding="utf-8")).get("tuning", {})
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        meta = {}
    if meta.get("study_name") == study_name and meta.get("storage") in (storage, None):
        return
    raise ConfigError(
        f"--out {str(out)!r} exists and holds gains of another study "
        f"({meta.get('study_name', 'not a quadsmc gains file')!r}): give another --out, or "
        "--force to overwrite it"
    )
