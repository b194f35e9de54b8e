"""The module names of quadsmc 0.x before the layout by role, kept working.

``import quadsmc.kernel`` (or ``from quadsmc import kernel``) gives the very module now
named `quadsmc.sim.scalar`: the same object, so attributes set on one are seen through the
other. `MOVED` maps every former name to its module; the four former modules that became
packages of the same name (`quadsmc.scenario`, `quadsmc.metrics`, `quadsmc.interop`,
`quadsmc.vehicle`) reach their main module's names themselves. New code imports the new
names; the old ones stay for scripts and notebooks written against 0.x.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys

#: Former module name -> its module now.
MOVED = {
    "quadsmc._jit": "quadsmc.core.jit",
    "quadsmc._schema": "quadsmc.core.schema",
    "quadsmc._vmath": "quadsmc.core.vmath",
    "quadsmc.actuators": "quadsmc.vehicle.actuators",
    "quadsmc.animate": "quadsmc.reports.animate",
    "quadsmc.claims": "quadsmc.studies.claims",
    "quadsmc.compare_figures": "quadsmc.reports.compare_figures",
    "quadsmc.compare_report": "quadsmc.reports.compare_report",
    "quadsmc.comparison": "quadsmc.studies.comparison",
    "quadsmc.disturbances": "quadsmc.inputs.disturbances",
    "quadsmc.engine": "quadsmc.sim.engine",
    "quadsmc.errata": "quadsmc.scenario.errata",
    "quadsmc.errata_report": "quadsmc.reports.errata",
    "quadsmc.fastmetrics": "quadsmc.metrics.compiled",
    "quadsmc.figures": "quadsmc.reports.figures",
    "quadsmc.html_report": "quadsmc.reports.html",
    "quadsmc.interactive": "quadsmc.reports.interactive",
    "quadsmc.kernel": "quadsmc.sim.scalar",
    "quadsmc.lanes": "quadsmc.sim.lanes",
    "quadsmc.mcfast": "quadsmc.studies.mc_fast",
    "quadsmc.montecarlo": "quadsmc.studies.montecarlo",
    "quadsmc.params": "quadsmc.vehicle.params",
    "quadsmc.plant": "quadsmc.vehicle.paper_model",
    "quadsmc.position": "quadsmc.controllers.position",
    "quadsmc.provenance": "quadsmc.core.provenance",
    "quadsmc.references": "quadsmc.inputs.references",
    "quadsmc.report": "quadsmc.reports.run_report",
    "quadsmc.results": "quadsmc.sim.result",
    "quadsmc.rigid_body": "quadsmc.vehicle.rigid_body",
    "quadsmc.rotorpy_adapter": "quadsmc.interop.rotorpy_adapter",
    "quadsmc.rotorpy_frames": "quadsmc.interop.rotorpy_frames",
    "quadsmc.runner": "quadsmc.reports.run",
    "quadsmc.scenarios": "quadsmc.scenario.builtin",
    "quadsmc.sensors": "quadsmc.vehicle.sensors",
    "quadsmc.tuning": "quadsmc.studies.tuning",
    "quadsmc.wind": "quadsmc.vehicle.wind",
}


class _Alias(importlib.abc.Loader):
    """Loads a former name as the module it now is (no second copy is executed)."""

    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec):
        module = importlib.import_module(self.target)
        self._spec = module.__spec__
        return module

    def exec_module(self, module):
        # the import system set __spec__ to the alias's spec; the module keeps its own
        module.__spec__ = self._spec


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path=None, target=None):
        if fullname in MOVED:
            return importlib.util.spec_from_loader(fullname, _Alias(MOVED[fullname]))
        return None


def install() -> None:
    """Put the finder first on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())


def old_name(name: str):
    """The module of former top-level name ``name`` (``quadsmc.<name>``), for the
    package's ``__getattr__``; None when ``name`` is not one."""
    full = f"quadsmc.{name}"
    if full in MOVED:
        return importlib.import_module(full)
    return None
