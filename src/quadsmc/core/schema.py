"""Field specifications and the one validator every configuration goes through.

A `Spec` says what a field may hold; `check` turns a raw value into the typed
value or raises `ConfigError` naming the field, the value and what is allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace


class ConfigError(ValueError):
    """Invalid configuration; the message names the field, the value and the allowed range.

    Every configuration (scenario files, ``--set`` overrides, gains files, command-line
    options) is validated before any work, and the first problem raises this error.

    Parameters
    ----------
    message : str
        What is wrong: the field, the value given and what is allowed.

    Examples
    --------
    >>> import quadsmc
    >>> try:
    ...     quadsmc.load_scenario("paper", ["solver.dt=-1"])
    ... except quadsmc.ConfigError as exc:
    ...     print(exc)
    solver.dt = -1 is outside the allowed range: a finite number in (0, inf)
    """

    def __init__(self, message: str):
        super().__init__(message)


class UnknownKeywordError(ConfigError, TypeError):
    """An unknown keyword argument naming a configuration field: a `ConfigError` (an unknown
    field, like any other) and a TypeError (an unexpected keyword, like any other call)."""


def check_keywords(where: str, given, allowed) -> None:
    """Raise `UnknownKeywordError` naming the first of ``given`` not in ``allowed`` and
    listing the allowed names; ``where`` names the call (``Scenario.replace_controller``)."""
    unknown = [k for k in given if k not in allowed]
    if unknown:
        raise UnknownKeywordError(
            f"{where}() got an unexpected keyword argument "
            f"{unknown[0]!r}: allowed are {', '.join(allowed)}"
        )


@dataclass(frozen=True)
class Spec:
    """What one field may hold.

    kind: ``float``, ``int``, ``str``, ``bool``, ``vec4`` (four floats, one per channel),
    ``vec3``, ``vec2``, ``floats`` (a list of floats of any length, e.g. waypoints) or
    ``strs`` (a list of distinct strings from ``choices``, possibly empty).
    low/high: bounds (``None``: unbounded); ``low_open``/``high_open``: exclusive bounds.
    choices: allowed strings for ``str``.
    infinite: whether +-inf is allowed (a window open at one end, a limit that is absent);
    every other number must be finite.
    """

    kind: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple = ()
    doc: str = ""
    infinite: bool = False

    def describe(self) -> str:
        if self.kind == "strs":
            return (
                "a list of distinct names from "
                + ", ".join(repr(c) for c in self.choices)
                + " (or [])"
            )
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind == "bool":
            return "true or false"
        if self.kind == "str":
            return "a string"
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        left = "(" if (self.low_open or self.low is None) else "["
        right = ")" if (self.high_open or self.high is None) else "]"
        what = {
            "vec4": "four numbers, each in ",
            "vec3": "three numbers (x, y, z), each in ",
            "vec2": "two numbers (x, y), each in ",
            "floats": "a list of numbers, each in ",
            "int": "an integer in ",
        }.get(self.kind, "a number in ")
        if self.kind != "int":  # the float kinds
            left = "[" if self.infinite and self.low is None else left
            right = "]" if self.infinite and self.high is None else right
            what = what.replace("a number", "a number" if self.infinite else "a finite number")
        return f"{what}{left}{lo}, {hi}{right}"


def _number(field: str, value, spec: Spec) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{field} = {value!r} has the wrong type: expected {spec.describe()}")
    v = float(value)
    if math.isinf(v) and not spec.infinite:
        raise ConfigError(f"{field} = {value!r} is not finite: expected {spec.describe()}")
    bad = math.isnan(v)
    if spec.low is not None:
        bad |= v <= spec.low if spec.low_open else v < spec.low
    if spec.high is not None:
        bad |= v >= spec.high if spec.high_open else v > spec.high
    if bad:
        raise ConfigError(f"{field} = {value!r} is outside the allowed range: {spec.describe()}")
    return v


def check(field: str, value, spec: Spec):
    """Validated, typed value of ``field``; raises `ConfigError` otherwise."""
    if spec.kind == "float":
        return _number(field, value, spec)
    if spec.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{field} = {value!r} has the wrong type: expected {spec.describe()}")
        return int(_number(field, value, spec))
    if spec.kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{field} = {value!r} has the wrong type: expected true or false")
        return value
    if spec.kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"{field} = {value!r} has the wrong type: expected {spec.describe()}")
        if spec.choices and value not in spec.choices:
            raise ConfigError(f"{field} = {value!r} is not allowed: expected {spec.describe()}")
        return value
    if spec.kind == "vec4":
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value] * 4  # one number applies to all four channels
        if not isinstance(value, (list, tuple)) or len(value) != 4:
            raise ConfigError(
                f"{field} = {value!r} must be a list of four numbers (roll, "
                f"pitch, yaw, altitude): {spec.describe()}"
            )
        one = replace(spec, kind="float")
        return tuple(_number(f"{field}[{i}]", v, one) for i, v in enumerate(value))
    if spec.kind in ("vec2", "vec3"):
        n = 2 if spec.kind == "vec2" else 3
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise ConfigError(
                f"{field} = {value!r} must be a list of {n} numbers "
                f"({'x, y' if n == 2 else 'x, y, z'}): {spec.describe()}"
            )
        one = replace(spec, kind="float")
        return tuple(_number(f"{field}[{i}]", v, one) for i, v in enumerate(value))
    if spec.kind == "strs":
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{field} = {value!r} must be a list: expected {spec.describe()}")
        for i, v in enumerate(value):
            if not isinstance(v, str) or v not in spec.choices:
                raise ConfigError(
                    f"{field}[{i}] = {v!r} is not allowed: expected {spec.describe()}"
                )
        if len(set(value)) != len(value):
            raise ConfigError(
                f"{field} = {list(value)!r} names an entry twice: expected {spec.describe()}"
            )
        return tuple(value)
    if spec.kind == "floats":
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{field} = {value!r} must be a list of numbers: {spec.describe()}")
        one = replace(spec, kind="float")
        return tuple(_number(f"{field}[{i}]", v, one) for i, v in enumerate(value))
    raise AssertionError(spec.kind)


def check_section(section: str, raw: dict, specs: dict) -> dict:
    """Validate every key of ``raw`` against ``specs``; unknown keys are errors."""
    if not isinstance(raw, dict):
        raise ConfigError(f"{section} must be a table of fields, got {raw!r}")
    unknown = sorted(set(raw) - set(specs))
    if unknown:
        raise ConfigError(
            f"unknown field {section}.{unknown[0]}: allowed fields of "
            f"[{section}] are {', '.join(sorted(specs))}"
        )
    return {k: check(f"{section}.{k}", v, specs[k]) for k, v in raw.items()}
