"""Patching a package's re-exported name patches it where the code reads it.

A module split into a package keeps its names (``quadsmc.studies.montecarlo.samples`` is
`quadsmc.studies.montecarlo.sampling.samples`), but a re-exported name is a second
binding: ``monkeypatch.setattr(montecarlo, "samples", draw)`` would rebind the package's
copy only, and the code, which reads its own module's, would never see it. `forward`
makes the package pass such an assignment on to the name's home module as well, for the
names a test or script of the former module patches (its seams); the code reads each seam
from its home module, as an attribute of that module or a global of it.
"""

from __future__ import annotations

import sys
from types import ModuleType


class _Forwarding(ModuleType):
    """A package whose seams are set in their home module too (`forward`)."""

    _seams: dict[str, ModuleType]

    def __setattr__(self, name: str, value: object) -> None:
        home = self.__dict__.get("_seams", {}).get(name)
        if home is not None:
            setattr(home, name, value)
        super().__setattr__(name, value)


def forward(package: str, seams: dict[str, ModuleType]) -> None:
    """Make the module ``package`` set each name of ``seams`` in its home module as well.

    Parameters
    ----------
    package : str
        The name of an imported module (its ``__name__``).
    seams : dict
        Name -> the module that defines it and whose binding the code reads.
    """
    module = sys.modules[package]
    module.__class__ = _Forwarding
    module.__dict__["_seams"] = dict(seams)
