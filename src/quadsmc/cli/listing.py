"""The commands that look things up and print them: ``scenarios``, ``show``,
``controllers`` and ``metrics``."""

from __future__ import annotations

import argparse
import json

from quadsmc.cli.common import _window
from quadsmc.controllers import CONTROLLERS
from quadsmc.metrics.formulas import channel_metrics, jsonable
from quadsmc.scenario import model as sc
from quadsmc.sim.result import Result

# The reports and studies are imported in the commands that use them (matplotlib, plotly,
# pandas, pyarrow, dask): ``quadsmc --version`` and a mistyped option answer at once.


def _scenarios(args: argparse.Namespace) -> int:
    """``quadsmc scenarios``: the built-in scenarios, one a line."""
    for name, desc in sc.builtin_scenarios().items():
        print(f"{name:16s} {desc}")
    return 0


def _show(args: argparse.Namespace) -> int:
    """``quadsmc show``: a scenario's full configuration as TOML."""
    scenario = sc.load_scenario(args.scenario, args.set)
    print(f"# {sc.describe_mismatch(scenario)}")
    print(scenario.to_toml(), end="")
    return 0


def _controllers(args: argparse.Namespace) -> int:
    """``quadsmc controllers``: every comparison entry and where its gains come from."""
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


def _metrics(args: argparse.Namespace) -> int:
    """``quadsmc metrics``: a saved run's metrics as JSON."""
    window = _window(args.window)
    result = Result.load(args.dir)
    print(json.dumps(jsonable(channel_metrics(result, window)), indent=2))
    return 0
