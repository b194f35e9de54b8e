"""Scenarios, validation, the command line, results on disk and the metrics.

Bad input (issue item 9) is rejected before any work with exit code 2 and one line naming
the field and the allowed range; a diverged run exits 3 and still leaves a clean result;
outputs are written atomically; metrics are pure functions checked on synthetic signals.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import quadsmc
from conftest import CHANNELS, paper, run_cli
from quadsmc import ConfigError, Result
from quadsmc.metrics.formulas import METRICS, channel_metrics, tracking_metrics
from quadsmc.sim.result import atomic_write
from quadsmc.studies.claims import chattering_ratio

QUICK_PAPER = ["run", "paper", "--quick"]


# ------------------------------------------------------------------ scenario overrides
def test_overrides_reach_the_right_field():
    """Dotted overrides (issue item 9, scenario module), e.g. d_z of eq. (63) switched off:
    list entries by index, one number for all four channels of a vec4, bare words as
    strings; nothing else changes."""
    base = paper()
    s = paper(
        "disturbance.3.amplitude=0",
        "controller.gamma=0.7",
        "controller.acceleration_source=nominal",
        "reference.2.amplitude=0.1",
        "solver.dt=5e-4",
    )
    assert s.disturbances[3].amplitude == 0.0 and base.disturbances[3].amplitude == 20.0
    assert [d.amplitude for d in s.disturbances[:3]] == [1.0, 1.0, 1.0]
    assert s.controller.gamma == (0.7, 0.7, 0.7, 0.7)
    assert s.controller.acceleration_source == "nominal"
    assert s.reference[2].amplitude == 0.1 and s.reference[0].amplitude == 10.0
    assert s.solver.dt == 5e-4 and s.solver.t_final == base.solver.t_final
    assert s.controller.beta == base.controller.beta


def test_paper_scenario_matches_section_5():
    """paper.toml carries the Section 5 gains (the gains of Section 5), Table 1 plant, the initial
    attitude 0.1 rad and eqs. (62)-(63)."""
    s = paper()
    c = s.controller
    assert c.beta == (2, 2, 2, 20) and c.gamma == (0.6,) * 4
    assert c.eta == (20, 2, 2, 20) and c.alpha == (10, 2, 2, 3)
    assert c.b1 == (1,) * 4 and c.b2 == (1,) * 4
    assert s.plant == quadsmc.PAPER_2015 and s.plant.mass == 0.65
    assert s.initial[:4] == (0.1, 0.1, 0.1, 0.0)
    assert [(d.channel, d.kind) for d in s.disturbances] == [
        ("roll", "rate_sine"),
        ("pitch", "rate_sine"),
        ("yaw", "rate_sine"),
        ("altitude", "sinusoid"),
    ]
    dz = s.disturbances[3]
    assert (dz.amplitude, dz.angular_frequency, dz.t_start, dz.t_end) == (20, 1, 20, 30)


@pytest.mark.parametrize(
    "override, field, allowed",
    [
        ("controller.gamma=1.2", "controller.gamma", "(0.5, 1)"),
        ("controller.adaptation_rate=1.0", "controller.adaptation_rate", "(0, 1)"),
        ("plant.mass=-1", "plant.mass", "(0, inf)"),
        ("solver.dt=0", "solver.dt", "(0, inf)"),
        ("solver.attitude_limit=2", "solver.attitude_limit", "(0, 1.5708]"),
    ],
)
def test_config_error_names_field_and_range(override, field, allowed):
    """Every value is validated in one place (issue item 9): ConfigError names the
    field, the offending value and the allowed range."""
    with pytest.raises(ConfigError) as exc:
        paper(override)
    msg = str(exc.value)
    assert field in msg and allowed in msg and override.split("=")[1] in msg


def test_t_final_must_exceed_t_start():
    """Issue item 9, a cross-field check: solver.t_final > solver.t_start."""
    with pytest.raises(ConfigError, match="solver.t_final"):
        paper("solver.t_start=5", "solver.t_final=5")


# --------------------------------------------------------------------- 14. bad CLI input
def _bad_toml(tmp_path, text, name="bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


BAD_RUN = [
    (["--set", "controller.gamma=1.2"], ["controller.gamma", "1.2", "(0.5, 1)"]),
    (["--set", "plant.mass=-1"], ["plant.mass", "-1", "(0, inf)"]),
    (["--set", "solver.dt=0"], ["solver.dt", "(0, inf)"]),
    (["--set", "solver.dt=-1e-3"], ["solver.dt", "(0, inf)"]),
    (["--set", "controller.foo=1"], ["controller.foo", "allowed fields", "gamma"]),
    (["--set", "foo.bar=1"], ["'foo'", "allowed top-level fields", "controller"]),
    (["--set", "solver.dt=abc"], ["solver.dt", "wrong type", "(0, inf)"]),
    (["--set", "solver.save_every=1.5"], ["solver.save_every", "wrong type", "[1, inf)"]),
    (["--set", "controller.use_adaptation=1"], ["controller.use_adaptation", "true or false"]),
    (["--set", "controller.alpha=[1,2]"], ["controller.alpha", "four numbers"]),
    (["--set", "solverdt"], ["solverdt", "FIELD=VALUE"]),
    (["--set", "disturbance.9.amplitude=1"], ["disturbance.9", "out of range", "4"]),
    (
        ["--set", "controller.acceleration_source=guessed"],
        ["controller.acceleration_source", "'measured'", "'nominal'", "'estimated'"],
    ),
]


def _assert_one_error_line(err, needles):
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got: {err!r}"
    assert lines[0].startswith("quadsmc: error: ")
    for n in needles:
        assert n in lines[0], f"{n!r} missing from {lines[0]!r}"


@pytest.mark.parametrize("extra, needles", BAD_RUN, ids=[" ".join(a) for a, _ in BAD_RUN])
def test_run_rejects_bad_input_before_any_work(tmp_path, extra, needles):
    """Issue item 9: a bad --set gives exit code 2, exactly one line on stderr naming the
    field and what is allowed, and no output directory (validation precedes all work)."""
    out = tmp_path / "out"
    rc, stdout, err = run_cli(QUICK_PAPER + ["--out", str(out)] + extra)
    assert rc == 2
    _assert_one_error_line(err, needles)
    assert not out.exists()
    assert stdout == ""


@pytest.mark.parametrize(
    "text, needles",
    [
        (None, ["missing.toml", "does not exist"]),
        ("name = 'x'\n[contoller]\nalpha = 1\n", ["'contoller'", "allowed top-level fields"]),
        ("[controller]\ngamma = 'steep'\n", ["controller.gamma", "four numbers"]),
        ("[solver]\ndt = = 1\n", ["not valid TOML"]),
        (
            "[[reference]]\nchannel = 'roll'\nkind = 'smooth_step'\namplitude = 1.0\n",
            ["reference.0.duration", "> 0"],
        ),
    ],
    ids=["missing-file", "unknown-section", "wrong-type", "bad-toml", "cross-field"],
)
def test_run_rejects_bad_scenario_file(tmp_path, text, needles):
    """Scenario files go through the same validation as --set (issue item 9): exit 2,
    one line naming the field (or the file), no output directory."""
    path = str(tmp_path / "missing.toml") if text is None else _bad_toml(tmp_path, text)
    out = tmp_path / "out"
    rc, _, err = run_cli(["run", path, "--out", str(out), "--quick"])
    assert rc == 2
    _assert_one_error_line(err, needles)
    assert not out.exists()


def test_unknown_builtin_scenario(tmp_path):
    """Issue item 9: an unknown scenario name is bad input (exit 2) and the message lists
    the built-in ones."""
    rc, _, err = run_cli(["run", "no_such_scenario", "--out", str(tmp_path / "o")])
    assert rc == 2
    _assert_one_error_line(err, ["no_such_scenario", "paper"])
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ saved-result fixture
@pytest.fixture(scope="module")
def saved(tmp_path_factory, paper_result):
    """The paper run saved with Result.save (npz, csv, mat, scenario.toml, provenance)."""
    out = tmp_path_factory.mktemp("saved")
    written = paper_result.save(out)
    return out, written


@pytest.mark.parametrize(
    "window, needles",
    [
        ("30:20", ["--window", "T0 must be smaller than T1"]),
        ("abc", ["--window", "T0:T1"]),
        ("1:2:3", ["--window", "T0:T1"]),
        ("20:", ["--window", "T0:T1"]),
        ("100:200", ["window", "fewer than two samples", "0 to 40"]),
    ],
)
def test_metrics_rejects_bad_window(saved, window, needles):
    """Issue item 9: quadsmc metrics --window T0:T1 is validated: exit 2, one line saying what is
    wrong and what is allowed, nothing on stdout."""
    rc, stdout, err = run_cli(["metrics", str(saved[0]), "--window", window])
    assert rc == 2 and stdout == ""
    _assert_one_error_line(err, needles)


def test_metrics_on_a_folder_without_result(tmp_path):
    """Issue item 9: a folder without result.npz is bad input (exit 2), not a traceback."""
    rc, _, err = run_cli(["metrics", str(tmp_path)])
    assert rc == 2
    _assert_one_error_line(err, ["result.npz"])


# ------------------------------------------------------------------------ 15. divergence
LOW_LIPSCHITZ = [
    "--set",
    "controller.acceleration_source=estimated",
    "--set",
    "controller.differentiator_lipschitz=[1,1,1,1]",
]
DIVERGED_LINE = re.compile(r"\|(\w+)\| exceeded its limit \S+ at t = ([0-9.]+) s")


@pytest.fixture(scope="module")
def diverged_run(tmp_path_factory):
    """A run that truly diverges: the robust exact differentiator (acceleration_source
    = estimated, derivation §6.3) with a Lipschitz constant L = 1, far below the real
    |x_2i''| (hundreds of rad/s^3 while sigma reaches 0), so the estimate lags, the
    controller acts on a wrong acceleration and the attitude runs away (about 6 s).
    The first 10 s of the paper scenario."""
    out = tmp_path_factory.mktemp("diverged") / "run"
    rc, stdout, err = run_cli(
        QUICK_PAPER
        + ["--out", str(out), "--set", "solver.t_final=10", "--format", "npz,csv"]
        + LOW_LIPSCHITZ
    )
    return rc, stdout, err, out


def test_divergence_exit_code_and_message(diverged_run):
    """Issue item 9: a diverged run exits with 3 and one error line naming the state that left its
    limit and the time (engine.simulate docstring)."""
    rc, _, err, out = diverged_run
    assert rc == 3
    errors = [l for l in err.splitlines() if l.startswith("quadsmc: error:")]
    assert len(errors) == 1 and err.strip().splitlines()[-1] == errors[0]
    m = DIVERGED_LINE.search(errors[0])
    assert m, errors[0]
    state, t_fail = m.group(1), float(m.group(2))
    assert state in quadsmc.vehicle.paper_model.STATE_NAMES + quadsmc.ASOTBSMC.state_labels
    assert 0.0 < t_fail < 10.0
    r = Result.load(out)
    assert r.status == "diverged" and state in r.message
    assert r.t[-1] <= t_fail


def test_divergence_leaves_a_clean_result(diverged_run):
    """After truncation at the failure no signal holds NaN or inf, in result.npz and in
    result.csv, and every paper figure was still drawn."""
    _, _, _, out = diverged_run
    with np.load(out / "result.npz") as data:
        for k in data.files:
            if not k.startswith("__"):
                assert np.all(np.isfinite(data[k])), k
    df = pd.read_csv(out / "result.csv")
    assert len(df) > 100
    assert np.isfinite(df.to_numpy(dtype=float)).all()
    from quadsmc.reports.figures import PAPER_FIGURES

    for _, stem, _ in PAPER_FIGURES.values():
        assert (out / "figures" / f"{stem}.png").is_file(), stem
    assert "diverged" in (out / "report.md").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("extra", [LOW_LIPSCHITZ], ids=["estimated-L1-40s"])
def test_divergence_of_the_full_paper_horizon(tmp_path, extra):
    """Issue item 9: the same divergence over the paper's full 40 s, before the metric
    windows of 10-30 s and 20-30 s end, still exits 3 with figures, metrics.json (windows
    cut to the run) and report.md written."""
    out = tmp_path / "run"
    rc, _, err = run_cli(QUICK_PAPER + ["--out", str(out)] + extra)
    assert rc == 3, err
    assert DIVERGED_LINE.search(err.strip().splitlines()[-1])
    assert (out / "figures" / "fig01_altitude.png").is_file()
    assert (out / "metrics.json").is_file()
    assert (out / "report.md").is_file()
    windows = json.loads((out / "metrics.json").read_text())["windows"]
    t_end = Result.load(out).t[-1]
    assert all(t1 <= t_end + 1e-9 for _, t1 in windows.values())


def test_initial_state_beyond_its_limit_is_bad_input(tmp_path):
    """Validation before work: an initial roll of 0.1 rad above solver.attitude_limit =
    0.05 rad is rejected (exit 2, one line naming initial.roll and the limit), not reported
    as a divergence after one step."""
    out = tmp_path / "run"
    rc, _, err = run_cli(QUICK_PAPER + ["--out", str(out), "--set", "solver.attitude_limit=0.05"])
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "initial.roll" in lines[0] and "attitude_limit" in lines[0]
    assert not out.exists()


# ------------------------------------------------------------------- 16. atomic output
def test_atomic_write_failure_leaves_nothing(tmp_path):
    """Issue item 9 (no half-written output), results.atomic_write: when the writer raises,
    no file exists under the final name and no temporary file is left behind; the exception
    propagates."""
    target = tmp_path / "sub" / "result.npz"

    def broken(tmp):
        Path(tmp).write_bytes(b"half a file")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_write(target, broken)
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


def test_atomic_write_replaces_only_on_success(tmp_path):
    """Issue item 9 (atomic output): an existing file keeps its old content when the writer
    fails, and is replaced (never visible half-written under its name) when the writer
    succeeds."""
    target = tmp_path / "metrics.json"
    target.write_text("old")

    def broken(tmp):
        Path(tmp).write_text("new but incomplete")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, broken)
    assert target.read_text() == "old"

    seen = []

    def good(tmp):
        assert Path(tmp) != target
        Path(tmp).write_text("new")
        seen.append(target.read_text())  # the final name still shows the old content

    atomic_write(target, good)
    assert seen == ["old"]
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask, "mkstemp's 0600 kept"


# ------------------------------------------------------------ 17. metrics/show/scenarios
def _same(a, b):
    if a is None or b is None or (isinstance(b, float) and math.isnan(b)):
        return (a is None or math.isnan(a)) and (b is None or math.isnan(b))
    return a == pytest.approx(b, rel=1e-12, abs=0.0)


def test_metrics_command_prints_channel_metrics(saved, paper_result):
    """quadsmc metrics DIR --window 20:30 (the d_z interval of eq. 63) prints {channel:
    {metric: value}} as JSON for roll, pitch, yaw, altitude with rmse, iae, ise, itae,
    max_abs_error, control_energy, control_tv (and the rest of METRICS), equal to
    channel_metrics of the loaded result and of the result in memory; NaN is printed as
    null."""
    rc, stdout, err = run_cli(["metrics", str(saved[0]), "--window", "20:30"])
    assert rc == 0, err
    data = json.loads(stdout)
    assert set(data) == set(CHANNELS)
    loaded = channel_metrics(Result.load(saved[0]), (20.0, 30.0))
    direct = channel_metrics(paper_result, (20.0, 30.0))
    for c in CHANNELS:
        for m in ("rmse", "iae", "ise", "itae", "max_abs_error", "control_energy", "control_tv"):
            assert m in data[c]
        assert set(data[c]) == set(METRICS)
        for m in METRICS:
            assert _same(data[c][m], loaded[c][m]), (c, m)
            assert _same(data[c][m], direct[c][m]), (c, m)
    assert 0 < data["altitude"]["rmse"] <= 0.05


def test_metrics_default_window_is_whole_run(saved, paper_result):
    """Without --window the whole run (Section 5's 0-40 s) is measured."""
    rc, stdout, _ = run_cli(["metrics", str(saved[0])])
    assert rc == 0
    data = json.loads(stdout)
    whole = channel_metrics(paper_result)
    assert _same(data["roll"]["iae"], whole["roll"]["iae"])


def test_scenarios_lists_paper():
    """quadsmc scenarios lists every built-in scenario with its description (Section 5's
    `paper` among them, erratum E15)."""
    rc, stdout, _ = run_cli(["scenarios"])
    assert rc == 0
    names = [line.split()[0] for line in stdout.splitlines() if line.strip()]
    assert "paper" in names
    assert set(names) == set(quadsmc.builtin_scenarios())


def test_show_round_trips(tmp_path):
    """quadsmc show paper --set solver.dt=5e-4 prints the complete configuration as TOML,
    defaults included, which loads back to an equal Scenario (with the override)."""
    rc, stdout, _ = run_cli(["show", "paper", "--set", "solver.dt=5e-4"])
    assert rc == 0
    path = tmp_path / "shown.toml"
    path.write_text(stdout)
    back = quadsmc.load_scenario(str(path))
    assert back == paper("solver.dt=5e-4")
    assert back.solver.dt == 5e-4
    assert back != paper()
    assert "adaptation_threshold" in stdout  # a default made explicit


@pytest.mark.parametrize("sub", [[], ["run"], ["metrics"], ["scenarios"], ["show"]])
def test_help_exits_zero(sub, capsys):
    """Issue item 9: every subcommand's --help prints usage and exits 0."""
    from quadsmc.cli import main

    with pytest.raises(SystemExit) as exc:
        main(sub + ["--help"])
    assert exc.value.code == 0
    assert "usage:" in capsys.readouterr().out


def test_console_script_and_module_entry_point():
    """Issue item 9: the installed console script `quadsmc` (next to the interpreter) and
    `python -m quadsmc.cli` both work as processes: version, scenario list, exit codes."""
    script = shutil.which("quadsmc", path=os.path.dirname(sys.executable))
    cmds = [[sys.executable, "-m", "quadsmc.cli"]]
    if script:
        cmds.append([script])
    for cmd in cmds:
        p = subprocess.run(cmd + ["--version"], capture_output=True, text=True, timeout=120)
        assert p.returncode == 0 and p.stdout.strip() == quadsmc.__version__
    p = subprocess.run(cmds[-1] + ["scenarios"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "paper" in p.stdout
    p = subprocess.run(
        cmds[-1] + ["show", "paper", "--set", "controller.gamma=2"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2
    assert p.stderr.strip().startswith("quadsmc: error: controller.gamma")


# --------------------------------------------------------------- 18. result round trip
def test_save_load_preserves_every_signal(saved, paper_result):
    """Results on disk (issue "Done when"), Result.save / Result.load: every signal, the
    times, status and scenario come back bit for bit (NPZ), and save reports every file it
    wrote."""
    out, written = saved
    assert {p.name for p in written} >= {
        "result.npz",
        "result.csv",
        "result.mat",
        "scenario.toml",
        "provenance.json",
    }
    assert all(Path(p).is_file() for p in written)
    back = Result.load(out)
    assert back.names == paper_result.names
    np.testing.assert_array_equal(back.t, paper_result.t)
    for name in paper_result.names:
        np.testing.assert_array_equal(back[name], paper_result[name], err_msg=name)
    assert back.status == paper_result.status
    assert back.scenario == paper_result.scenario
    assert back.provenance["git_commit"] == paper_result.provenance["git_commit"]


def test_to_pandas_and_csv(saved, paper_result):
    """Results on disk (issue "Done when"): to_pandas has one column per signal, indexed by
    t; result.csv holds the same table to its 9 significant digits."""
    df = paper_result.to_pandas()
    assert list(df.columns) == paper_result.names
    assert df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), paper_result.t)
    np.testing.assert_array_equal(df["altitude"].to_numpy(), paper_result["altitude"])
    csv = pd.read_csv(saved[0] / "result.csv", index_col="t")
    assert list(csv.columns) == paper_result.names
    np.testing.assert_allclose(
        csv["altitude"].to_numpy(), paper_result["altitude"], rtol=1e-8, atol=1e-12
    )


def test_mat_file_loads_with_scipy(saved, paper_result):
    """Results on disk (issue "Done when"): result.mat loads with scipy.io.loadmat and
    holds the same altitude (Fig. 1's signal) and times."""
    from scipy.io import loadmat

    mat = loadmat(saved[0] / "result.mat")
    np.testing.assert_array_equal(np.ravel(mat["altitude"]), paper_result["altitude"])
    np.testing.assert_array_equal(np.ravel(mat["t"]), paper_result.t)
    assert str(np.ravel(mat["status"])[0]) == "ok"


# ------------------------------------------------------------------------ 19. metrics
def test_tracking_metrics_constant_error():
    """The metrics behind the Fig. 1 claim (RMSE while d_z of eq. 63 acts): for a
    constant error e on [0, T]: rmse = |e|, iae = |e| T, ise = e^2 T,
    itae = |e| T^2 / 2, max_abs_error = |e| (trapezoidal rule, exact for these), and a
    constant u gives control_energy = u^2 T and zero total variation."""
    T, e = 4.0, -0.3
    t = np.linspace(0.0, T, 401)
    r = np.full_like(t, 2.0)
    m = tracking_metrics(t, r + e, r, np.full_like(t, 1.5))
    assert m["rmse"] == pytest.approx(abs(e), rel=1e-12)
    assert m["iae"] == pytest.approx(abs(e) * T, rel=1e-12)
    assert m["ise"] == pytest.approx(e * e * T, rel=1e-12)
    assert m["itae"] == pytest.approx(abs(e) * T * T / 2, rel=1e-12)
    assert m["max_abs_error"] == pytest.approx(abs(e), rel=1e-15)
    assert m["control_energy"] == pytest.approx(1.5**2 * T, rel=1e-12)
    assert m["control_tv"] == 0.0
    shifted = tracking_metrics(t + 10.0, r + e, r, np.ones_like(t))
    assert shifted["itae"] == pytest.approx(m["itae"], rel=1e-9), "itae: time from window start"


def test_tracking_metrics_first_order_response():
    """Settling time and overshoot (reported per channel for Figs. 1, 5, 6): a
    first-order response to a unit set-point, y = 1 - exp(-t/tau): no overshoot, and
    the 2 % settling time is tau ln 50 (within one sample)."""
    tau = 0.5
    t = np.linspace(0.0, 6.0, 6001)
    y = 1.0 - np.exp(-t / tau)
    m = tracking_metrics(t, y, np.ones_like(t), np.zeros_like(t))
    assert m["overshoot"] == 0.0
    assert m["settling_time"] == pytest.approx(tau * math.log(50.0), abs=2 * (t[1] - t[0]))


def test_tracking_metrics_second_order_overshoot():
    """Overshoot as for the climb of Section 5 (a reference step): an underdamped step
    response (damping zeta, natural frequency wn) tracking a
    reference step 0 -> 1: the overshoot is 100 exp(-zeta pi / sqrt(1 - zeta^2)) %
    (within 0.1 %), and the 2 % settling time lies within half a damped period
    pi / w_d before the time T_env = ln(50 / sqrt(1 - zeta^2)) / (zeta wn) at which the
    error's envelope enters the band (the last excursion outside the band is a peak, and
    peaks are pi / w_d apart)."""
    z, wn = 0.3, 4.0
    t = np.linspace(0.0, 8.0, 80001)
    wd = wn * math.sqrt(1 - z * z)
    y = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))
    r = np.ones_like(t)
    r[0] = 0.0
    m = tracking_metrics(t, y, r, np.zeros_like(t))
    assert m["overshoot"] == pytest.approx(
        100 * math.exp(-z * math.pi / math.sqrt(1 - z * z)), abs=0.1
    )
    envelope = math.log(50.0 / math.sqrt(1 - z * z)) / (z * wn)
    assert envelope - math.pi / wd <= m["settling_time"] <= envelope


def test_tracking_metrics_never_settles():
    """Settling time (Figs. 1, 5, 6 metrics): an error that stays outside the band to the
    end has no settling time (NaN)."""
    t = np.linspace(0.0, 1.0, 101)
    m = tracking_metrics(t, 1.0 + t, np.ones_like(t), np.zeros_like(t))
    assert math.isnan(m["settling_time"])


def test_chattering_ratio():
    """claims.chattering_ratio: RMS of what a 25 ms moving average removes, over the input's
    range. A smooth 0.25 Hz sine gives ~0 (< 1e-4); adding a square wave of amplitude
    a = 1 % of the range toggling every sample gives ~a / range = 0.01 (the moving
    average of odd length n leaves a/n of it): 100 times the smooth input's."""
    t = np.arange(0.0, 20.0, 2e-3)
    u = 3.0 + 2.0 * np.sin(2 * np.pi * 0.25 * t)
    rng_u = float(np.ptp(u))
    smooth = chattering_ratio(t, u, rng_u)
    assert 0.0 <= smooth < 1e-4
    a = 0.01 * rng_u
    square = a * np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)
    noisy = chattering_ratio(t, u + square, rng_u)
    assert noisy == pytest.approx(a / rng_u, rel=0.1)
    assert noisy > 100 * smooth


def test_readme_robustness_example_changes_only_the_vehicle():
    """The README's `simulate_batch` example with ``plant.mass={m}`` is a robustness study:
    a change of the true vehicle never moves the controller's design model (an override of
    ``plant.*`` writes the plant out as ``[model]`` first), so the lighter and heavier
    vehicles track differently from the nominal one while every design model stays 0.65 kg;
    ``model.*`` moves the belief, and a TOML file that extends another and changes its
    ``[plant]`` changes the vehicle only, likewise."""
    import pathlib
    import tempfile

    from quadsmc.scenario.model import describe_mismatch

    scenario = quadsmc.load_scenario(
        "paper", ["controller.acceleration_source=estimated", "solver.t_final=25"]
    )
    results = quadsmc.simulate_batch(
        [scenario.with_overrides([f"plant.mass={m}"]) for m in (0.55, 0.65, 0.75)]
    )
    assert [r.scenario.plant.mass for r in results] == [0.55, 0.65, 0.75]
    assert [r.scenario.model.mass for r in results] == [0.65, 0.65, 0.65]
    rmse = [quadsmc.channel_metrics(r, (20.0, 25.0))["altitude"]["rmse"] for r in results]
    assert abs(rmse[0] / rmse[1] - 1) > 1e-3 and abs(rmse[2] / rmse[1] - 1) > 1e-3, rmse
    assert "mass 0.55 kg (model 0.65 kg" in describe_mismatch(results[0].scenario)
    both = scenario.with_overrides(["plant.mass=0.8", "model.mass=0.8"])
    assert both.model.mass == both.plant.mass == 0.8
    with tempfile.TemporaryDirectory() as d:
        path = pathlib.Path(d) / "heavy.toml"
        path.write_text('extends = "paper"\n[plant]\nmass = 0.8\n')
        heavy = quadsmc.load_scenario(str(path))
    assert heavy.plant.mass == 0.8 and heavy.model.mass == 0.65


@pytest.mark.slow
def test_run_with_a_heavier_vehicle_says_so(tmp_path):
    """`quadsmc run paper --set plant.mass=0.8` changes only the true vehicle, and its report
    says so in numbers."""
    from conftest import run_cli

    out = tmp_path / "heavy"
    rc, _, err = run_cli(
        [
            "run",
            "paper",
            "--out",
            str(out),
            "--quick",
            "--set",
            "plant.mass=0.8",
            "--set",
            "solver.t_final=2",
        ]
    )
    assert rc == 0, err
    text = (out / "report.md").read_text()
    assert (
        "vehicle differs from the controller's design model: mass 0.8 kg (model 0.65 kg, "
        "+23.1 %)" in text
    )
    back = quadsmc.Result.load(out)
    assert back.scenario.model.mass == 0.65 and back.scenario.plant.mass == 0.8


def test_a_partial_design_model_does_not_follow_the_vehicle():
    """A ``[model]`` that names some fields takes the others from the plant; a later change
    of the vehicle must not move those either (the model is written out in full first)."""
    s = quadsmc.load_scenario("paper", ["model.mass=0.7"])
    changed = s.with_overrides(["plant.inertia_x=0.01"])
    assert changed.plant.inertia_x == 0.01
    assert changed.model.inertia_x == 0.0075 and changed.model.mass == 0.7


def test_a_run_writes_npz_unless_asked_for_more(tmp_path):
    """``--format``: the compact NPZ by default; CSV and MAT on request, and an earlier
    run's CSV removed when the rerun does not write one; a wrong name is one line."""
    from conftest import run_cli

    out = tmp_path / "r"
    base = ["run", "paper", "--quick", "--set", "solver.t_final=0.2", "--out", str(out)]
    assert run_cli(base + ["--format", "csv"])[0] == 0
    assert (out / "result.csv").is_file() and (out / "result.npz").is_file()
    assert "`result.npz`, `result.csv`;" in (out / "report.md").read_text()
    assert run_cli(base)[0] == 0
    assert not (out / "result.csv").exists() and (out / "result.npz").is_file()
    rc, _, err = run_cli(base + ["--format", "xlsx"])
    assert rc == 2 and "the formats are npz, csv, mat" in err
