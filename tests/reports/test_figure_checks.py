"""What can be checked of every figure quadsmc draws, drawn for real: a provenance footer
that overlaps no tick label, axis labels with units, and legends that hide (almost) no data.

The paper's figure set on a paper run that includes the disturbance interval, the position
figure on a waypoint flight, the comparison figures and an animation frame.
"""

from __future__ import annotations

import numpy as np
import pytest

import quadsmc
from quadsmc.reports.figures import PAPER_FIGURES, fig_position

#: The largest share of a line's drawn points a legend may cover.
LEGEND_COVER = 0.03


def _renderer(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    fig.draw_without_rendering()
    return canvas.get_renderer()


def _footer(fig):
    return [t for t in fig.texts if "quadsmc" in t.get_text() and "commit" in t.get_text()]


def figure_problems(fig) -> list[str]:
    """Every check that fails for ``fig``, in words (empty: none)."""
    renderer = _renderer(fig)
    problems = []
    footers = _footer(fig)
    if not footers:
        problems.append("no provenance footer (quadsmc version and commit)")
    for ax in fig.axes:
        if not ax.get_visible() or not ax.lines:
            continue
        label = ax.get_ylabel()
        if getattr(ax, "name", "") != "3d" and not ("(" in label and ")" in label):
            problems.append(f"y label {label!r} gives no unit")
        (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
        ticks = [  # those drawn: within the view limits
            t.get_window_extent(renderer)
            for t, within in [(t, x0 <= t.get_position()[0] <= x1) for t in ax.get_xticklabels()]
            + [(t, y0 <= t.get_position()[1] <= y1) for t in ax.get_yticklabels()]
            if within and t.get_visible() and t.get_text()
        ]
        for foot in footers:
            box = foot.get_window_extent(renderer)
            if any(box.overlaps(t) for t in ticks):
                problems.append("the footer overlaps a tick label")
        legend = ax.get_legend()
        if legend is None:
            continue
        box = legend.get_window_extent(renderer)
        for line in ax.lines:
            xy = line.get_xydata()
            if len(xy) < 20 or not line.get_visible():
                continue
            pts = ax.transData.transform(xy[np.isfinite(xy).all(axis=1)])
            inside = (
                (pts[:, 0] > box.x0)
                & (pts[:, 0] < box.x1)
                & (pts[:, 1] > box.y0)
                & (pts[:, 1] < box.y1)
            )
            if inside.mean() > LEGEND_COVER:
                problems.append(
                    f"the legend of {ax.get_title() or label!r} covers "
                    f"{100 * inside.mean():.0f} % of {line.get_label()!r}"
                )
    return problems


@pytest.fixture(scope="module")
def paper_run():
    # to 32 s: the roll sinusoid, the disturbance interval (20-30 s) and its end
    return quadsmc.simulate(
        quadsmc.load_scenario("paper", ["solver.t_final=32", "report.metrics_window=[0,32]"])
    )


@pytest.mark.parametrize("key", list(PAPER_FIGURES))
def test_every_paper_figure_passes_the_checks(paper_run, key):
    fn, stem, _ = PAPER_FIGURES[key]
    assert figure_problems(fn(paper_run)) == [], stem


def test_the_position_figure_of_a_waypoint_flight_passes_the_checks():
    r = quadsmc.simulate(quadsmc.load_scenario("waypoints"))
    fig = fig_position(r)
    assert figure_problems(fig) == []
    top = fig.axes[0]
    assert [t.get_text() for t in top.get_legend().get_texts()][:3] == [
        "reference path",
        "waypoints",
        "flown path",
    ]


def test_the_position_figure_says_how_far_the_paper_run_drifts(paper_run):
    fig = fig_position(paper_run)
    note = " ".join(t.get_text() for ax in fig.axes for t in ax.texts)
    drift = float(np.max(np.hypot(paper_run["x"] - paper_run["x"][0], paper_run["y"])))
    assert "no position loop" in note and f"{drift:.3g} m" in note


def test_the_comparison_figures_pass_the_checks():
    from quadsmc.reports.compare_figures import (
        fig_control_zoom,
        fig_metric_bars,
        fig_overlay,
        overlay_groups,
    )
    from quadsmc.studies.comparison import compare

    s = quadsmc.load_scenario("paper", ["solver.t_final=8", "report.metrics_window=[0,8]"])
    comp = compare(s, ["asotbsmc", "pid", "smc"])
    for fig in (fig_overlay(comp, "roll"), fig_control_zoom(comp), fig_metric_bars(comp)):
        assert figure_problems(fig) == []
    # a dozen controllers: two columns, each read against the proposed controller
    groups = overlay_groups(
        ["asotbsmc", "asotbsmc_fixed_gain", "asotbsmc_linear", "pid", "smc", "backstepping", "x"]
    )
    assert [h for h, _ in groups] == ["proposed and ablations", "baselines"]
    assert groups[1][1][0] == "asotbsmc"


def test_an_animation_frame_keeps_its_footer_clear_of_the_ticks(tmp_path):
    from quadsmc.reports.animate import _Scene

    r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=2"]))
    scene = _Scene(r)
    scene.draw(r.t.size // 2)
    assert figure_problems(scene.fig) == []
