"""Where the examples write their figures, and how (shared by every example)."""

from __future__ import annotations

import argparse
from pathlib import Path

#: The docs show the figures from here (``make docs`` runs every example first).
DEFAULT_OUT = Path(__file__).resolve().parent.parent / "docs" / "generated"
#: Bulky intermediate data (a Monte Carlo store) goes here, not into the docs.
WORK = Path(__file__).resolve().parent.parent / "out" / "examples"


def out_dir(description: str) -> Path:
    """Parse ``--out DIR`` (default ``docs/generated``) and create the folder."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT,
        help="folder for the figure (default: docs/generated)",
    )
    out = parser.parse_args().out
    out.mkdir(parents=True, exist_ok=True)
    return out
