"""Markdown as the reports print it: a table cell, a table, and a number.

`md_table` is the one writer of the reports' Markdown tables (run, comparison, Monte
Carlo, errata): every table of every report goes through it, so each renders alike in
Python-Markdown (``report.html``), GitHub and any CommonMark renderer with the GFM table
extension.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable

#: A code span (backticks around text with no backtick in it).
_CODE_SPAN = re.compile(r"(`+)([^`]+?)\1")


def md_cell(value: object) -> str:
    """One Markdown table cell of ``value``.

    A ``|`` would end the cell: it is written ``\\|``. A line break would end the row: each
    becomes a space. A code span holding a ``|`` loses its backticks (GFM reads ``\\|``
    inside one as ``|``, Python-Markdown shows the backslash), so the cell reads the same
    in both. Leading and trailing blanks go.

    Examples
    --------
    >>> print(md_cell("max|e_z|"))
    max\\|e_z\\|
    >>> print(md_cell("two\\nlines"), md_cell("`a|b` and `c`"), sep=" / ")
    two lines / a\\|b and `c`
    """
    text = " ".join(str(value).splitlines())
    text = _CODE_SPAN.sub(lambda m: m.group(2) if "|" in m.group(2) else m.group(0), text)
    return text.replace("|", "\\|").strip()


def md_table(head: Iterable[object], rows: Iterable[Iterable[object]]) -> str:
    """A Markdown table: a header row, its separator and a row per item of ``rows``.

    Parameters
    ----------
    head : iterable
        The column titles (at least one), each written by `md_cell`.
    rows : iterable of iterables
        The rows, each with exactly as many cells as ``head``; each cell written by
        `md_cell`.

    Returns
    -------
    str
        The table's lines joined by newlines (no trailing newline): every line, the
        separator included, has one cell per column.

    Raises
    ------
    ValueError
        No column, or a row whose number of cells differs from the header's: a ragged row
        would shift or drop cells in every renderer.

    Examples
    --------
    >>> print(md_table(["a", "b"], [["1", "max|e|"], [2.5, "line\\nbreak"]]))
    | a | b |
    |---|---|
    | 1 | max\\|e\\| |
    | 2.5 | line break |
    >>> md_table(["a", "b"], [["1"]])
    Traceback (most recent call last):
    ...
    ValueError: Markdown table row 1 has 1 cell for the 2 columns ['a', 'b']: ['1']
    """
    titles = [md_cell(h) for h in head]
    if not titles:
        raise ValueError("a Markdown table needs at least one column")
    lines = ["| " + " | ".join(titles) + " |", "|" + "---|" * len(titles)]
    for i, row in enumerate(rows, start=1):
        cells = list(row)
        if len(cells) != len(titles):
            raise ValueError(
                f"Markdown table row {i} has {len(cells)} cell{'s' * (len(cells) != 1)} "
                f"for the {len(titles)} columns {titles!r}: {cells!r}"
            )
        lines.append("| " + " | ".join(md_cell(c) for c in cells) + " |")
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
