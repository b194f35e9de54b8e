"""The documentation works offline: tools/check_docs_site.py, which ``make docs`` runs on the
built site, finds what would need the network, and mkdocs.yml asks for none of it.

The built site itself is checked by ``make docs`` (it needs the docs extra, which the test
suite does without). The browser test here (slow: a Chromium of its own; CI runs it) needs
playwright and a Chromium, and is skipped without them unless ``QUADSMC_REQUIRE_BROWSER=1``
(set by CI)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from conftest import chromium_or_skip
from conftest import load_tool as _tool

ROOT = Path(__file__).resolve().parents[1]

check = _tool("check_docs_site")

#: what the site had before it worked offline: MathJax from a CDN, Roboto from Google Fonts
ONLINE_HEAD = """<!doctype html><html><head>
<link rel="preconnect" href="https://fonts.gstatic.com" crossorigin>
<link rel="stylesheet" href="https://fonts.googleapis.com/css?family=Roboto:300,400">
<link rel="canonical" href="https://example.org/derivation/">
<link rel="stylesheet" href="../assets/stylesheets/main.css">
<link rel="icon" href="../assets/images/favicon.png">
<style>@import url("//fonts.example.org/x.css");
body { background: url(data:image/png;base64,AA) }</style>
</head><body>
<p style="background-image: url('https://example.org/a.png')">x</p>
<img src="../figures/a.png" srcset="../figures/a.png 1x, https://example.org/a@2x.png 2x">
<span class="arithmatex">\\(\\Omega\\)</span>
<div class="arithmatex">\\[ \\begin{aligned} f_1 &= 1 \\end{aligned} \\]</div>
<script src="../javascripts/mathjax.js"></script>
<script src="https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js"></script>
</body></html>
"""


def test_html_external_finds_every_fetch_that_leaves_the_site():
    found = check.html_external(ONLINE_HEAD)
    assert found == [
        "<link rel='preconnect' href> https://fonts.gstatic.com",
        "<link rel='stylesheet' href> https://fonts.googleapis.com/css?family=Roboto:300,400",
        "<style> //fonts.example.org/x.css",
        "<p style> https://example.org/a.png",
        "<img srcset> https://example.org/a@2x.png",
        "<script src> https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js",
    ]


def test_a_page_of_relative_addresses_is_clean():
    page = (
        '<link rel="stylesheet" href="assets/main.css"><script src="/js/a.js"></script>'
        '<a href="https://github.com/x">a link is not a fetch</a>'
        '<img src="data:image/png;base64,AA">'
    )
    assert check.html_external(page) == []


def test_css_external_finds_imports_and_urls():
    css = (
        '@import "https://fonts.example.org/a.css";@import url(//cdn.example.org/b.css);'
        "@font-face{src:url(fonts/local.woff2) format('woff2'),url('HTTP://x.org/f.woff')}"
        ".a{background:url(data:image/svg+xml;charset=utf-8,%3Csvg%3E)}"
    )
    assert check.css_external(css) == [
        "https://fonts.example.org/a.css",
        "//cdn.example.org/b.css",
        "HTTP://x.org/f.woff",
    ]


def test_scan_site_names_the_file(tmp_path):
    (tmp_path / "derivation").mkdir()
    (tmp_path / "index.html").write_text("<p>fine</p>")
    (tmp_path / "derivation" / "index.html").write_text(ONLINE_HEAD)
    (tmp_path / "extra.css").write_text("@import url(https://x.org/a.css);")
    problems = check.scan_site(tmp_path)
    assert len(problems) == 7
    assert problems[0].startswith("derivation/index.html: <link rel='preconnect'")
    assert problems[-1] == "extra.css: https://x.org/a.css"
    assert check.math_pages(tmp_path) == [Path("derivation/index.html")]


def test_mkdocs_config_asks_the_network_for_nothing():
    """System fonts, the MathJax that tools/docs_hooks.py ships, and no external script or
    style sheet: what the built-site check would otherwise fail on after a whole build."""
    with open(ROOT / "mkdocs.yml", encoding="utf-8") as f:
        config = yaml.safe_load(f)
    assert config["theme"]["font"] is False
    assert "tools/docs_hooks.py" in config["hooks"]
    extra = config.get("extra_javascript", []) + config.get("extra_css", [])
    assert not [u for u in extra if check._EXTERNAL.match(str(u))]
    hook = (ROOT / "tools" / "docs_hooks.py").read_text(encoding="utf-8")
    assert 'MATHJAX_DIR = "javascripts/mathjax"' in hook
    assert 'MATHJAX_URI = f"{MATHJAX_DIR}/tex-svg.js"' in hook
    assert config["extra_javascript"][-1] == "javascripts/mathjax/tex-svg.js"
    # the set-up comes first (MathJax reads window.MathJax when it loads) and is in the docs
    assert config["extra_javascript"][0] == "javascripts/mathjax.js"
    assert (ROOT / "docs" / "javascripts" / "mathjax.js").is_file()


@pytest.fixture(scope="module")
def chromium():
    return chromium_or_skip(check.find_chromium())


@pytest.mark.slow
def test_the_browser_check_fails_raw_tex_errors_and_a_mathjax_from_the_network(tmp_path, chromium):
    """Two pages, one browser. The site as it was (MathJax from a CDN): with the network
    blocked, the check sees the blocked requests and that MathJax never started. A stand-in
    MathJax that renders one formula with an error box and leaves the other raw: each is
    reported, and a missing file as an HTTP 404."""
    (tmp_path / "javascripts").mkdir()
    (tmp_path / "javascripts" / "mathjax.js").write_text("window.MathJax = {};")
    (tmp_path / "derivation").mkdir()
    (tmp_path / "derivation" / "index.html").write_text(ONLINE_HEAD)
    (tmp_path / "index.html").write_text(
        '<!doctype html><body><span class="arithmatex">\\(x\\)</span>'
        '<div class="arithmatex">\\[ \\begin{aligned} y \\end{aligned} \\]</div>'
        '<img src="missing.png"><script>'
        "const e = document.querySelector('.arithmatex');"
        'e.innerHTML = \'<mjx-container><svg width="10" height="10"></svg>'
        '<mjx-merror data-mjx-error="Undefined control sequence \\\\foo"></mjx-merror>'
        "</mjx-container>';"
        "window.MathJax = {startup: {promise: Promise.resolve()}};"
        "</script></body>"
    )
    pages = [Path("derivation/index.html"), Path("index.html")]
    problems, summary = check.render_check(tmp_path, pages, chromium, timeout_ms=2_000)
    line = "2 math elements, 1 rendered formulas (0 in the table of contents)"
    assert summary == [f"index.html (from 127.0.0.1): {line}", f"index.html (as a file): {line}"]
    for how, missing in (("from 127.0.0.1", "HTTP 404: "), ("as a file", "request failed: ")):
        cdn = "\n".join(p for p in problems if p.startswith(f"derivation/index.html ({how}): "))
        assert "MathJax did not start" in cdn
        assert "raw TeX ['\\\\(', '\\\\[', '\\\\begin{'] left in the page" in cdn
        assert "request to the network (blocked): https://cdn.jsdelivr.net/npm/mathjax@3" in cdn
        assert "request to the network (blocked): https://fonts.googleapis.com/css" in cdn
        text = "\n".join(p for p in problems if p.startswith(f"index.html ({how}): "))
        assert "raw TeX ['\\\\[', '\\\\begin{'] left in the page" in text
        assert "1 rendered formulas for 2 math elements" in text
        assert "not rendered: '\\\\[ \\\\begin{aligned}" in text
        assert "TeX error: 'Undefined control sequence \\\\foo'" in text
        assert re.search(f"{missing}[^\\n]*missing.png", text), (how, text)
