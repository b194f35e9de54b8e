"""Gain tuning (quadsmc.studies.tuning): search space, cost, resumable study, gains files, CLI."""

from __future__ import annotations

import argparse
import math
import socket
import subprocess
import sys

import optuna
import pytest
from optuna.trial import TrialState

import quadsmc
from quadsmc.controllers import ASOTBSMC, PID
from quadsmc.core.schema import check
from quadsmc.scenario.model import ConfigError
from quadsmc.studies import tuning
from quadsmc.studies.tuning import load_gains, search_space, tune

#: The tuning scenario cut to 5 s (every channel's command has started by 2.5 s).
SHORT = ["solver.t_final=5"]
BASELINE_COST = 1.0 + tuning.ENERGY_WEIGHT + tuning.CHATTERING_WEIGHT


@pytest.fixture(scope="module")
def short():
    return quadsmc.load_scenario("tuning", SHORT)


def _sqlite(tmp_path, name="study"):
    return f"sqlite:///{tmp_path / name}.db"


def _complete(study):
    return study.get_trials(states=(TrialState.COMPLETE,))


@pytest.fixture(scope="module")
def fresh(short, tmp_path_factory):
    """PID tuned for 16 trials (two batches of 8) on a fresh SQLite storage."""
    storage = _sqlite(tmp_path_factory.mktemp("fresh"))
    return tune("pid", short, 16, storage=storage, seed=0, progress=False)


# ------------------------------------------------------------------ search space
def test_pid_search_space_has_12_dimensions_around_the_defaults_within_bounds():
    space = search_space("pid")
    assert len(space) == 12
    pid = PID()
    assert {d.field for d in space.values()} == {"proportional", "integral", "derivative"}
    for name, d in space.items():
        field, channel = name.split(".")
        assert (d.field, quadsmc.vehicle.paper_model.CHANNELS[d.index]) == (field, channel)
        default = getattr(pid, field)[d.index]
        assert (
            d.log and d.low == pytest.approx(default / 10) and d.high == pytest.approx(default * 10)
        )
        for v in (d.low, d.high):
            check(name, v, PID.specs[field])  # raises if outside the spec's range


def test_derived_space_clips_to_open_bounds_and_skips_zero_defaults_inert_and_options():
    space = search_space("asotbsmc")
    fields = {d.field for d in space.values()}
    # gamma in (0.5, 1) and adaptation_rate in (0, 1): default*10 is clipped inside the
    # open upper bound, and every end passes validation.
    for name, d in space.items():
        spec = ASOTBSMC.specs[d.field]
        check(name, d.low, spec)
        check(name, d.high, spec)
        assert d.low < d.high
    assert space["gamma.roll"].low > 0.5 and space["gamma.roll"].high < 1.0
    assert space["adaptation_rate.yaw"].high < 1.0
    assert "lyapunov_bound" not in fields  # default 0: no scale to search around
    assert "lyapunov_gamma" not in fields  # reaches only a diagnostic, never the run
    assert not fields & {"adaptation_law", "use_adaptation", "norm_epsilon"}  # not vec4 gains
    assert {"alpha", "eta", "beta", "gamma", "b1", "b2"} <= fields


def test_declared_tuning_space_is_used_and_checked(monkeypatch):
    monkeypatch.setattr(
        PID, "tuning_space", {"proportional": (1.0, 100.0, "linear")}, raising=False
    )
    space = search_space("pid")
    assert list(space) == [f"proportional.{c}" for c in quadsmc.vehicle.paper_model.CHANNELS]
    assert all((d.low, d.high, d.log) == (1.0, 100.0, False) for d in space.values())
    monkeypatch.setattr(PID, "tuning_space", {"integral": (-1.0, 5.0, "linear")})
    with pytest.raises(ConfigError, match="integral"):
        search_space("pid")


def test_search_space_restriction_and_errors_name_the_valid_options():
    assert {d.field for d in search_space("pid", ["integral"]).values()} == {"integral"}
    with pytest.raises(ConfigError, match="tunable fields are proportional, integral, derivative"):
        search_space("pid", ["kp"])
    with pytest.raises(ConfigError, match="tunable fields are"):
        search_space("pid", ["reference_feedforward"])  # a bool option
    with pytest.raises(ConfigError, match="registered controllers are .*asotbsmc.*pid"):
        search_space("lqr")


# ------------------------------------------------------------------ tuning scenario
def test_tuning_scenario_differs_from_paper_and_default_pid_holds():
    s = quadsmc.load_scenario("tuning")
    paper = quadsmc.load_scenario("paper")
    assert s.solver.t_final == 20.0 != paper.solver.t_final
    assert s.initial != paper.initial
    assert not set(s.reference) & set(paper.reference)
    assert set(s.disturbances) != set(paper.disturbances)
    assert s.controller == PID()
    for kind in ("pid", "asotbsmc"):
        r = quadsmc.simulate(s.with_controller({"kind": kind}))
        assert r.status == "ok", (kind, r.message)


def test_prepare_scenario_keeps_a_matching_controller_table_else_defaults():
    assert tuning.prepare_scenario("paper", "pid").controller == PID()
    s = tuning.prepare_scenario("paper", "pid", ["controller.integral=8"])
    assert s.controller.integral == (8.0,) * 4
    assert (
        tuning.prepare_scenario("paper", "asotbsmc").controller
        == quadsmc.load_scenario("paper").controller
    )
    with pytest.raises(ConfigError, match="registered controllers"):
        tuning.prepare_scenario("paper", "nope")


# ------------------------------------------------------------------ study
def test_baseline_is_trial_0_and_the_best_is_no_worse(fresh, short):
    r = fresh
    assert (r.n_complete, r.n_new, r.n_failed) == (16, 16, 0)
    t0 = r.study.trials[0]
    assert t0.user_attrs["baseline"] is True and t0.state == TrialState.COMPLETE
    pid = PID()
    assert t0.params == {k: getattr(pid, d.field)[d.index] for k, d in r.space.items()}
    assert t0.value == pytest.approx(BASELINE_COST, rel=1e-12)
    assert r.baseline_cost == t0.value
    assert r.best_cost <= r.baseline_cost
    assert all(math.isfinite(t.value) for t in r.study.trials)
    # The table written out is the one that scored best_cost.
    res = quadsmc.simulate(short.with_controller(r.table))
    cost = tuning._Cost(quadsmc.simulate(short), r.energy_weight, r.chattering_weight)
    assert cost(res)[0] == pytest.approx(r.best_cost, rel=1e-12)


def test_same_seed_fresh_storage_gives_the_same_best_gains(fresh, short):
    again = tune("pid", short, 16, seed=0, progress=False)  # in memory this time
    assert again.best_params == fresh.best_params
    assert again.best_cost == fresh.best_cost
    other = tune("pid", short, 2, seed=1, progress=False)
    assert other.study.trials[1].params != fresh.study.trials[1].params


def test_resume_runs_only_the_missing_trials(short, tmp_path):
    storage = _sqlite(tmp_path)
    first = tune("pid", short, 8, storage=storage, progress=False)
    assert (first.n_complete, first.n_new) == (8, 8)
    before = [t.params for t in _complete(first.study)]
    second = tune("pid", short, 16, storage=storage, progress=False)
    assert (second.n_complete, second.n_new) == (16, 8)
    study = optuna.load_study(study_name=second.study_name, storage=storage)
    done = _complete(study)
    assert len(done) == 16
    assert [t.params for t in done[:8]] == before  # the first 8 are kept, not redone
    third = tune("pid", short, 16, storage=storage, progress=False)
    assert (third.n_complete, third.n_new) == (16, 0)
    assert third.best_params == second.best_params
    with pytest.raises(ConfigError, match="energy_weight"):
        tune("pid", short, 16, storage=storage, energy_weight=0.5, progress=False)


def test_a_trial_asked_but_never_told_is_failed_and_requeued(short, tmp_path):
    storage = _sqlite(tmp_path)
    first = tune("pid", short, 4, storage=storage, batch=4, progress=False)
    study = optuna.load_study(study_name=first.study_name, storage=storage)
    orphan = study.ask()  # a process killed between ask and tell leaves this RUNNING
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    ).stdout.strip()
    orphan.set_user_attr("worker", f"{socket.gethostname()}:{dead}")  # as tune names it
    params = {k: orphan.suggest_float(k, d.low, d.high, log=d.log) for k, d in first.space.items()}
    resumed = tune("pid", short, 6, storage=storage, batch=4, progress=False)
    assert (resumed.n_complete, resumed.n_new, resumed.n_failed) == (6, 2, 1)
    trials = optuna.load_study(study_name=first.study_name, storage=storage).trials
    assert trials[orphan.number].state == TrialState.FAIL
    redo = [t for t in trials if t.user_attrs.get("requeued_from") == orphan.number]
    assert len(redo) == 1 and redo[0].state == TrialState.COMPLETE
    assert redo[0].params == params
    assert not [t for t in trials if t.state == TrialState.RUNNING]


def test_keyboard_interrupt_mid_batch_leaves_a_resumable_study(short, tmp_path, monkeypatch):
    storage = _sqlite(tmp_path)
    real = tuning._run_batch
    calls = []

    def interrupted(scenarios):
        calls.append(len(scenarios))
        if len(calls) == 3:  # baseline, batch 1, then Ctrl-C during batch 2
            raise KeyboardInterrupt
        return real(scenarios)

    monkeypatch.setattr(tuning, "_run_batch", interrupted)
    with pytest.raises(KeyboardInterrupt):
        tune("pid", short, 16, storage=storage, progress=False)
    monkeypatch.setattr(tuning, "_run_batch", real)
    name = "pid-tuning-seed0"
    study = optuna.load_study(study_name=name, storage=storage)
    states = [t.state for t in study.trials]
    assert states.count(TrialState.COMPLETE) == 8 and states.count(TrialState.FAIL) == 8
    assert TrialState.RUNNING not in states
    resumed = tune("pid", short, 16, storage=storage, progress=False)
    assert (resumed.n_complete, resumed.n_new) == (16, 8)
    redone = {t.user_attrs.get("requeued_from") for t in _complete(resumed.study)[8:]}
    assert redone == set(range(8, 16))  # the interrupted points, evaluated after all


def test_diverged_trials_get_a_finite_penalty_and_are_recorded(short, monkeypatch):
    # RK4 at dt = 1e-3 is unstable for derivative gains of 1e4 and more.
    monkeypatch.setattr(PID, "tuning_space", {"derivative": (1e4, 1e5, "log")}, raising=False)
    r = tune("pid", short, 3, batch=3, progress=False)
    baseline, *wild = r.study.trials
    assert baseline.user_attrs["status"] == "ok"
    for t in wild:
        assert t.user_attrs["status"] == "diverged" and "exceeded" in t.user_attrs["message"]
        assert tuning.DIVERGED_COST < t.value < 2 * tuning.DIVERGED_COST
    assert r.n_diverged == 2 and r.best_trial == 0


# ------------------------------------------------------------------ gains files
def test_gains_file_round_trips_and_applies_to_any_scenario(fresh, tmp_path):
    path = fresh.write(tmp_path / "pid.toml")
    table = load_gains(path)
    assert table == fresh.table and table["kind"] == "pid"
    assert set(table) == {"kind", "proportional", "integral", "derivative"}
    s = quadsmc.load_scenario("paper").with_controller(table)
    assert s.controller == PID(**{k: tuple(v) for k, v in table.items() if k != "kind"})
    meta = tuning.tomllib.loads(path.read_text())["tuning"]
    assert (meta["scenario"], meta["budget"], meta["seed"]) == ("tuning", 16, 0)
    assert meta["best_cost"] == fresh.best_cost and "ITAE" in meta["cost"]
    assert meta["git_commit"] and meta["quadsmc_version"] == quadsmc.__version__


@pytest.mark.parametrize(
    "text, message",
    [
        (None, "does not exist"),
        ("[controller\nkind = 'pid'", "not valid TOML"),
        ("[tuning]\nseed = 0\n", "no \\[controller\\] table .*asotbsmc, backstepping.*pid"),
        ("[controller]\nproportional = 1.0\n", "has no kind: expected one of .*asotbsmc.*pid"),
        ("[controller]\nkind = 'lqr'\n", "'asotbsmc', 'pid'"),
        (
            "[controller]\nkind = 'pid'\nkp = [1, 1, 1, 1]\n",
            "unknown field controller.kp: allowed fields of \\[controller\\] are derivative, "
            "gravity_feedforward, integral, proportional",
        ),
        ("[controller]\nkind = 'pid'\nproportional = [1, 1, -1, 1]\n", "outside the allowed"),
        ("[controller]\nkind = 'pid'\n[extra]\n", "allowed tables are"),
    ],
)
def test_load_gains_rejects_bad_files_naming_the_valid_options(tmp_path, text, message):
    path = tmp_path / "gains.toml"
    if text is not None:
        path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_gains(path)


# ------------------------------------------------------------------ command line
def _parser():
    p = argparse.ArgumentParser(prog="quadsmc")
    tuning.add_parser(p.add_subparsers(dest="command"))
    return p


def test_cli_tune_writes_gains_and_resumes(tmp_path, capsys):
    out = tmp_path / "g.toml"
    argv = [
        "tune",
        "pid",
        "--budget",
        "4",
        "--batch",
        "2",
        "--out",
        str(out),
        "--set",
        "solver.t_final=2",
        "--no-progress",
        "--fields",
        "proportional,derivative",
    ]
    assert tuning.run_cli(_parser().parse_args(argv)) == 0
    assert out.is_file() and (tmp_path / "g.db").is_file()
    assert set(load_gains(out)) == {"kind", "proportional", "derivative"}
    assert "4 complete trials (4 new" in capsys.readouterr().out
    argv[3] = "6"
    assert tuning.run_cli(_parser().parse_args(argv)) == 0
    assert "6 complete trials (2 new" in capsys.readouterr().out
    with pytest.raises(ConfigError, match="tunable fields are"):
        tuning.run_cli(_parser().parse_args(argv[:-2] + ["--fields", "kp"]))
    with pytest.raises(ConfigError, match="registered controllers"):
        tuning.run_cli(_parser().parse_args(["tune", "lqr", "--budget", "1"]))


def test_cli_tune_help_documents_the_options(capsys):
    with pytest.raises(SystemExit):
        _parser().parse_args(["tune", "--help"])
    text = capsys.readouterr().out
    for opt in (
        "--scenario",
        "--budget",
        "--out",
        "--storage",
        "--study-name",
        "--seed",
        "--batch",
        "--fields",
        "--set",
        "ITAE",
    ):
        assert opt in text
