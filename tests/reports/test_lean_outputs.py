"""Issue 18's lean and talkative outputs: how results are stored (precision, the signals a
comparison run keeps), the plotting library a page inlines, figure sets drawn in a worker,
the cache-load notice, and ``--quiet`` / ``--json``."""

from __future__ import annotations

import dataclasses
import io
import json

import numpy as np
import pytest

import quadsmc
from conftest import run_cli
from quadsmc.core.schema import ConfigError
from quadsmc.studies.claims import CLAIM_SIGNALS, evaluate_claims, reference_runs


@pytest.fixture(scope="module")
def short_run():
    return quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))


def test_float32_storage_keeps_seven_digits_and_loads_as_float64(short_run, tmp_path):
    short_run.save(tmp_path, formats=("npz",), precision="float32", signals={"roll", "e_roll"})
    back = quadsmc.Result.load(tmp_path)
    assert set(back.signals) == {"roll", "e_roll"}
    assert back["roll"].dtype == np.float64 and back.t.dtype == np.float64
    np.testing.assert_array_equal(back.t, short_run.t)  # time is never rounded
    np.testing.assert_allclose(back["roll"], short_run["roll"], rtol=1e-7, atol=1e-12)
    assert not np.array_equal(back["roll"], short_run["roll"])  # it was rounded
    prov = json.loads((tmp_path / "provenance.json").read_text())
    assert prov["saved_precision"] == "float32"
    assert prov["saved_signals"] == ["e_roll", "roll"]


def test_float64_storage_is_bit_exact_and_says_so(short_run, tmp_path):
    short_run.save(tmp_path, formats=("npz",))
    back = quadsmc.Result.load(tmp_path)
    assert all(np.array_equal(back[k], short_run[k]) for k in short_run.signals)
    assert back.provenance["saved_precision"] == "float64"
    assert back.provenance["saved_signals"] == "all"


def test_an_unknown_precision_is_refused_naming_the_choices(short_run, tmp_path):
    with pytest.raises(ConfigError, match="precision = 'float16': allowed are float64, float32"):
        short_run.save(tmp_path, precision="float16")
    assert not (tmp_path / "result.npz").exists()


@pytest.mark.parametrize(
    ("field", "value"), [("variant_precision", "half"), ("variant_signals", "some")]
)
def test_the_report_storage_options_are_validated(field, value):
    with pytest.raises(ConfigError, match=f"report.{field}"):
        quadsmc.load_scenario("paper", [f"report.{field}={value}"])


def test_the_claims_read_only_the_declared_signals():
    """`CLAIM_SIGNALS` is what a variant's folder keeps: its claims from those alone equal
    those of the whole run (the full horizon, so Figs. 1 and 2 are among them)."""
    s = quadsmc.load_scenario("paper").replace_controller(acceleration_source="nominal")
    r = quadsmc.simulate(s)
    ref = reference_runs(s)
    thin = dataclasses.replace(
        r, signals={k: v for k, v in r.signals.items() if k in CLAIM_SIGNALS}
    )
    full, kept = evaluate_claims(r, ref), evaluate_claims(thin, ref)
    assert len(full) == 9
    assert [(c.label, c.value, c.holds) for c in full] == [
        (c.label, c.value, c.holds) for c in kept
    ]


def test_the_realistic_comparison_reads_only_the_declared_signals():
    from quadsmc.reports.realistic import REALISTIC_SIGNALS, realistic_section

    main = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=25"]))
    real = quadsmc.simulate(quadsmc.load_scenario("paper-realistic", ["solver.t_final=25"]))
    thin = dataclasses.replace(
        real, signals={k: v for k, v in real.signals.items() if k in REALISTIC_SIGNALS}
    )
    assert realistic_section(main, thin, "realistic", "") == realistic_section(
        main, real, "realistic", ""
    )


def test_a_page_inlines_the_cartesian_bundle_only_where_it_draws_everything(monkeypatch):
    import plotly.graph_objects as go
    import plotly.offline

    from quadsmc.reports.html import plotly_js

    flat = [go.Figure(go.Scatter(y=[1, 2])), go.Figure(go.Histogram(x=[1, 2]))]
    small = plotly_js(flat)
    assert "plotly.js (cartesian - minified)" in small[:300] and len(small) < 2_000_000
    full = plotly_js([go.Figure(go.Scatter3d(x=[0], y=[0], z=[0]))])
    assert "cartesian" not in full[:300] and len(full) > 3_000_000
    # another plotly.js version than the shipped bundle's: the installed plotly's own
    monkeypatch.setattr(plotly.offline, "get_plotlyjs_version", lambda: "0.0.1")
    assert len(plotly_js(flat)) > 3_000_000


def test_a_worker_draws_the_same_figure_set(short_run, tmp_path):
    from quadsmc.reports.figure_jobs import FigureJobs

    keys = ["fig1", "fig6"]
    done = []
    with FigureJobs(workers=1) as jobs:
        wait = jobs.submit(short_run, tmp_path / "worker", keys, on_saved=done.append)
        paths = wait()
    with FigureJobs(workers=0) as jobs:
        here = jobs.submit(short_run, tmp_path / "here", keys)()
    assert (
        [p.name for p in paths]
        == [p.name for p in here]
        == [
            "fig01_altitude.png",
            "fig06_roll.png",
        ]
    )
    assert done == ["fig01_altitude", "fig06_roll"]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_a_failing_figure_in_the_worker_reaches_the_caller(short_run, tmp_path):
    from quadsmc.reports.figure_jobs import FigureJobs

    (tmp_path / "a-file").write_text("")
    with FigureJobs(workers=1) as jobs:
        wait = jobs.submit(short_run, tmp_path / "a-file" / "figures", ["fig1"])
        with pytest.raises(OSError):  # the folder cannot be made: the worker's error
            wait()


def test_the_cache_load_notice_is_said_once_and_only_without_a_compile(monkeypatch, capsys):
    from quadsmc.core.jit import COMPILE_NOTICE_ENV, _CompileNotice

    monkeypatch.setenv(COMPILE_NOTICE_ENV, "1")
    notice = _CompileNotice()
    notice.warmed(1.4, compiles_before=0)
    notice.warmed(2.0, compiles_before=0)  # only the first batch of a process counts
    err = capsys.readouterr().err
    assert err.count("loaded the compiled simulation kernels from the cache (1.4 s") == 1
    compiled = _CompileNotice()
    compiled.compiles = 3
    compiled.warmed(9.0, compiles_before=0)  # compiled meanwhile: the compile notice said it
    quiet = _CompileNotice()
    quiet.silenced = True
    quiet.warmed(9.0, compiles_before=0)
    assert capsys.readouterr().err == ""


def test_progress_grows_its_total_and_counts_each_phase():
    from quadsmc.core.progress import Progress

    out = io.StringIO()
    p = Progress(stream=out, bar=True)
    p.grow(2)
    with p.phase("two steps", steps=2) as ph:
        p.advance()
        ph.line = "two steps, one advanced"
    p.grow(1)
    p.advance()
    assert (p.done, p.total) == (3, 3)
    p.close()
    assert "two steps, one advanced (" in out.getvalue()
    silent = io.StringIO()
    q = Progress(3, stream=silent, quiet=True)
    with q.phase("x"):
        q.say("y")
    assert silent.getvalue() == ""


def test_run_quiet_says_nothing_and_json_gives_the_summary(tmp_path):
    out = tmp_path / "r"
    rc, stdout, err = run_cli(
        [
            "run",
            "paper",
            "--quick",
            "--quiet",
            "--json",
            "--set",
            "solver.t_final=1",
            "--set",
            "report.metrics_window=[0,1]",
            "--out",
            str(out),
        ]
    )
    assert rc == 0 and err == ""
    summary = json.loads(stdout)
    assert summary["command"] == "run" and summary["out"] == str(out)
    assert summary["results"][0]["status"] == "ok"
    assert summary["version"] == quadsmc.__version__
    assert (out / "report.md").is_file()


def test_run_says_each_phase_with_its_time(tmp_path):
    rc, _, err = run_cli(
        [
            "run",
            "paper",
            "--quick",
            "--set",
            "solver.t_final=1",
            "--set",
            "report.metrics_window=[0,1]",
            "--out",
            str(tmp_path / "r"),
        ]
    )
    assert rc == 0, err
    lines = err.splitlines()
    assert lines[0].startswith("paper: ok (")
    assert any(line.startswith("  result and metrics written, figures started (") for line in lines)
    assert any(
        line.startswith("  figures, claims, report.md and report.html written (") for line in lines
    )
    assert lines[-1].startswith("wrote ")


def test_compile_warms_the_cache_quietly():
    """``quadsmc compile`` (what ``make install`` ends with) runs its short simulations and,
    with ``--quiet``, says nothing; without it, a line per kernel family."""
    rc, stdout, err = run_cli(["compile", "--quiet"])
    assert (rc, stdout, err) == (0, "", "")
    rc, _, err = run_cli(["compile"])
    assert rc == 0
    lines = err.splitlines()
    assert lines[0].startswith("quadsmc: compiling the simulation kernels into ")
    assert any(line.startswith("  the lane kernel and a Monte Carlo") for line in lines)
    assert lines[-1].startswith("quadsmc: kernels ready (")
