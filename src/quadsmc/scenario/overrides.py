"""``--set FIELD=VALUE`` overrides: dotted field paths into a raw configuration, list
entries by index (``disturbance.3.amplitude=10``), values in TOML syntax (a bare word is a
string)."""

from __future__ import annotations

import copy
import sys
from collections.abc import Iterable

from quadsmc.core.schema import ConfigError
from quadsmc.scenario.loading import pin_design_model
from quadsmc.scenario.specs import _TOP

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # bare words (nominal, band, ...) are strings


def apply_overrides(raw: dict, overrides: Iterable[str] | None) -> dict:
    """Apply ``FIELD=VALUE`` strings to a raw configuration (a new dict is returned).

    An override of ``plant.*`` changes the true vehicle only: a configuration without
    ``[model]`` (whose design model is its plant) first gets its plant written out as the
    design model (`pin_design_model`); ``model.*`` changes the controller's belief."""
    if isinstance(overrides, str):
        raise ConfigError(
            f"overrides = {overrides!r} must be a list of FIELD=VALUE strings, not one string"
        )
    overrides = list(overrides or ())
    if any(
        isinstance(o, str) and o.split("=", 1)[0].strip().split(".")[0] == "plant"
        for o in overrides
    ):
        raw = pin_design_model(raw)
    raw = copy.deepcopy(raw)
    for item in overrides:
        if not isinstance(item, str):
            raise ConfigError(f"override {item!r} must be a FIELD=VALUE string")
        if "=" not in item:
            raise ConfigError(f"--set {item!r} must have the form FIELD=VALUE")
        path, text = item.split("=", 1)
        keys = path.strip().split(".")
        if not all(keys):
            raise ConfigError(f"--set {item!r}: empty field name")
        node = raw
        for depth, key in enumerate(keys[:-1]):
            here = ".".join(keys[: depth + 1])
            if isinstance(node, list):
                node = _index(node, key, here)
            else:
                if key not in _TOP and depth == 0:
                    raise ConfigError(
                        f"unknown field {key!r} in --set {item!r}: allowed "
                        f"top-level fields are {', '.join(_TOP)}"
                    )
                node = node.setdefault(key, {})
            if not isinstance(node, (dict, list)):
                raise ConfigError(
                    f"--set {item!r}: {here} = {node!r} is a value, not a table: it has no "
                    f"field {keys[depth + 1]!r}"
                )
        last = keys[-1]
        value = _parse_value(text.strip())
        if isinstance(node, list):
            idx = int(_index_number(last, path))
            if idx >= len(node):
                raise ConfigError(f"--set {item!r}: index {idx} out of range (have {len(node)})")
            node[idx] = value
        else:
            if len(keys) == 1 and last not in _TOP:
                raise ConfigError(
                    f"unknown field {last!r} in --set {item!r}: allowed "
                    f"top-level fields are {', '.join(_TOP)}"
                )
            node[last] = value
    return raw


def _index_number(key: str, path: str) -> int:
    if not key.isdigit():
        raise ConfigError(f"--set {path}: {key!r} must be a list index")
    return int(key)


def _index(node: list, key: str, path: str):
    idx = _index_number(key, path)
    if idx >= len(node):
        raise ConfigError(
            f"--set {path}: index {idx} out of range (the list has {len(node)} entries)"
        )
    return node[idx]
