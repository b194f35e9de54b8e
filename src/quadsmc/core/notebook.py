"""How quadsmc's objects show themselves in Jupyter: a title and a two-column or wider
table, as Markdown (``_repr_markdown_``) and as HTML (``_repr_html_``), from one
description of the rows.

Examples
--------
>>> rows = [("status", "ok"), ("samples", "251")]
>>> print(markdown("Result `paper`", rows))
**Result `paper`**
<BLANKLINE>
| | |
|---|---|
| status | ok |
| samples | 251 |
>>> html("Result", rows, header=("field", "value")).count("<tr>")
3
"""

from __future__ import annotations

import html as _html
from collections.abc import Sequence


def _md_cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def markdown(
    title: str, rows: Sequence[Sequence[object]], header: Sequence[str] | None = None
) -> str:
    """``title`` in bold, then ``rows`` as a Markdown table (``header`` its first row;
    none: an empty one, as a key-value table has)."""
    width = len(header) if header else max((len(r) for r in rows), default=2)
    lines = [f"**{title}**", ""]
    if header:
        lines.append("| " + " | ".join(_md_cell(h) for h in header) + " |")
    else:
        lines.append("|" + "|".join(" " for _ in range(width)) + "|")
    lines.append("|" + "|".join("---" for _ in range(width)) + "|")
    lines += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def html(title: str, rows: Sequence[Sequence[object]], header: Sequence[str] | None = None) -> str:
    """``title`` in bold, then ``rows`` as an HTML table (every cell escaped)."""
    esc = _html.escape
    out = [f"<div><strong>{esc(str(title))}</strong>", "<table>"]
    if header:
        out.append("<tr>" + "".join(f"<th>{esc(str(h))}</th>" for h in header) + "</tr>")
    for r in rows:
        cells = [f"<th style='text-align:left'>{esc(str(r[0]))}</th>"]
        cells += [f"<td style='text-align:left'>{esc(str(c))}</td>" for c in r[1:]]
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table></div>")
    return "\n".join(out)
