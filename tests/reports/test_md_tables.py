"""Every Markdown table a report writes renders everywhere: one writer
(`quadsmc.reports.md_format.md_table`) escapes ``|`` and line breaks and refuses ragged
rows; every table of a generated run, comparison and Monte Carlo report has as many cells
in every row as in its header, in ``report.md`` and in the rendered ``report.html``; every
metric column names its unit; a value that is a statement is written in words."""

from __future__ import annotations

import math
import re
from dataclasses import replace
from html.parser import HTMLParser

import pytest

import quadsmc
from conftest import run_cli
from quadsmc.metrics import METRICS, VEHICLE_METRICS
from quadsmc.metrics.units import METRIC_UNITS, metric_header, metric_unit, value_words
from quadsmc.reports.html import page
from quadsmc.reports.md_format import md_cell, md_table

SHORT = ["--set", "solver.t_final=0.5"]
_SEPARATOR = re.compile(r"^\|(\s*:?-+:?\s*\|)+$")


def md_tables(text: str) -> list[list[list[str]]]:
    """The Markdown tables of ``text``: runs of consecutive lines starting with ``|``, each
    line split into its cells on the ``|`` not escaped by a backslash."""
    tables, block = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            block.append(line)
            continue
        if block:
            tables.append(block)
            block = []
    out = []
    for lines in tables:
        assert _SEPARATOR.match(lines[1]) if len(lines) > 1 else False, lines[:2]
        rows = []
        for line in lines:
            s = line.strip()
            assert s.startswith("|") and s.endswith("|") and not s.endswith("\\|"), line
            rows.append([c.strip() for c in re.split(r"(?<!\\)\|", s[1:-1])])
        out.append(rows)
    return out


def assert_tables_square(text: str, what: str) -> list[list[list[str]]]:
    """Each table of ``text``: the header, the separator and every row have one cell per
    column; returns the tables."""
    tables = md_tables(text)
    assert tables, f"{what}: no table"
    for rows in tables:
        widths = {len(r) for r in rows}
        assert len(widths) == 1, f"{what}: ragged table {rows[0]}: widths {sorted(widths)}"
    return tables


class _Tables(HTMLParser):
    """The cells of every <table> of a page: a list of tables, each a list of rows, each a
    list of the cells' texts."""

    def __init__(self):
        super().__init__()
        self.tables: list[list[list[str]]] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def html_tables(html: str) -> list[list[list[str]]]:
    parser = _Tables()
    parser.feed(html)
    return parser.tables


def assert_html_matches(html: str, md: list[list[list[str]]], what: str) -> None:
    """The page renders each Markdown table as a <table> with the same cells per row."""
    tables = html_tables(html)
    assert len(tables) == len(md), f"{what}: {len(tables)} <table> for {len(md)} tables"
    for rendered, rows in zip(tables, md):
        assert {len(r) for r in rendered} == {len(rows[0])}, (what, rendered[0])
        assert len(rendered) == len(rows) - 1  # the separator is no row


# -- the writer -------------------------------------------------------------------------


def test_writer_escapes_pipes_and_line_breaks():
    text = md_table(
        ["figure", "measured", "shown"],
        [["Fig. 1", "max|e_z| over\n[20, 30) s", "**yes**"], ["Fig. 2", "`a|b`", "**no**"]],
    )
    assert text.splitlines()[2] == "| Fig. 1 | max\\|e_z\\| over [20, 30) s | **yes** |"
    assert text.count("\n") == 3  # no line break inside a row
    rows = assert_tables_square(text, "writer")[0]
    assert rows[1] == ["---"] * 3
    # rendered, the pipes stay in their cell and the last column keeps its words
    cells = html_tables(page(text, title="t"))[0]
    assert cells == [
        ["figure", "measured", "shown"],
        ["Fig. 1", "max|e_z| over [20, 30) s", "yes"],
        ["Fig. 2", "a|b", "no"],
    ]


def test_writer_refuses_ragged_rows_and_no_column():
    with pytest.raises(ValueError, match=r"row 2 has 3 cells for the 2 columns"):
        md_table(["a", "b"], [["1", "2"], ["1", "2", "3"]])
    with pytest.raises(ValueError, match="row 1 has 1 cell for"):
        md_table(["a", "b"], [["x|y"]])
    with pytest.raises(ValueError, match="at least one column"):
        md_table([], [])
    assert md_cell(" x\r\ny ") == "x y" and md_cell(3.5) == "3.5"


def test_every_metric_has_one_unit():
    """Each metric of channel_metrics and vehicle_metrics has its unit declared."""
    assert set(METRIC_UNITS) == set(METRICS) | set(VEHICLE_METRICS)
    assert metric_unit("roll.control_energy") == "(N m)^2 s"
    assert metric_unit("altitude.control_rate_tv") == "N/s"
    assert metric_header("vehicle.min_rotor_thrust") == "vehicle.min_rotor_thrust (N)"
    assert metric_unit("rmse", ["roll", "pitch"]) == "rad"
    with pytest.raises(KeyError):
        metric_unit("nosuch")


def test_statements_are_words():
    nan = math.nan
    assert value_words("settling_time", 0.0) == "never left the band"
    assert value_words("roll.settling_time", nan) == "not settled"
    assert value_words("settling_time", 0.25) is None
    assert value_words("reaching_time", None) == "not reached"
    assert value_words("overshoot", nan) == "undefined"
    assert value_words("overshoot", 0.0) is None  # no overshoot is 0 %
    assert value_words("rmse", nan) is None


# -- the reports ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """A quick run, a two-controller comparison and a four-run Monte Carlo study of the
    paper scenario cut to 0.5 s."""
    base = tmp_path_factory.mktemp("tables")
    runs = {
        "run": ["run", "paper", "--quick", *SHORT],
        "compare": ["compare", "paper", "--controllers", "pid,asotbsmc", *SHORT],
        "mc": [
            "montecarlo",
            "paper",
            "--runs",
            "4",
            "--chunk",
            "4",
            "--vary",
            "plant.mass=±10%",
            "--controllers",
            "pid",
            *SHORT,
        ],
    }
    for name, argv in runs.items():
        rc, _, err = run_cli([*argv, "--out", str(base / name)])
        assert rc == 0, err
    return base


@pytest.mark.slow  # the shared reports: a quick run, a compare and a study (CI runs it)
@pytest.mark.parametrize("kind", ["run", "compare", "mc"])
def test_every_table_of_every_report_is_square(reports, kind):
    md = (reports / kind / "report.md").read_text()
    tables = assert_tables_square(md, kind)
    assert_html_matches((reports / kind / "report.html").read_text(), tables, kind)
    if kind == "compare":
        assert_tables_square((reports / kind / "table.md").read_text(), "table.md")


def _metric_columns(tables):
    """The header cells of the tables whose columns are metrics of `METRIC_UNITS`."""
    names = tuple(METRIC_UNITS)
    return [h for rows in tables for h in rows[0] if h.split(" ", 1)[0].rsplit(".", 1)[-1] in names]


@pytest.mark.slow  # the shared reports: a quick run, a compare and a study (CI runs it)
@pytest.mark.parametrize("kind", ["run", "compare", "mc"])
def test_metric_columns_name_their_units(reports, kind):
    tables = md_tables((reports / kind / "report.md").read_text())
    heads = _metric_columns(tables)
    assert heads, kind
    for h in heads:
        metric, rest = h.split(" ", 1)
        assert re.match(r"\(.+\)(:|$)", rest), h  # "rmse (rad or m)", "x.rmse (m): median"
    if kind == "run":
        assert "settling_time (s)" in heads and "overshoot (%)" in heads
        assert "rmse (rad or m)" in heads
    if kind == "compare":
        assert "reaching_time (s)" in heads and "rmse (m)" in heads


@pytest.mark.slow  # the shared reports: a quick run, a compare and a study (CI runs it)
def test_run_report_writes_statements_in_words(reports):
    """The 0.5 s run: the altitude's error never leaves its settling band (0 s would read as
    an instant settling), the attitude's do not settle (not NaN), roll overshoot of a
    constant reference is a number."""
    tables = md_tables((reports / "run" / "report.md").read_text())
    metrics = next(t for t in tables if t[0][0] == "channel")
    col = {h.split(" ", 1)[0]: i for i, h in enumerate(metrics[0])}
    rows = {r[0].split(" ", 1)[0]: r for r in metrics[2:]}
    data = quadsmc.channel_metrics(quadsmc.Result.load(reports / "run"))
    for c, row in rows.items():
        expect = value_words("settling_time", data[c]["settling_time"])
        assert row[col["settling_time"]] == (expect or row[col["settling_time"]])
        assert row[col["settling_time"]] not in ("0", "n/a", "nan")
    assert rows["altitude"][col["settling_time"]] == "never left the band"


@pytest.mark.slow  # the shared reports: a quick run, a compare and a study (CI runs it)
def test_compare_report_says_why_a_reaching_time_is_missing(reports):
    tables = md_tables((reports / "compare" / "report.md").read_text())
    for rows in tables:
        if rows[0][0] != "controller" or "reaching_time (s)" not in rows[0]:
            continue
        i = rows[0].index("reaching_time (s)")
        cells = {r[0]: r[i] for r in rows[2:]}
        assert cells["pid"] == "no sliding variable"
        assert cells["asotbsmc"] not in ("n/a", "nan", "0")


@pytest.mark.slow  # the shared reports: a quick run, a compare and a study (CI runs it)
def test_montecarlo_counts_statements_apart(reports):
    """A study column of settling or reaching times counts the runs whose value is a
    statement instead of taking it for a number."""
    from quadsmc.reports.montecarlo import report

    text = report(
        reports / "mc", metrics=("altitude.rmse", "roll.settling_time", "roll.reaching_time")
    )
    table = assert_tables_square(text, "mc")[0]
    assert table[0][3:] == [
        "altitude.rmse (m): median (5-95 %)",
        "roll.settling_time (s): median (5-95 %)",
        "roll.reaching_time (s): median (5-95 %)",
    ]
    assert "4 runs not settled" in table[2][4]
    assert table[2][5].startswith("none (no sliding variable")


@pytest.mark.slow  # the shared reports: a quick run, a compare and a study (CI runs it)
def test_every_section_of_a_full_run_report_is_square(reports):
    """The sections a quick run leaves out (acceleration sources, realistic counterpart,
    step-size study, scipy cross-check) and a claims table whose cells hold ``|``,
    assembled from short runs: square in Markdown and in HTML."""
    from quadsmc.reports import run_report
    from quadsmc.reports.run_metrics import metric_windows
    from quadsmc.scenario.model import scenario_texts

    main = quadsmc.Result.load(reports / "run")
    real_scenario = quadsmc.load_scenario("paper-realistic", ["solver.t_final=0.5"])
    real = quadsmc.simulate(real_scenario)
    windows = {"whole run": (0.0, 0.5)}
    names = ["altitude max|e_z| [20, 30) s (m)", "roll RMSE (rad)", "k_hat_4 at the end"]
    study = {
        "values": {dt: {k: 1.0 + dt for k in names} for dt in (5e-4, 2.5e-4, 1.25e-4)},
        "order": {k: 4.0 for k in names},
        "converged": {k: 1.0 for k in names},
        "default_error": {k: 2.5e-4 for k in names},
        "target": 0.02,
    }
    cross = {
        "method": "RK45",
        "rtol": 1e-9,
        "atol": 1e-9,
        "max_step": 2.5e-4,
        "t_final": 0.2,
        "nfev": 100,
        "wall_s": 0.1,
        "rk4_wall_s": 0.01,
        "differences": {"altitude": 1e-9, "thrust": 2e-9, "k_hat_roll": 0.0},
    }
    text = run_report.build_report(
        main,
        metrics={"whole run": quadsmc.channel_metrics(main, windows["whole run"])},
        windows=windows,
        figures=[],
        variants={"nominal": (main, "acceleration-nominal")},
        step_study=study,
        cross_check=cross,
        scenario_text="\n".join(scenario_texts("paper")),
        realistic=(real, "realistic", "\n".join(scenario_texts("paper-realistic"))),
    )
    assert metric_windows(main.scenario)  # the scenario's windows exist beyond 0.5 s
    tables = assert_tables_square(text, "full run")
    heads = [rows[0][0] for rows in tables]
    for first in ("figure", "channel", "source", "measure", "window", "dt (s)", "signal"):
        assert first in heads, (first, heads)
    step = tables[heads.index("dt (s)")]
    assert step[0] == ["dt (s)"] + [n.replace("|", "\\|") for n in names]
    assert "thrust (N)" in [r[0] for r in tables[heads.index("signal")]]
    assert_html_matches(page(text, title="t"), tables, "full run")


@pytest.mark.slow  # the shared reports: a quick run, a compare and a study (CI runs it)
def test_claims_table_keeps_its_columns_with_a_pipe(reports, monkeypatch):
    """A claim whose measure holds ``|`` (max|e_z|) keeps its verdict in the last column of
    report.html."""
    from quadsmc.reports import run_report
    from quadsmc.studies.claims import evaluate_claims

    main = quadsmc.Result.load(reports / "run")
    claims = evaluate_claims(main)
    assert claims
    piped = [replace(claims[0], measure="max|e_z| over [20, 30) s, m")] + claims[1:]
    monkeypatch.setattr(run_report, "evaluate_claims", lambda *a, **k: piped)
    table, _ = run_report.claims_section(main)
    rows = assert_tables_square(table, "claims")[0]
    cells = html_tables(page(table, title="t"))[0]
    assert cells[1][2] == "max|e_z| over [20, 30) s, m"
    assert cells[1][-1] == ("yes" if piped[0].holds else "no")
    assert [r[-1] for r in cells[1:]] == [r[-1].strip("*") for r in rows[2:]]


def test_compare_tables_of_diverged_runs_are_square():
    """A diverged run's message (with the ``|roll|`` of its limit) fills its row without
    shifting the columns, also when every run diverged."""
    from types import SimpleNamespace

    from quadsmc.reports.compare_report import markdown_tables

    ok = {"controller": "asotbsmc", "sweep_value": None, "status": "ok", "message": ""}
    ok |= {f"{c}.rmse": 0.1 for c in ("roll", "pitch", "yaw", "altitude")}
    ok |= {"roll.reaching_time": 0.0, "vehicle.peak_rotor_thrust": 2.0}
    bad = {"controller": "smc", "sweep_value": None, "status": "diverged"}
    bad["message"] = "|roll| exceeded its limit 3.14 at t = 0.2 s"
    for rows in ([ok, bad], [bad]):
        comp = SimpleNamespace(rows=rows, window=(0.0, 0.5), results={})
        text = markdown_tables(comp)
        tables = assert_tables_square(text, "compare")
        assert_html_matches(page(text, title="t"), tables, "compare")
        assert tables[0][-1][1] == "diverged: \\|roll\\| exceeded its limit 3.14 at t = 0.2 s"
    assert "| asotbsmc | 0.1 | never left the band |" in markdown_tables(
        SimpleNamespace(rows=[ok], window=(0.0, 0.5), results={})
    )
