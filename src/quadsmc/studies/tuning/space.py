"""The search space of a controller's gains: `Dimension` per searched number, declared by
the class (``tuning_space``) or derived from its ``specs`` (every reachable gain searched
log-uniformly within a decade of its default; the package docstring has the rules).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np

from quadsmc.controllers import CONTROLLERS
from quadsmc.controllers.base import Controller
from quadsmc.core.schema import ConfigError, Spec, check
from quadsmc.vehicle.paper_model import CHANNELS
from quadsmc.vehicle.params import PlantParams

#: Margin that keeps a sampled value off an open bound, as a fraction of the range.
OPEN_MARGIN = 1e-6
_SCALES = ("log", "linear")


@dataclass(frozen=True)
class Dimension:
    """One searched number: entry ``index`` (0 roll, 1 pitch, 2 yaw, 3 altitude) of the
    controller field ``field``, in [low, high] (the field's unit), log-uniform if ``log``."""

    field: str
    index: int
    low: float
    high: float
    log: bool


def _controller_class(name: str) -> type[Controller]:
    """The registered controller class ``name`` (a clear error listing them otherwise)."""
    if name not in CONTROLLERS:
        raise ConfigError(
            f"unknown controller {name!r}: registered controllers are "
            f"{', '.join(sorted(CONTROLLERS))}"
        )
    return CONTROLLERS[name]


def _is_gain(spec: Spec) -> bool:
    return spec.kind == "vec4" and spec.low is not None and spec.low >= 0


def _inside(spec: Spec, lo: float, hi: float) -> tuple | None:
    """[lo, hi] clipped to the spec's bounds, open bounds kept out by OPEN_MARGIN."""
    if spec.low is not None:
        lo = max(lo, spec.low)
    if spec.high is not None:
        hi = min(hi, spec.high)
    if hi <= lo:
        return None
    margin = OPEN_MARGIN * (hi - lo)
    if spec.low is not None and spec.low_open and lo <= spec.low:
        lo = spec.low + margin
    if spec.high is not None and spec.high_open and hi >= spec.high:
        hi = spec.high - margin
    return lo, hi


def _reaches_simulation(ccls, fname: str, probe: tuple) -> bool:
    """Whether changing ``fname`` changes the packed kernel parameters or the initial
    controller state: a field that changes neither cannot change a run's cost."""
    model = PlantParams()
    x0, ref0 = np.zeros(12), np.zeros(24)
    try:
        a, b = ccls(), replace(ccls(), **{fname: probe})
        return not (
            np.array_equal(a.pack(model), b.pack(model))
            and np.array_equal(a.initial_state(x0, ref0, model), b.initial_state(x0, ref0, model))
        )
    except Exception:  # a controller that cannot be probed keeps all its gains
        return True


def _class_space(ccls) -> dict:
    """Field -> (per-entry (low, high) or None, log) for the class; explicit or derived."""
    defaults = ccls().to_dict()
    declared = getattr(ccls, "tuning_space", None)
    out = {}
    if declared is not None:
        for fname, item in declared.items():
            spec = ccls.specs.get(fname)
            if spec is None or spec.kind != "vec4":
                raise ConfigError(
                    f"{ccls.name}.tuning_space names {fname!r}, which is not a "
                    "four-number field of the controller"
                )
            try:
                lo, hi, scale = item
                lo, hi = float(lo), float(hi)
            except (TypeError, ValueError):
                raise ConfigError(
                    f"{ccls.name}.tuning_space[{fname!r}] = {item!r} must be "
                    "(low, high, 'log' | 'linear')"
                ) from None
            if scale not in _SCALES or not lo < hi or (scale == "log" and lo <= 0):
                raise ConfigError(
                    f"{ccls.name}.tuning_space[{fname!r}] = {item!r}: need "
                    "low < high, scale 'log' or 'linear', and low > 0 for log"
                )
            for v in (lo, hi):
                check(f"{ccls.name}.tuning_space[{fname!r}]", v, spec)
            out[fname] = ([(lo, hi)] * 4, scale == "log")
        return out
    for fname, spec in ccls.specs.items():
        if not _is_gain(spec):
            continue
        entries = [
            _inside(spec, d / 10.0, d * 10.0) if d > 0 else None
            for d in (float(x) for x in defaults[fname])
        ]
        if all(e is None for e in entries):
            continue
        probe = tuple(e[1] if e else d for e, d in zip(entries, defaults[fname]))
        if _reaches_simulation(ccls, fname, probe):
            out[fname] = (entries, True)  # type: ignore[assignment]  # None: channel not tuned
    return out


def search_space(controller_name: str, fields: Iterable[str] | None = None) -> dict:
    """The searched numbers of a controller.

    Parameters
    ----------
    controller_name : str
        A registered controller (``quadsmc.CONTROLLERS``).
    fields : iterable of str, optional
        Search only these fields (all tunable ones by default).

    Returns
    -------
    dict
        Parameter name ``"<field>.<channel>"`` -> `Dimension`, in the order of the
        controller's specs and of the channels (roll, pitch, yaw, altitude).

    Raises
    ------
    ConfigError
        Unknown controller, or a field that is not tunable (the message lists those that
        are).

    Examples
    --------
    >>> from quadsmc.studies.tuning import search_space
    >>> space = search_space("smc", ["slope"])
    >>> list(space)
    ['slope.roll', 'slope.pitch', 'slope.yaw', 'slope.altitude']
    >>> space["slope.altitude"]                  # [default / 10, default * 10], 1/s
    Dimension(field='slope', index=3, low=0.2, high=20.0, log=True)
    """
    ccls = _controller_class(controller_name)
    space = _class_space(ccls)
    if fields is not None:
        fields = list(dict.fromkeys(fields))
        bad = [f for f in fields if f not in space]
        if bad or not fields:
            what = (
                f"{bad[0]!r} is not a tunable field of {controller_name}"
                if bad
                else "no field given"
            )
            raise ConfigError(f"{what}: tunable fields are {', '.join(space) or '(none)'}")
        space = {f: space[f] for f in space if f in fields}
    out = {}
    for fname, (entries, log) in space.items():
        for i, e in enumerate(entries):
            if e is not None:
                out[f"{fname}.{CHANNELS[i]}"] = Dimension(fname, i, e[0], e[1], log)
    if not out:
        raise ConfigError(f"controller {controller_name} has no tunable gains")
    return out
