"""Packed records declared once: the ordered fields of a float vector, with their widths,
from which the offsets, the packing and the labels follow.

The compiled code reads a field at ``p[OFFSETS.name]``: ``OFFSETS`` is a module-level
NamedTuple of ints, which numba folds to constants exactly as it folds an integer global,
so a layout costs nothing in the hot loop.

Examples
--------
>>> from quadsmc.core.layout import Layout
>>> rec = Layout("Demo", (("mass", 1), ("drag", 3), ("seed", 1)), start=2, module=__name__)
>>> rec.offsets.mass, rec.offsets.drag, rec.offsets.seed, rec.end
(2, 3, 6, 7)
>>> rec.pack(mass=0.65, drag=(0.1, 0.1, 0.2), seed=7).tolist()
[0.65, 0.1, 0.1, 0.2, 7.0]
>>> rec.labels()
['mass', 'drag_0', 'drag_1', 'drag_2', 'seed']
>>> rec.pack(mass=1.0, drag=(0.1, 0.1), seed=1)
Traceback (most recent call last):
...
ValueError: Demo.drag takes 3 values, got 2
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np


class Layout:
    """An ordered record of named float fields packed into one vector.

    Parameters
    ----------
    name : str
        The record's name (its offsets' type is ``<name>Offsets``).
    fields : tuple of (str, int)
        Field names and widths (floats), in packing order.
    start : int
        Offset of the first field in the vector the record sits in.
    module : str
        The module that declares it (so its offsets' type pickles by reference).
    """

    def __init__(self, name: str, fields: tuple, start: int = 0, module: str = __name__):
        self.name = name
        self.fields = tuple((str(f), int(w)) for f, w in fields)
        self.start = start
        offsets, o = [], start
        for _, width in self.fields:
            offsets.append(o)
            o += width
        self.end = o
        self.size = o - start
        # Any: the fields are known at run time only (numba reads them as constants)
        ntype: Any = namedtuple(f"{name}Offsets", [f for f, _ in self.fields], module=module)  # type: ignore[misc]
        self.offsets_type = ntype
        self.offsets: Any = ntype(*offsets)

    def pack(self, **values) -> np.ndarray:
        """The record's ``size`` floats from one value (or sequence of ``width`` values)
        per field; every field must be given, and no other."""
        names = [f for f, _ in self.fields]
        unknown = sorted(set(values) - set(names))
        missing = [f for f in names if f not in values]
        if unknown or missing:
            raise TypeError(f"{self.name}.pack: unknown {unknown}, missing {missing}")
        out = np.empty(self.size)
        for (field, width), off in zip(self.fields, self.offsets):
            v = np.asarray(values[field], dtype=float).ravel()
            if v.size != width:
                raise ValueError(f"{self.name}.{field} takes {width} values, got {v.size}")
            out[off - self.start : off - self.start + width] = v
        return out

    def labels(self) -> list[str]:
        """One name per float: the field's, or ``<field>_<i>`` for a wider field."""
        return [f if w == 1 else f"{f}_{i}" for f, w in self.fields for i in range(w)]
