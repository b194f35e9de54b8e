"""The comparison harness: `quadsmc compare`, its files, determinism and bad input."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import quadsmc
from conftest import run_cli
from quadsmc.studies.comparison import compare, controller_names, parse_controllers, verdict

SHORT = ["solver.t_final=4", "report.metrics_window=[0.0, 4.0]"]


def _csv(path):
    """Rows of a comparison's metrics.csv (its first line is the provenance comment)."""
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# made by quadsmc") and "commit" in lines[0]
    return list(csv.DictReader(lines[1:]))


@pytest.fixture(scope="module")
def compare_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    rc, _, err = run_cli(
        [
            "compare",
            "paper",
            "--out",
            str(out),
            "--controllers",
            "asotbsmc,pid,smc,super_twisting,asotbsmc_fixed_gain",
            *sum((["--set", s] for s in SHORT), []),
        ]
    )
    assert rc == 0, err
    return out


def test_compare_writes_table_figures_and_report(compare_dir):
    for name in (
        "metrics.csv",
        "table.md",
        "metrics.json",
        "report.md",
        "figures/overlay_altitude.png",
        "figures/control_zoom.png",
        "figures/metric_bars.png",
    ):
        assert (compare_dir / name).is_file(), name
    rows = _csv(compare_dir / "metrics.csv")
    assert [r["controller"] for r in rows] == [
        "asotbsmc",
        "pid",
        "smc",
        "super_twisting",
        "asotbsmc_fixed_gain",
    ]
    assert all(r["status"] == "ok" for r in rows)
    # the CSV holds numbers that agree with a direct run of the same scenario
    direct = quadsmc.simulate(
        quadsmc.load_scenario("paper", SHORT).with_controller({"kind": "pid"})
    )
    m = quadsmc.channel_metrics(direct, (0.0, 4.0))
    assert float(rows[1]["altitude.rmse"]) == pytest.approx(m["altitude"]["rmse"], rel=1e-12)
    report = (compare_dir / "report.md").read_text()
    assert "Ranking per metric" in report
    for name in ("pid", "smc", "super_twisting"):
        assert f"- **{name}**: the proposed controller is" in report
    meta = json.loads((compare_dir / "metrics.json").read_text())
    assert meta["provenance"]["git_commit"] and meta["seed"] == 0
    assert {r["controller"] for r in meta["runs"]} == {r["controller"] for r in rows}
    assert meta["runs"][0]["scenario"]["controller"]["kind"] == "asotbsmc"


def test_comparison_is_deterministic():
    """Two comparisons of the same scenario and seed give identical metric rows."""
    s = quadsmc.load_scenario("paper", SHORT)
    a = compare(s, ("asotbsmc", "adaptive_smc", "smc_boundary_layer"))
    b = compare(s, ("asotbsmc", "adaptive_smc", "smc_boundary_layer"))
    assert a.rows == b.rows or all(
        ra.keys() == rb.keys()
        and all(
            ra[k] == rb[k] or (isinstance(ra[k], float) and np.isnan(ra[k]) and np.isnan(rb[k]))
            for k in ra
        )
        for ra, rb in zip(a.rows, b.rows)
    )


@pytest.mark.slow
def test_sweep_runs_every_controller_at_every_value(tmp_path):
    rc, _, err = run_cli(
        [
            "compare",
            "paper",
            "--out",
            str(tmp_path),
            "--controllers",
            "asotbsmc,smc_boundary_layer",
            "--sweep",
            "disturbance.3.amplitude=0,20",
            "--set",
            "solver.t_final=25",
            "--window",
            "20:25",
        ]
    )
    assert rc == 0, err
    rows = _csv(tmp_path / "metrics.csv")
    assert [(r["controller"], r["sweep_value"]) for r in rows] == [
        ("asotbsmc", "0"),
        ("asotbsmc", "20"),
        ("smc_boundary_layer", "0"),
        ("smc_boundary_layer", "20"),
    ]
    # the disturbance shows: every controller tracks altitude worse at 20 than at 0
    alt = {(r["controller"], r["sweep_value"]): float(r["altitude.rmse"]) for r in rows}
    for name in ("asotbsmc", "smc_boundary_layer"):
        assert alt[(name, "20")] > 2 * alt[(name, "0")]
    assert (tmp_path / "figures" / "sweep.png").is_file()
    html = (tmp_path / "report.html").read_text()
    assert html.count('class="plotly-graph-div"') == 1 and "against disturbance.3.amplitude" in html


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--controllers", "pid,nosuch"], "unknown controller 'nosuch': valid controllers are"),
        (["--controllers", "pid,pid"], "names a controller twice"),
        (["--sweep", "disturbance.3.amplitude"], "FIELD=V1,V2"),
        (["--sweep", "disturbance.3.amplitude=0,x"], "disturbance.3.amplitude"),
        (["--set", "solver.dt=-1"], "solver.dt"),
        (["--controllers", ","], "names no controller"),
        (["--sweep", "controller.eta=1,2"], "cannot be swept"),
        (["--window", "50:60"], "must lie within the run"),
        (["--gains", "/nonexistent/gains.toml"], "does not exist"),
    ],
)
def test_compare_bad_input_fails_before_any_work(tmp_path, argv, expected):
    out = tmp_path / "never"
    rc, _, err = run_cli(["compare", "paper", "--out", str(out), *argv])
    assert rc == 2
    assert expected in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_every_entry_is_listed():
    rc, out, _ = run_cli(["controllers"])
    assert rc == 0
    assert [line.split()[0] for line in out.strip().splitlines()] == list(controller_names())
    assert parse_controllers(None) == controller_names()


def test_verdict_words():
    assert verdict(1.0, 2.0) == "better"
    assert verdict(2.0, 1.0) == "worse"
    assert verdict(1.0, 1.05) == "equal"
    assert verdict(float("nan"), 1.0) == "n/a"


# ----------------------------------------------------------------- scenarios and run
def test_evaluation_scenarios_extend_the_paper():
    paper = quadsmc.load_scenario("paper")
    calm = quadsmc.load_scenario("no_disturbance")
    assert calm.disturbances == () and calm.reference == paper.reference
    assert calm.controller == paper.controller and calm.solver == paper.solver
    heavy = quadsmc.load_scenario("model_error_plus30")
    assert heavy.plant.mass == pytest.approx(1.3 * paper.plant.mass)
    assert heavy.plant.inertia_z == pytest.approx(1.3 * paper.plant.inertia_z)
    assert heavy.model == paper.plant  # the controllers keep the nominal design model
    step = quadsmc.load_scenario("roll_torque_step")
    assert step.disturbances[:4] == paper.disturbances
    assert step.disturbances[4].kind == "step" and step.disturbances[4].channel == "roll"


def test_extends_cycle_and_relative_paths(tmp_path):
    (tmp_path / "a.toml").write_text('extends = "b.toml"\nname = "a"\n')
    (tmp_path / "b.toml").write_text('extends = "a.toml"\n')
    with pytest.raises(quadsmc.ConfigError, match="extends itself"):
        quadsmc.load_scenario(str(tmp_path / "a.toml"))
    (tmp_path / "c.toml").write_text('extends = "paper"\nname = "c"\n[solver]\ndt = 5e-4\n')
    (tmp_path / "d.toml").write_text('extends = "c.toml"\n[controller]\neta = [1, 1, 1, 1]\n')
    d = quadsmc.load_scenario(str(tmp_path / "d.toml"))
    assert d.name == "c" and d.solver.dt == 5e-4 and d.controller.eta == (1, 1, 1, 1)
    assert d.controller.alpha == quadsmc.load_scenario("paper").controller.alpha


def test_run_with_another_controller_writes_only_its_figures(tmp_path):
    rc, _, err = run_cli(
        [
            "run",
            "paper",
            "--out",
            str(tmp_path),
            "--controller",
            "pid",
            "--quick",
            "--set",
            "solver.t_final=3",
        ]
    )
    assert rc == 0, err
    figs = {p.stem for p in (tmp_path / "figures").iterdir()}
    assert "fig01_altitude" in figs and "fig02_k_hat_altitude" not in figs
    assert "sigma" not in " ".join(figs)
    report = (tmp_path / "report.md").read_text()
    assert "controller: `pid`" in report
    assert "k_hat_i(0)" not in report  # the paper controller's assumptions are left out
    assert "roll sinusoid" in report  # the scenario's own are kept


def test_switching_kind_by_override_says_how_to_switch_controllers():
    with pytest.raises(quadsmc.ConfigError, match="--controller NAME"):
        quadsmc.load_scenario("paper", ["controller.kind=smc"])


def test_compare_gains_files_are_checked(tmp_path):
    from quadsmc.studies.tuning import load_gains  # noqa: F401  (the format `tune` writes)

    good = tmp_path / "smc.toml"
    good.write_text('[controller]\nkind = "smc"\nslope = [3.0, 3.0, 3.0, 3.0]\n')
    bad = tmp_path / "bad.toml"
    bad.write_text('[controller]\nkind = "smc"\nslop = [3.0, 3.0, 3.0, 3.0]\n')
    out = tmp_path / "out"
    rc, _, err = run_cli(["compare", "paper", "--out", str(out), "--gains", str(bad)])
    assert rc == 2 and "allowed fields of [controller] are boundary_layer" in err
    rc, _, err = run_cli(
        ["compare", "paper", "--out", str(out), "--controllers", "pid", "--gains", str(good)]
    )
    assert rc == 2 and "not among the compared controllers" in err
    rc, _, err = run_cli(
        [
            "compare",
            "paper",
            "--out",
            str(out),
            "--controllers",
            "smc",
            "--gains",
            str(good),
            "--gains",
            str(good),
        ]
    )
    assert rc == 2 and "second gains file" in err
    assert not out.exists()
    rc, _, err = run_cli(
        [
            "compare",
            "paper",
            "--out",
            str(out),
            "--controllers",
            "smc",
            "--gains",
            str(good),
            *sum((["--set", s] for s in SHORT), []),
        ]
    )
    assert rc == 0, err
    meta = json.loads((out / "metrics.json").read_text())
    assert meta["runs"][0]["scenario"]["controller"]["slope"] == [3.0] * 4
    assert meta["runs"][0]["gains_source"] == "gains file"


@pytest.mark.slow
def test_compare_files_are_identical_across_runs(tmp_path):
    """Determinism of the files themselves: two CLI runs of the same comparison write the
    same metrics table (CSV after its provenance line, and the Markdown tables)."""
    outs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        rc, _, err = run_cli(
            [
                "compare",
                "paper",
                "--out",
                str(out),
                "--controllers",
                "asotbsmc,super_twisting,adaptive_smc",
                *sum((["--set", s] for s in SHORT), []),
            ]
        )
        assert rc == 0, err
        outs.append(out)
    csvs = [(o / "metrics.csv").read_text().splitlines()[1:] for o in outs]
    assert csvs[0] == csvs[1]
    tables = [(o / "table.md").read_text().split("\n", 2)[2] for o in outs]
    assert tables[0] == tables[1]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["roll_torque_step", "model_error_plus30", "model_error_minus30"])
def test_every_controller_runs_on_the_evaluation_scenarios(name):
    """Each evaluation scenario (first 25 s) runs under every entry; the proposed controller
    and every baseline with shipped gains stay bounded."""
    comp = compare(quadsmc.load_scenario(name, ["solver.t_final=25"]))
    bad = [r["controller"] for r in comp.rows if r["status"] != "ok"]
    assert not bad, bad
