"""The figures module: every figure builds from a short paper run, saves as a real PNG,
and degenerate results (one sample, none, NaN, diverged) give a figure, not an error."""

from dataclasses import replace

import numpy as np
import pytest

import quadsmc
from quadsmc.reports import figures
from quadsmc.reports.figures import PAPER_FIGURES, save_figure


@pytest.fixture(scope="module")
def result():
    r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=25"]))
    assert r.ok
    return r


@pytest.fixture(scope="module")
def tiny():
    r = quadsmc.simulate(
        quadsmc.load_scenario("paper", ["solver.t_final=0.004", "solver.save_every=2"])
    )
    return r


def _truncate(r, n, status=None):
    out = replace(r, t=r.t[:n], signals={k: v[:n] for k, v in r.signals.items()})
    if status is not None:
        out = replace(out, status=status, message=f"{status}: truncated for the test")
    return out


def _labelled(fig):
    axes = fig.get_axes()
    assert axes, "figure has no axes"
    assert any(ax.get_xlabel() and ax.get_ylabel() for ax in axes)
    titles = [ax.get_title(loc) for ax in axes for loc in ("center", "left", "right")]
    assert any(titles)
    assert any("commit" in t.get_text() for t in fig.texts), "no provenance footer"


def test_registry_order_and_keys():
    keys = list(PAPER_FIGURES)
    assert keys[:8] == [f"fig{i}" for i in range(1, 9)]
    for fn, stem, caption in PAPER_FIGURES.values():
        assert callable(fn) and stem and caption
    stems = [stem for _, stem, _ in PAPER_FIGURES.values()]
    assert len(set(stems)) == len(stems)
    for i in range(1, 9):
        assert PAPER_FIGURES[f"fig{i}"][2].startswith(f"Fig. {i}")


@pytest.mark.parametrize("key", list(PAPER_FIGURES))
def test_every_figure_builds(result, key):
    fn, _stem, _caption = PAPER_FIGURES[key]
    fig = fn(result)
    _labelled(fig)
    if key.startswith("fig"):
        assert f"Fig. {key[3:]}" in fig.get_axes()[0].get_title()
    for ax in fig.get_axes():
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), dtype=float)
            assert np.all(np.isfinite(y)), f"{key}: NaN plotted"


def test_save_png(result, tmp_path):
    fn, stem, _ = PAPER_FIGURES["fig1"]
    path = save_figure(fn(result), tmp_path / f"{stem}.png")
    assert path.is_file()
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 10_000
    assert not list(tmp_path.glob("*.part")), "temporary file left behind"


def test_save_svg_and_bad_suffix(result, tmp_path):
    fig = figures.fig_thrust(result)
    path = save_figure(fig, tmp_path / "thrust.svg")
    assert path.read_text().lstrip().startswith("<?xml")
    with pytest.raises(ValueError):
        save_figure(fig, tmp_path / "thrust.xyz")


def test_disturbance_interval(result):
    ((t0, t1),) = figures.disturbance_intervals(result)
    assert t0 == pytest.approx(20.0, abs=0.01)
    assert t1 == pytest.approx(25.0, abs=0.01)  # this run stops at 25 s


def test_negative_thrust_fraction(result):
    frac = figures.negative_thrust_fraction(result)
    assert 0.0 < frac < 1.0  # erratum E17: the paper's run asks for negative thrust


def test_source_comparison_and_step_study(result, tiny):
    fig = figures.fig_source_comparison({"measured": result, "nominal": tiny})
    _labelled(fig)
    fig = figures.fig_step_study(
        [4e-3, 2e-3, 1e-3],
        {"altitude": [1e-3, 2.5e-4, 6.25e-5], "roll": [1e-4, np.nan, 0.0]},
        scenario=result.scenario,
    )
    _labelled(fig)
    ax = fig.get_axes()[0]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    assert any("slope 2.00" in t.get_text() for t in ax.get_legend().get_texts())
    # nothing usable: a note, no error
    _labelled(figures.fig_step_study([], {}))


def test_one_sample_result(tiny):
    one = _truncate(tiny, 1)
    assert one.t.size == 1
    for fn, _stem, _ in PAPER_FIGURES.values():
        _labelled(fn(one))
    _labelled(figures.fig_source_comparison({"measured": one}))


def test_empty_nan_and_diverged_results(result, tiny, tmp_path):
    empty = _truncate(tiny, 0, status="diverged")
    nan = replace(
        result,
        signals={**result.signals, "altitude": np.where(result.t > 10, np.nan, result["altitude"])},
    )
    diverged = _truncate(result, result.t.size // 2, status="diverged")
    for r in (empty, nan, diverged, tiny):
        for fn, _stem, _ in PAPER_FIGURES.values():
            fig = fn(r)
            _labelled(fig)
            for ax in fig.get_axes():
                for line in ax.get_lines():
                    assert np.all(np.isfinite(np.asarray(line.get_ydata(), float)))
    save_figure(figures.fig_altitude(empty), tmp_path / "empty.png")
    assert (tmp_path / "empty.png").stat().st_size > 0


def test_saved_png_carries_provenance(tmp_path):
    """Every output records what made it: a paper figure's PNG text chunks hold the
    scenario name, seed, version, commit and the full parameters."""
    import json

    from PIL import Image

    import quadsmc
    from quadsmc.reports.figures import save_paper_figures

    r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=1"]))
    path = save_paper_figures(r, tmp_path, keys=["fig1"])[0]
    meta = json.loads(Image.open(path).text["Description"])
    assert meta["scenario"] == "paper" and meta["seed"] == 0
    assert meta["version"] == quadsmc.__version__ and meta["git_commit"]
    assert meta["parameters"]["controller"]["alpha"] == [10.0, 2.0, 2.0, 3.0]
