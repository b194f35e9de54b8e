"""Property-based hostile input (Hypothesis): generated ``--set`` strings, scenario files and
Python API calls either give a valid scenario or fail with the project's own error
(`quadsmc.ConfigError`; exit 2 and one line on the command line), never another exception,
and a refused ``run`` writes nothing.

Generation is derandomised (the same cases every run, no example database), so a failure
reproduces; ``QUADSMC_HOSTILE_EXAMPLES`` scales the number of cases. The outcome of every
case is counted and written to ``out/hostile/outcomes.json`` (how many ran, how many
loaded, how many were refused, by test).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import os
from collections import Counter
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import quadsmc  # noqa: E402
from quadsmc.cli import main  # noqa: E402
from quadsmc.core.schema import ConfigError  # noqa: E402

N = int(os.environ.get("QUADSMC_HOSTILE_EXAMPLES", "150"))
SETTINGS = settings(
    max_examples=N,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
OUTCOMES: dict[str, Counter] = {}
#: One worker runs the whole module under pytest-xdist (``--dist loadgroup``), so that its
#: tally (written once, at the module's end) counts every case.
pytestmark = pytest.mark.xdist_group("hostile-generated")
ROOT = Path(__file__).resolve().parents[2]


def _tally(test: str, outcome: str) -> None:
    OUTCOMES.setdefault(test, Counter())[outcome] += 1


@pytest.fixture(scope="module", autouse=True)
def _write_outcomes():
    yield
    out = ROOT / "out" / "hostile"
    out.mkdir(parents=True, exist_ok=True)
    data = {t: dict(c) | {"cases": sum(c.values())} for t, c in OUTCOMES.items()}
    (out / "outcomes.json").write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def _flat(d, prefix=""):
    """Every leaf field of a scenario table as a dotted path (``disturbance.3.amplitude``)."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _flat(v, f"{prefix}{k}.")
    elif isinstance(d, list) and d and all(isinstance(v, dict) for v in d):
        for i, v in enumerate(d):
            yield from _flat(v, f"{prefix}{i}.")
    else:
        yield prefix[:-1]


PAPER = quadsmc.load_scenario("paper")
FIELDS = sorted(set(_flat(PAPER.to_dict())))

# values as TOML text: numbers of every size and sign, non-finite ones, booleans, strings,
# lists, tables, and text that is not TOML at all
_numbers = st.one_of(
    st.integers(min_value=-(10**20), max_value=10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e-300, 1e300, 2.5, -0.0, 1e-7, 40.0]),
)


def _toml_number(v) -> str:
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(v)


_scalar_text = st.one_of(
    _numbers.map(_toml_number),
    st.sampled_from(["true", "false", '"nosuch"', '""', "[]", "{}", "[1, 2]", "[1, 2, 3, 4]"]),
    st.text(max_size=12),
)
VALUES = st.one_of(
    _scalar_text,
    st.lists(_numbers.map(_toml_number), max_size=6).map(lambda xs: "[" + ", ".join(xs) + "]"),
)
FIELD_NAMES = st.one_of(
    st.sampled_from(FIELDS),
    st.sampled_from(FIELDS).map(lambda f: f + ".x"),
    st.text(min_size=0, max_size=20),
    st.sampled_from(["disturbance.99.amplitude", "reference.-1.kind", "controller.kind", ""]),
)


def _outcome(fn) -> str:
    try:
        fn()
    except ConfigError:
        return "refused (ConfigError)"
    return "accepted"


@SETTINGS
@given(field=FIELD_NAMES, value=VALUES)
def test_set_overrides_load_or_are_refused(field, value):
    """``--set FIELD=VALUE``: a Scenario, or a ConfigError; nothing else."""
    out = _outcome(lambda: quadsmc.load_scenario("paper", [f"{field}={value}"]))
    _tally("set_overrides", out)


@SETTINGS
@given(
    tables=st.dictionaries(
        st.sampled_from(
            [
                "solver",
                "plant",
                "model",
                "controller",
                "initial",
                "sensors",
                "actuators",
                "wind",
                "control",
                "position",
                "report",
                "dynamics",
                "nosuch",
            ]
        ),
        st.dictionaries(
            st.text(min_size=1, max_size=12)
            | st.sampled_from(FIELDS).map(lambda f: f.split(".")[-1]),
            VALUES,
            max_size=4,
        ),
        max_size=4,
    ),
    extends=st.sampled_from([None, "paper", "no_disturbance", "nosuch"]),
    junk=st.sampled_from(["", "\ufeff", "[[reference]]\n", "= 1\n", "\x00"]),
)
def test_scenario_files_load_or_are_refused(tmp_path_factory, tables, extends, junk):
    """A generated scenario file (tables of generated fields and values, an ``extends``, a
    BOM or stray text): a Scenario or a ConfigError."""
    lines = [junk] if junk else []
    if extends:
        lines.append(f'extends = "{extends}"')
    for table, fields in tables.items():
        lines.append(f"[{table}]")
        lines += [f'"{k}" = {v}' for k, v in fields.items()]
    path = tmp_path_factory.mktemp("toml") / "s.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8", errors="surrogatepass")
    _tally("scenario_files", _outcome(lambda: quadsmc.load_scenario(str(path))))


@SETTINGS
@given(data=st.binary(max_size=64))
def test_undecodable_files_are_refused(tmp_path_factory, data):
    """Bytes that may not be UTF-8 or TOML at all: a ConfigError naming the file."""
    path = tmp_path_factory.mktemp("bin") / "b.toml"
    path.write_bytes(data)
    try:
        quadsmc.load_scenario(str(path))
        out = "accepted"
    except ConfigError as exc:
        assert "b.toml" in str(exc), str(exc)
        out = "refused (ConfigError)"
    _tally("undecodable_files", out)


SECTIONS = {
    "solver": ["dt", "t_final", "t_start", "save_every", "divergence_limit"],
    "plant": ["mass", "gravity", "ix", "arm_length"],
    "controller": ["alpha", "eta", "beta", "gamma", "b1", "adaptation_rate", "norm_epsilon"],
}
_api_values = st.one_of(
    _numbers,
    st.sampled_from([None, "1", True, (1.0, 2.0), (-1.0, 1.0, 1.0, 1.0), (2.0,) * 4, ()]),
)


@SETTINGS
@given(section=st.sampled_from(sorted(SECTIONS)), data=st.data())
def test_dataclasses_replace_is_validated(section, data):
    """A scenario made by ``dataclasses.replace`` with a generated value is checked as a
    file would be (`Scenario.check`, which `simulate` calls before any work)."""
    part = getattr(PAPER, section)
    name = data.draw(st.sampled_from([f for f in SECTIONS[section] if hasattr(part, f)]))
    value = data.draw(_api_values)

    def make():
        return dataclasses.replace(
            PAPER, **{section: dataclasses.replace(part, **{name: value})}
        ).check()

    _tally("dataclasses_replace", _outcome(make))


@SETTINGS
@given(field=FIELD_NAMES, value=VALUES)
def test_command_line_fails_in_one_line(field, value, capsys):
    """``quadsmc show paper --set FIELD=VALUE``: exit 0, or exit 2 with one line on stderr."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        try:
            code = main(["show", "paper", "--set", f"{field}={value}"])
        except SystemExit as exc:  # argparse's errors
            code = exc.code
    err = capsys.readouterr().err
    assert code in (0, 2), (code, err)
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    _tally("command_line", "exit 0" if code == 0 else "exit 2, one line")


@pytest.mark.parametrize(
    "override",
    [
        "solver.t_final=inf",
        "solver.dt=-1",
        "plant.mass=nan",
        "controller.gamma=[2, 2, 2, 2]",
        "report.realistic=false",
        "nosuch.field=1",
        "solver.t_final=1e300",
        "report.metrics_window=[100, 200]",  # after the run's 40 s
    ],
)
def test_a_refused_run_writes_nothing(tmp_path, override, capsys):
    """Refused before any work: exit 2, one line, and the output folder never made."""
    out = tmp_path / "out"
    code = main(["run", "paper", "--quick", "--set", override, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert not out.exists()
