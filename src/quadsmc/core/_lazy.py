"""Module ``__getattr__`` for a package that stands for one of its modules.

Four former modules became packages of the same name (`quadsmc.scenario`,
`quadsmc.metrics`, `quadsmc.interop`, `quadsmc.vehicle`); their names still reach the main
module's contents, imported when first asked for, so that importing the package costs
nothing and imports no cycle.
"""

from __future__ import annotations

import importlib


def forwarding(package: str, module: str):
    """A module ``__getattr__`` for ``package`` that looks names up in ``module``."""

    def __getattr__(name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        target = importlib.import_module(module)
        try:
            return getattr(target, name)
        except AttributeError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None

    return __getattr__
