"""``report.html``: the report as one self-contained, interactive page.

Every command that writes ``report.md`` writes ``report.html`` beside it: the same text, its
figures embedded as data URIs, and interactive Plotly plots (zoom, hover values, a legend
that toggles traces, buttons that show one channel or all) built by
`quadsmc.reports.interactive`. The Plotly library is inlined once, so the page opens offline
from any folder, with no server, and keeps working when it is mailed on its own: plotly.js's
*cartesian* bundle (1.5 MB, shipped in ``quadsmc/reports/assets``, MIT licence) where it
draws every trace and matches the installed plotly's plotly.js version, else the full one
(4.8 MB) that plotly ships; a page without plots has none.

>>> import tempfile, pathlib
>>> tmp = tempfile.TemporaryDirectory()
>>> path = write_html_report(pathlib.Path(tmp.name) / "report.html",
...                          "# Title\\n\\nSome *text*.", [], title="demo")
>>> html = path.read_text()
>>> "<em>text</em>" in html, "plotly.js" in html      # no plots: no plotting library
(True, False)
>>> tmp.cleanup()
"""

from __future__ import annotations

import base64
import html
import json
import mimetypes
import re
from pathlib import Path

__all__ = ["page", "plotly_js", "write_html_report"]

_IMG = re.compile(r'(<img\b[^>]*?\bsrc=")([^"]+)(")')
_LINK = re.compile(r'(<a\b[^>]*?\bhref=")([^"#:]+?)report\.md(")')

_STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0 auto;
       max-width: 1100px; padding: 1em 2em; color: #222; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; }
th { background: #f2f2f2; }
code { background: #f5f5f5; padding: 0 0.2em; }
pre { background: #f5f5f5; padding: 0.6em; overflow-x: auto; }
img { max-width: 100%; }
.plot { width: 100%; min-height: 420px; margin: 0.5em 0 1.5em 0; }
.hint { color: #555; font-size: 0.9em; }
details { margin: 1em 0; }
"""


_ASSETS = Path(__file__).parent / "assets"
#: The trace types plotly.js's cartesian bundle draws (its README).
CARTESIAN_TRACES = frozenset(
    "bar box contour heatmap histogram histogram2d histogram2dcontour image pie scatter "
    "scatterternary violin".split()
)
_VERSION = re.compile(r"plotly\.js \(cartesian - minified\) v(\S+)")


def plotly_js(figures=()) -> str:
    """The plotly.js source a page with ``figures`` inlines: the shipped cartesian bundle
    when it draws every trace and is the plotly.js version the installed plotly writes
    for, else plotly's full bundle; ``""`` for a page without plots.

    >>> import plotly.graph_objects as go
    >>> len(plotly_js([go.Figure(go.Scatter(y=[1, 2]))])) < 2_000_000
    True
    >>> plotly_js([])
    ''
    """
    from plotly.offline import get_plotlyjs, get_plotlyjs_version

    if not figures:
        return ""
    bundle = _ASSETS / "plotly-cartesian.min.js"
    types = {trace.type for fig in figures for trace in fig.data}
    if types <= CARTESIAN_TRACES and bundle.is_file():
        text = bundle.read_text(encoding="utf-8")
        found = _VERSION.search(text[:300])
        if found and found.group(1) == get_plotlyjs_version():
            return text
    return get_plotlyjs()


def _embed_images(body: str, base_dir: Path | None) -> str:
    """Inline each local image as a data URI, so the page needs no file beside it."""
    if base_dir is None:
        return body

    def repl(m):
        src = m.group(2)
        p = (base_dir / src) if not src.startswith("data:") else None
        if p is None or not p.is_file():
            return m.group(0)
        mime = mimetypes.guess_type(p.name)[0] or "application/octet-stream"
        data = base64.b64encode(p.read_bytes()).decode("ascii")
        return f"{m.group(1)}data:{mime};base64,{data}{m.group(3)}"

    return _IMG.sub(repl, body)


def page(
    markdown_text: str, figures=(), *, title: str, provenance: dict | None = None, base_dir=None
) -> str:
    """The HTML text of a self-contained report page.

    Parameters
    ----------
    markdown_text : str
        The report (Markdown with tables); local images are embedded.
    figures : sequence of (str, plotly.graph_objects.Figure)
        Interactive plots with their captions, shown before the text.
    title : str
        The page title.
    provenance : dict, optional
        What made the report (version, git commit, scenario, seed); shown and embedded as
        JSON in ``<script id="provenance">``.
    base_dir : path, optional
        Folder that relative image paths in ``markdown_text`` start from.

    Returns
    -------
    str

    Examples
    --------
    >>> text = page("| a | b |\\n|---|---|\\n| 1 | 2 |", title="t")
    >>> "<table>" in text
    True
    """
    import markdown
    import plotly.io as pio

    body = markdown.markdown(markdown_text, extensions=["tables", "fenced_code"])
    body = _embed_images(body, Path(base_dir) if base_dir is not None else None)
    # Sibling reports (the realistic counterpart) have their own report.html.
    body = _LINK.sub(r"\1\2report.html\3", body)
    plots = []
    for i, (caption, fig) in enumerate(figures):
        div = pio.to_html(
            fig,
            full_html=False,
            include_plotlyjs=False,
            div_id=f"plot-{i}",
            config={"displaylogo": False, "responsive": True},
        )
        plots.append(f'<h3>{html.escape(caption)}</h3>\n<div class="plot">{div}</div>')
    prov = json.dumps(provenance or {}, indent=1, default=str)
    prov_json = prov.replace("</", "<\\/")  # a "</script>" inside a value must not end the tag
    interactive = ""
    if plots:
        interactive = (
            '<h2>Interactive plots</h2>\n<p class="hint">Drag to zoom, double-click to '
            "reset, hover for values; click a legend entry to hide or show that trace; the "
            "buttons above a plot show one channel or all.</p>\n" + "\n".join(plots)
        )
    js = plotly_js([fig for _, fig in figures])
    script = f"<script>{js}</script>" if js else ""
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{html.escape(title)}</title>
<style>{_STYLE}</style>
{script}
</head>
<body>
{body}
{interactive}
<details><summary>Provenance</summary><pre>{html.escape(prov)}</pre></details>
<script type="application/json" id="provenance">{prov_json}</script>
</body>
</html>
"""


def write_html_report(
    path, markdown_text: str, figures=(), *, title: str, provenance: dict | None = None
):
    """Write `page` to ``path`` atomically; images resolve from ``path``'s folder.

    Parameters
    ----------
    path : path
        Where ``report.html`` goes.
    markdown_text : str
        The report text.
    figures : sequence of (str, plotly.graph_objects.Figure)
        Captioned interactive plots.
    title : str
        The page title.
    provenance : dict, optional
        What made the report.

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import numpy as np
    >>> from quadsmc.reports.html import write_html_report
    >>> from quadsmc.reports.interactive import channel_figure
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> fig = channel_figure("roll", {"roll": [("actual", t, 0.1 * t, {})]}, {"roll": "rad"})
    >>> with tempfile.TemporaryDirectory() as d:
    ...     path = write_html_report(pathlib.Path(d) / "report.html", "# Run\\n\\nAll *ok*.",
    ...                              [("roll tracking", fig)], title="demo",
    ...                              provenance={"scenario": "paper"})
    ...     html = path.read_text()
    >>> path.name, "<h3>roll tracking</h3>" in html, '"scenario": "paper"' in html
    ('report.html', True, True)
    """
    from quadsmc.sim.result import atomic_write_text

    path = Path(path)
    atomic_write_text(
        path, page(markdown_text, figures, title=title, provenance=provenance, base_dir=path.parent)
    )
    return path
