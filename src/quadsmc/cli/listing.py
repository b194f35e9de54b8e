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


def _columns(rows: list[tuple[str, str]]) -> list[str]:
    """``(name, text)`` rows as lines whose texts start in one column: the longest name
    plus two spaces.

    Examples
    --------
    >>> _columns([("paper", "Section 5"), ("model_error_minus30", "-30 %")])
    ['paper                Section 5', 'model_error_minus30  -30 %']
    """
    width = max((len(name) for name, _ in rows), default=0) + 2
    return [f"{name:<{width}}{text}".rstrip() for name, text in rows]


def _scenarios(args: argparse.Namespace) -> int:
    """``quadsmc scenarios``: the built-in scenarios, one a line, descriptions aligned."""
    for line in _columns(list(sc.builtin_scenarios().items())):
        print(line)
    return 0


def _show(args: argparse.Namespace) -> int:
    """``quadsmc show``: a scenario's full configuration as TOML, with the scenario file's
    comments (`quadsmc.scenario.commented.commented_toml`)."""
    from quadsmc.scenario.commented import commented_toml

    scenario = sc.load_scenario(args.scenario, args.set)
    print(f"# {sc.describe_mismatch(scenario)}")
    print(commented_toml(args.scenario, args.set), end="")
    return 0


def _controllers(args: argparse.Namespace) -> int:
    """``quadsmc controllers``: every comparison entry and where its gains come from."""
    from quadsmc.studies.comparison import ABLATIONS, controller_names, shipped_gains

    rows = []
    for name in controller_names():
        if name in ABLATIONS:
            what = ABLATIONS[name][1]
        else:
            what = CONTROLLERS[name].title + (
                "  [tuned gains shipped]" if shipped_gains(name) else ""
            )
        rows.append((name, what))
    for line in _columns(rows):
        print(line)
    return 0


def _metrics(args: argparse.Namespace) -> int:
    """``quadsmc metrics``: a saved run's metrics as JSON."""
    window = _window(args.window)
    result = Result.load(args.dir)
    print(json.dumps(jsonable(channel_metrics(result, window)), indent=2))
    return 0
