"""The provenance footer every figure carries: scenario, package version, git commit,
acceleration source of eq. (34) and run status."""

from __future__ import annotations

from typing import TYPE_CHECKING

from quadsmc.core.provenance import git_commit, package_version

if TYPE_CHECKING:
    from quadsmc.sim.result import Result


def _short_commit(commit) -> str:
    commit = str(commit or "unknown")
    if commit == "unknown":
        return commit
    sha, _, rest = commit.partition("-")
    return sha[:7] + (f"-{rest}" if rest else "")


def _prov_value(result, key, fallback):
    prov = getattr(result, "provenance", None) or {}
    value = prov.get(key)
    if value in (None, ""):
        try:
            value = fallback()
        except Exception:  # pragma: no cover - provenance never blocks a figure
            value = "unknown"
    return value


def _version(result=None) -> str:
    return str(_prov_value(result, "version", package_version))


def _commit(result=None) -> str:
    return _short_commit(_prov_value(result, "git_commit", git_commit))


def _scenario_name(result) -> str:
    scen = getattr(result, "scenario", None)
    name = getattr(scen, "name", None)
    if name is None:
        name = (getattr(result, "provenance", None) or {}).get("scenario", "?")
    return str(name)


def acceleration_source(result: Result | None) -> str:
    """The acceleration source of eq. (34) that produced ``result`` (``'n/a'`` for a
    controller without one)."""
    ctrl = getattr(getattr(result, "scenario", None), "controller", None)
    return str(getattr(ctrl, "acceleration_source", "n/a"))


def _status(result) -> str:
    return str(getattr(result, "status", "ok") or "ok")


def _footer(fig, result=None, *, scenario=None, source=None, extra=None):
    """Small provenance line at the bottom-left of ``fig``."""
    parts = [
        f"scenario: {scenario if scenario is not None else _scenario_name(result)}",
        f"quadsmc {_version(result)}",
        f"commit {_commit(result)}",
    ]
    src = (
        source
        if source is not None
        else (acceleration_source(result) if result is not None else None)
    )
    if src is not None:
        parts.append(f"acceleration source: {src}")
    if result is not None:
        parts.append(f"status: {_status(result)}")
    if extra:
        parts.append(str(extra))
    fig.text(
        0.005, 0.006, "  ·  ".join(parts), fontsize=6.5, color="#555555", ha="left", va="bottom"
    )
