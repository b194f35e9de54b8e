"""Markdown as the reports print it: a table cell, a table, and a number."""

from __future__ import annotations

import math
from collections.abc import Iterable


def md_cell(value: object) -> str:
    """One Markdown table cell: a ``|`` escaped (it would end the cell), no line break."""
    return str(value).replace("|", "\\|").replace("\n", " ")


def md_table(head: Iterable[object], rows: Iterable[Iterable[object]]) -> str:
    """A Markdown table of ``head`` (column titles) and ``rows`` (lists of cells, each as
    long as ``head``), every cell through `md_cell`.

    Examples
    --------
    >>> print(md_table(["a", "b"], [["1", "max|e|"]]))
    | a | b |
    |---|---|
    | 1 | max\\|e\\| |
    """
    head = list(head)
    lines = ["| " + " | ".join(md_cell(h) for h in head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        row = list(row)
        if len(row) != len(head):
            raise ValueError(f"table row has {len(row)} cells for {len(head)} columns: {row!r}")
        lines.append("| " + " | ".join(md_cell(c) for c in row) + " |")
    return "\n".join(lines)


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        a = abs(v)
        if a != 0 and (a < 1e-3 or a >= 1e5):
            return f"{v:.3e}"
        return f"{v:.4g}"
    return str(v)
