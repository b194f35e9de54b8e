"""Former module names kept working after a split, patching included.

A module split into a package keeps its names (``quadsmc.studies.montecarlo.samples`` is
`quadsmc.studies.montecarlo.sampling.samples`), but a re-exported name is a second
binding: ``monkeypatch.setattr(montecarlo, "samples", draw)`` would rebind the package's
copy only, and the code, which reads its own module's, would never see it. `forward`
makes the package pass such an assignment on to the name's home module as well, for the
names a test or script of the former module patches (its seams); the code reads each seam
from its home module, as an attribute of that module or a global of it.

`alias` makes a module stand for another whole: ``quadsmc.studies.mc_fast`` reads and sets
every name of `quadsmc.studies.montecarlo.fast` (the module's own dunders excepted).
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


class _Alias(ModuleType):
    """A module whose names are those of its target (`alias`)."""

    _target: ModuleType

    def __getattr__(self, name: str) -> object:
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.__dict__["_target"], name)

    def __setattr__(self, name: str, value: object) -> None:
        if name.startswith("__"):  # the import system's __spec__ and the like stay its own
            super().__setattr__(name, value)
        else:
            setattr(self.__dict__["_target"], name, value)

    def __delattr__(self, name: str) -> None:
        if name.startswith("__"):
            super().__delattr__(name)
        else:
            delattr(self.__dict__["_target"], name)

    def __dir__(self) -> list[str]:
        return sorted(set(dir(self.__dict__["_target"])) | set(self.__dict__))


def alias(name: str, target: ModuleType) -> None:
    """Make the module ``name`` read, set and delete every name of ``target`` instead of
    its own (dunder names excepted): ``alias.X is target.X``, and patching ``alias.X``
    patches ``target.X``.

    Parameters
    ----------
    name : str
        The name of an imported module (its ``__name__``) holding no names of its own.
    target : module
        The module it stands for.
    """
    module = sys.modules[name]
    module.__dict__["_target"] = target
    module.__class__ = _Alias
