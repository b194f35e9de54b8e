"""Reading scenarios: built-in names and TOML files, ``extends`` chains merged field by
field, and the design model pinned when a file changes its base's vehicle.

Everything here works on the raw configuration (plain dicts, as parsed from TOML);
`quadsmc.scenario.model.load_scenario` validates the result into a `Scenario`.
"""

from __future__ import annotations

import copy
import sys
from functools import lru_cache
from importlib import resources
from pathlib import Path

from quadsmc.core.schema import ConfigError
from quadsmc.scenario.validation import _plant
from quadsmc.vehicle.params import PlantParams

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def builtin_scenarios() -> dict[str, str]:
    """Name -> description of the scenarios shipped with the package.

    Returns
    -------
    dict of str -> str
        Sorted by name; each name loads with `load_scenario` (``quadsmc scenarios`` prints
        the same list).

    Examples
    --------
    >>> import quadsmc
    >>> names = quadsmc.builtin_scenarios()
    >>> "paper" in names and "tuning" in names
    True
    >>> names["paper"][:30]
    'Section 5 of the paper: climb '
    """
    return dict(_builtin_table())


@lru_cache(maxsize=1)
def _builtin_table() -> tuple[tuple[str, str], ...]:
    """`builtin_scenarios` read once per process: the package's files do not change while
    it runs, and validating a scenario looks the names up (``report.realistic``), which
    parsing every file took 21 ms of (a Monte Carlo chunk validates four scenarios)."""
    out = []
    # by the scenario's name, not the file's ("paper" before "paper-realistic")
    files = resources.files("quadsmc.scenario.builtin").iterdir()
    for p in sorted(files, key=lambda p: p.name.removesuffix(".toml")):
        if p.name.endswith(".toml"):
            raw = tomllib.loads(p.read_text())
            out.append((p.name[:-5], raw.get("description", "")))
    return tuple(out)


def read_scenario_file(name_or_path: str, _chain: tuple[str, ...] = ()) -> dict:
    """Raw configuration of a built-in scenario name or a TOML file path.

    A file may start from another scenario with ``extends = "NAME_OR_PATH"`` (a relative
    path is taken from the file's folder): its tables are merged field by field into the
    base's, and an array it gives (``[[disturbance]]``, ``[[reference]]``, a vec4)
    replaces the base's whole array, so ``disturbance = []`` removes every disturbance. A
    ``[plant]`` or ``[model]`` table with a ``preset`` replaces the base's table whole
    (the preset is a whole vehicle; the fields beside it change it).
    """
    raw = _read_one(name_or_path)
    if not raw:
        raise ConfigError(
            f"scenario {name_or_path!r} is empty: a scenario file gives at least a name or "
            'extends = "paper" (every field left out takes its default)'
        )
    base = raw.pop("extends", None)
    if base is None:
        return raw
    if not isinstance(base, str):
        raise ConfigError(
            f"extends = {base!r} in {name_or_path!r} must be a scenario name or a .toml path"
        )
    here = Path(name_or_path)
    if base.endswith(".toml") and not Path(base).is_absolute() and here.suffix == ".toml":
        base = str(here.parent / base)
    chain = _chain + (name_or_path,)
    if base in chain or len(chain) > 8:
        raise ConfigError(
            f"extends: scenario {name_or_path!r} extends itself through "
            f"{' -> '.join(chain + (base,))}"
        )
    start = read_scenario_file(base, chain)
    if "plant" in raw:
        # a file that changes the base's vehicle changes the true vehicle only
        start = pin_design_model(start)
    for section in ("plant", "model"):
        if isinstance(raw.get(section), dict) and "preset" in raw[section]:
            # a preset names a whole vehicle: it replaces the base's table, and the
            # fields beside it change that vehicle
            start = {k: v for k, v in start.items() if k != section}
    return _merge(start, raw)


def pin_design_model(raw: dict) -> dict:
    """``raw`` with its design model written out in full (every field resolved: a missing
    ``[model]`` is the plant, a partial one takes its other fields from the plant), so a
    later change of ``[plant]`` (an override, a sweep, a sampled value, a file that extends
    this one) changes the true vehicle and leaves the controller's belief where it was.
    Returns a new dict; ``raw`` is not modified.

    Examples
    --------
    >>> pinned = pin_design_model({"plant": {"mass": 0.7}})
    >>> pinned["model"]["mass"], pinned["plant"]
    (0.7, {'mass': 0.7})
    """
    out = copy.deepcopy(raw)
    plant = _plant("plant", out.get("plant", {}), PlantParams())
    # written out in full: a [model] table that names some fields takes the others from
    # the plant, which must not follow it either
    out["model"] = _plant("model", out.get("model", {}), plant).to_dict()
    return out


def scenario_texts(name_or_path: str) -> list[str]:
    """The TOML texts a scenario is made of, base first (one unless it uses ``extends``),
    so its ``# ASSUMPTION:`` comments can be reported whichever file they are in."""
    raw = _read_one(name_or_path)
    base = raw.get("extends")
    text = _text_of(name_or_path)
    if not isinstance(base, str):
        return [text]
    here = Path(name_or_path)
    if base.endswith(".toml") and not Path(base).is_absolute() and here.suffix == ".toml":
        base = str(here.parent / base)
    return scenario_texts(base) + [text]


def _file_text(p: Path) -> str:
    """A scenario file's text: UTF-8 (a byte-order mark allowed, as some editors write
    one); anything else is refused naming the file."""
    try:
        return p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"scenario file {str(p)!r} is not UTF-8 text (byte {exc.start}): save it as UTF-8"
        ) from None
    except OSError as exc:
        raise ConfigError(f"scenario file {str(p)!r} cannot be read: {exc.strerror}") from None


def _text_of(name_or_path: str) -> str:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return _file_text(p)
    return (resources.files("quadsmc.scenario.builtin") / f"{name_or_path}.toml").read_text()


def _merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in top.items():
        out[k] = (
            _merge(out[k], v)
            if isinstance(v, dict) and isinstance(out.get(k), dict)
            else copy.deepcopy(v)
        )
    return out


def _read_one(name_or_path: str) -> dict:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if p.is_dir():
            raise ConfigError(f"scenario {name_or_path!r} is a directory, not a .toml file")
        if not p.is_file():
            raise ConfigError(f"scenario file {name_or_path!r} does not exist")
        text = _file_text(p)
    else:
        res = resources.files("quadsmc.scenario.builtin") / f"{name_or_path}.toml"
        if not res.is_file():
            raise ConfigError(
                f"unknown scenario {name_or_path!r}: built-in scenarios are "
                f"{', '.join(builtin_scenarios())}, or give a .toml file path"
            )
        text = res.read_text()
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"scenario {name_or_path!r} is not valid TOML: {exc}") from None
    except ValueError as exc:  # a NUL or lone surrogate the TOML parser refuses
        raise ConfigError(f"scenario {name_or_path!r} is not valid TOML: {exc}") from None
