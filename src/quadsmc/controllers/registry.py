"""The controllers quadsmc knows: one line each in `LAWS`.

A *law* is a module that defines, for the compiled kernel, ``output(t, y, ref, trig, cp, u,
hold, sbuf)`` and ``derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)`` (the
signatures of `quadsmc.controllers._dispatch`), ``N_CSTATE`` and ``N_DIAG`` (its state and
diagnostics sizes), and ``CONTROLLER_CLASSES``: the frozen dataclasses a scenario names in
``controller.kind`` (their ``name``), which share the law's compiled code. Everything else
comes from this list: each law's kernel id (its position here, set on its classes as
``kernel_id``), the compiled dispatch, `CONTROLLERS` and so ``quadsmc.CONTROLLERS``, the
names `quadsmc compare` runs and the scenario validation of ``controller.kind``.

docs/architecture.md ("How to add a controller") walks through a new law.

Examples
--------
>>> from quadsmc.controllers.registry import CONTROLLERS, LAWS
>>> LAWS[0], CONTROLLERS["asotbsmc"].kernel_id, CONTROLLERS["smc_boundary_layer"].kernel_id
('quadsmc.controllers.asotbsmc', 0, 3)
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

#: The laws, in kernel-id order (a law's id is its position: append, never reorder).
LAWS = (
    "quadsmc.controllers.asotbsmc",
    "quadsmc.controllers.pid",
    "quadsmc.controllers.backstepping",
    "quadsmc.controllers.smc",
    "quadsmc.controllers.supertwisting",
    "quadsmc.controllers.adaptive_smc",
)

#: What a law module must define.
LAW_NAMES = ("output", "derivative", "N_CSTATE", "N_DIAG", "CONTROLLER_CLASSES")


def law_modules() -> tuple[ModuleType, ...]:
    """The modules of `LAWS`, imported, each checked to define `LAW_NAMES`.

    Examples
    --------
    >>> [m.__name__.rsplit(".", 1)[1] for m in law_modules()][:2]
    ['asotbsmc', 'pid']
    """
    mods = tuple(importlib.import_module(name) for name in LAWS)
    for m in mods:
        missing = [n for n in LAW_NAMES if not hasattr(m, n)]
        if missing:
            raise TypeError(f"controller law {m.__name__} lacks {', '.join(missing)}")
    return mods


def _classes() -> dict[str, Any]:
    out: dict[str, Any] = {}
    for kernel_id, m in enumerate(law_modules()):
        for cls in m.CONTROLLER_CLASSES:
            if cls.name in out:
                raise TypeError(f"controller kind {cls.name!r} is registered twice")
            cls.kernel_id = kernel_id
            out[cls.name] = cls
    return out


#: Scenario ``controller.kind`` -> controller class, in `LAWS` order.
CONTROLLERS: dict[str, Any] = _classes()
