"""report.html: self-contained, interactive, and rendering in headless Chromium.

The browser tests run where Chromium is installed (``.ci/run`` installs Debian's package)
and are skipped elsewhere, unless ``QUADSMC_REQUIRE_BROWSER=1`` (set by CI), which turns a
missing browser into a failure.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil

import numpy as np
import pytest

import quadsmc
from conftest import chromium_or_skip, paper, run_cli
from quadsmc.reports.html import page
from quadsmc.reports.interactive import MAX_POINTS, channel_figure, result_figures
from quadsmc.reports.run import run_and_report

SHORT = ["solver.t_final=4", "report.metrics_window=[0.0, 4.0]"]


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """One report.html of each kind: a run, a comparison and a Monte Carlo study."""
    base = tmp_path_factory.mktemp("html")
    run_and_report(
        paper(*SHORT),
        base / "run",
        variants=False,
        steps=False,
        scipy_seconds=0,
        log=lambda *_: None,
    )
    sets = sum((["--set", s] for s in SHORT), [])
    rc, _, err = run_cli(
        ["compare", "paper", "--out", str(base / "compare"), "--controllers", "asotbsmc,pid", *sets]
    )
    assert rc == 0, err
    rc, _, err = run_cli(
        [
            "montecarlo",
            "paper",
            "--runs",
            "6",
            "--chunk",
            "3",
            "--vary",
            "plant.mass=±10%",
            "--controllers",
            "asotbsmc,pid",
            "--out",
            str(base / "mc"),
            *sets,
            "--window",
            "0:4",
        ]
    )
    assert rc == 0, err
    return {k: base / k / "report.html" for k in ("run", "compare", "mc")}


@pytest.mark.slow
@pytest.mark.parametrize("kind, n_plots", [("run", 6), ("compare", 3), ("mc", 2)])
def test_every_report_has_a_self_contained_html_twin(reports, kind, n_plots):
    html = reports[kind].read_text()
    md = (reports[kind].parent / "report.md").read_text()
    # nothing fetched from anywhere: no external scripts or styles, every image inlined
    assert not re.search(r"<script[^>]+src=", html)
    assert not re.search(r"<link[^>]+stylesheet", html)
    imgs = re.findall(r'<img[^>]*src="([^"]+)"', html)
    assert imgs == [] or all(src.startswith("data:image/png;base64,") for src in imgs)
    assert len(imgs) == md.count("![")
    assert html.count('class="plotly-graph-div"') == n_plots
    prov = json.loads(
        re.search(
            r'<script type="application/json" id="provenance">(.*?)'
            r"</script>",
            html,
            re.S,
        ).group(1)
    )
    assert prov["git_commit"] and prov["version"]
    # the report's text is there, tables as tables
    first_heading = next(line for line in md.splitlines() if line.startswith("# "))[2:]
    assert first_heading.split("`")[0].strip() in html
    assert "<table>" in html


def test_traces_are_thinned_but_keep_the_run_span():
    t = np.linspace(0.0, 30.0, 15001)
    fig = channel_figure("x", {"roll": [("a", t, np.sin(t), {})]}, {"roll": "rad"})
    x = np.asarray(fig.data[0].x)
    assert x.size <= MAX_POINTS and x[0] == 0.0 and x[-1] >= 30.0 - 30.0 * 4 / 15000


def test_channel_buttons_show_one_channel_and_all():
    r = quadsmc.simulate(paper("solver.t_final=1"))
    caption, fig = result_figures(r)[0]
    buttons = fig.layout.updatemenus[0].buttons
    assert [b.label for b in buttons] == ["all", "roll", "pitch", "yaw", "altitude"]
    alt = buttons[-1].args
    assert sum(alt[0]["visible"]) == 2  # actual and reference of altitude only
    assert alt[1]["yaxis4.domain"] == [0.0, 1.0] and alt[1]["yaxis.visible"] is False
    assert all(buttons[0].args[0]["visible"])


def test_the_inputs_plot_names_each_row_by_its_input_and_unit():
    r = quadsmc.simulate(paper("solver.t_final=1"))
    fig = dict(result_figures(r))["generalised inputs"]
    titles = [fig.layout[f"yaxis{i if i > 1 else ''}"].title.text for i in range(1, 5)]
    assert titles == ["roll_torque (N m)", "pitch_torque (N m)", "yaw_torque (N m)", "thrust (N)"]


def test_the_paper_disturbance_interval_is_shaded():
    """d_z of eq. (63) acts from 20 s to 30 s: shaded in every interactive plot; the
    rate_sine terms of eq. (62) act all along and are not."""
    r = quadsmc.simulate(paper("solver.t_final=31"))
    for _, fig in result_figures(r):
        shapes = [(s.x0, s.x1) for s in fig.layout.shapes]
        assert shapes and set(shapes) == {(20.0, 30.0)}, shapes


def test_the_page_opens_with_the_report_and_puts_the_plots_below():
    """The title, summary and claims come first; the interactive plots after them."""
    r = quadsmc.simulate(paper("solver.t_final=1"))
    text = page("# Title\n\nThe summary.\n", result_figures(r)[:1], title="t")
    body = text[text.index("<body>") :]
    assert body.index("<h1>Title</h1>") < body.index("The summary.") < body.index('id="plot-0"')


def test_a_closing_script_tag_in_provenance_cannot_break_the_page():
    text = page("hi", title="t", provenance={"command": "</script><b>x"})
    assert "</script><b>x" not in text


# ------------------------------------------------------------------ headless Chromium
def _chromium():
    for name in (
        os.environ.get("QUADSMC_CHROMIUM"),
        "chromium",
        "chromium-browser",
        "google-chrome",
    ):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@pytest.fixture(scope="module")
def browser():
    exe = chromium_or_skip(_chromium())
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, headless=True, args=["--no-sandbox"])
        yield b
        b.close()


def _open(browser, path):
    pg = browser.new_page(viewport={"width": 1200, "height": 900})
    problems = []
    pg.on(
        "console",
        lambda m: (
            problems.append(f"{m.type}: {m.text}") if m.type in ("error", "warning") else None
        ),
    )
    pg.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
    pg.goto(path.as_uri())
    pg.wait_for_function(
        "[...document.querySelectorAll('.plotly-graph-div')]"
        ".every(d => d.querySelector('.main-svg'))",
        timeout=30_000,
    )
    return pg, problems


def _not_blank(png: bytes) -> tuple:
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    ink = np.abs(img - 255).sum(axis=2) > 60  # clearly darker than the white background
    # saturated pixels: the traces (axes, text and grid are grey)
    colored = (img.max(axis=2) - img.min(axis=2)) > 60
    return float(ink.mean()), float(colored.mean())


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["run", "compare", "mc"])
def test_report_html_renders_in_headless_chromium(browser, reports, kind):
    pg, problems = _open(browser, reports[kind])
    try:
        assert problems == []
        divs = pg.query_selector_all(".plotly-graph-div")
        assert divs
        for div in divs:
            ink, colored = _not_blank(div.screenshot())
            # axes and labels, and coloured traces: not an empty white box or bare axes
            assert ink > 0.003 and colored > 0.0003, (div.get_attribute("id"), ink, colored)
            assert (
                pg.evaluate(
                    "id => document.getElementById(id).data.length", div.get_attribute("id")
                )
                > 0
            )
        assert problems == []
    finally:
        pg.close()


@pytest.mark.slow
def test_report_html_zooms_hovers_and_toggles(browser, reports):
    pg, problems = _open(browser, reports["run"])
    try:
        plot = "plot-0"
        # the plots come after the report: bring the first into the viewport
        pg.query_selector(f"#{plot}").scroll_into_view_if_needed()
        box = pg.query_selector(f"#{plot} .nsewdrag").bounding_box()
        x0, y0 = box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.5
        # hover: a value label appears
        pg.mouse.move(x0, y0)
        pg.wait_for_selector(
            f"#{plot} .hoverlayer .hovertext, #{plot} .hoverlayer .legend", timeout=5_000
        )
        # zoom: a drag narrows the time axis
        before = pg.evaluate(f"document.getElementById('{plot}')._fullLayout.xaxis.range")
        pg.mouse.down()
        pg.mouse.move(x0 + box["width"] * 0.2, y0, steps=8)
        pg.mouse.up()
        pg.wait_for_function(
            f"document.getElementById('{plot}')._fullLayout.xaxis.range[1] < {before[1]} - 1e-9",
            timeout=5_000,
        )
        after = pg.evaluate(f"document.getElementById('{plot}')._fullLayout.xaxis.range")
        assert after[1] - after[0] < 0.5 * (before[1] - before[0])
        # legend: clicking an entry hides that trace in every row
        pg.click(f"#{plot} .legend .traces >> nth=1")
        pg.wait_for_function(
            f"document.getElementById('{plot}').data[1].visible === 'legendonly'", timeout=5_000
        )
        # channel button: only the altitude row stays visible
        pg.click(f"#{plot} .updatemenu-button >> text=altitude")
        pg.wait_for_function(
            f"document.getElementById('{plot}').layout.yaxis.visible === false", timeout=5_000
        )
        vis = pg.evaluate(f"document.getElementById('{plot}').data.map(d => d.visible)")
        assert vis[-2:] == [True, True] and not any(v is True for v in vis[:-2])
        assert problems == []
    finally:
        pg.close()
