"""Writing figures: one atomically in PNG, SVG or PDF with its provenance, or every
figure of `PAPER_FIGURES` for a result."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Collection, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from quadsmc.reports.figures.registry import PAPER_FIGURES
from quadsmc.sim.result import Result, atomic_write

if TYPE_CHECKING:
    from matplotlib.figure import Figure

_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


def save_figure(
    fig: Figure, path: str | os.PathLike, *, dpi: float = 150, provenance: dict | None = None
) -> Path:
    """Write ``fig`` atomically to ``path`` (a temporary file in the same directory, then
    ``os.replace``). The format follows the suffix: ``.png`` (default; ``dpi`` dots per
    inch, 150 unless given), ``.svg`` or ``.pdf``. ``provenance`` (a dict: scenario, seed,
    version, commit, ...) is embedded in a PNG's text chunks, so the file alone says what
    made it. Returns the path written."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in _FORMATS:
        raise ValueError(
            f"save_figure: unsupported file type {path.suffix!r} for {path}; "
            f"use one of {', '.join(_FORMATS)}"
        )
    fmt = _FORMATS[suffix]
    kw: dict[str, Any] = {"format": fmt, "dpi": dpi, "facecolor": "white"}
    if fmt == "svg":
        kw["metadata"] = {"Date": None}  # reproducible bytes
    elif fmt == "pdf":
        kw["metadata"] = {"CreationDate": None}
    elif provenance:
        kw["metadata"] = {
            "Software": f"quadsmc {provenance.get('version', '')}".strip(),
            "Description": json.dumps(provenance, default=str, sort_keys=True),
        }
    atomic_write(path, lambda tmp: fig.savefig(tmp, **kw))
    return path


def _figure_provenance(result) -> dict:
    prov = dict(getattr(result, "provenance", {}) or {})
    keep = ("scenario", "seed", "version", "git_commit", "created_utc", "method", "dt", "status")
    out = {k: prov[k] for k in keep if k in prov}
    scen = getattr(result, "scenario", None)
    if scen is not None and hasattr(scen, "to_dict"):
        out["parameters"] = scen.to_dict()
    return out


def save_paper_figures(
    result: Result,
    out_dir: str | os.PathLike,
    *,
    formats: Sequence[str] = ("png",),
    keys: Collection[str] | None = None,
    on_saved: Callable[[str], object] | None = None,
) -> list[Path]:
    """Build every figure of `PAPER_FIGURES` (or those in ``keys``) for ``result``
    and save each as ``out_dir/<stem>.<format>``; returns the paths written.
    ``on_saved(stem)`` is called after each figure (a progress bar's step)."""
    out = Path(out_dir)
    written = []
    for key, (fn, stem, _caption) in PAPER_FIGURES.items():
        if keys is not None and key not in keys:
            continue
        fig = fn(result)
        for fmt in formats:
            written.append(
                save_figure(
                    fig, out / f"{stem}.{fmt.lstrip('.')}", provenance=_figure_provenance(result)
                )
            )
        if on_saved is not None:
            on_saved(stem)
    return written
