"""What made an output: package version, git commit, library versions, scenario and seed."""

from __future__ import annotations

import datetime as _dt
import platform
import subprocess
import sys
from functools import lru_cache
from pathlib import Path


@lru_cache(maxsize=1)
def package_version() -> str:
    try:
        from importlib.metadata import version

        return version("quadsmc")
    except Exception:  # pragma: no cover - running from a source tree without install
        return "0+unknown"


@lru_cache(maxsize=1)
def git_commit() -> str:
    """Commit of the source tree the package was imported from, with ``-dirty`` if the tree
    has uncommitted changes; ``unknown`` outside a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout
        return sha + ("-dirty" if dirty.strip() else "")
    except Exception:
        return "unknown"


def provenance(scenario=None) -> dict:
    import numba
    import numpy
    import scipy

    out = {
        "package": "quadsmc",
        "version": package_version(),
        "git_commit": git_commit(),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "python": sys.version.split()[0],
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
        "platform": platform.platform(),
    }
    if scenario is not None:
        out |= {"scenario": scenario.name, "seed": scenario.seed}
    return out
