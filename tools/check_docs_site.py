"""The built documentation site works offline: it loads nothing from the network, and its
formulas render with the network cut off.

``make docs`` runs it on ``out/site`` after ``mkdocs build --strict``::

    python tools/check_docs_site.py [SITE] [--screenshots DIR]

Two checks, each printing what it found and failing the run on any problem:

1. Every HTML page (its ``<script src>``, ``<link href>``, ``<img>``/``<iframe>``/... sources,
   inline ``<style>`` and ``style=``) and every CSS file (``@import``, ``url(...)``) refers to
   no ``http(s)://`` or ``//host`` address: scripts, styles and fonts all come with the site.
2. Headless Chromium opens every page with math (pymdownx.arithmatex's elements) from a
   server on 127.0.0.1 and as a file (``file://``, as the README's ``open out/site/index.html``
   does), with every other address blocked, and waits for MathJax: each math
   element holds a rendered ``mjx-container`` (an SVG with a size), no TeX error box
   (``mjx-merror``) and no raw ``\\(``, ``\\[`` or ``\\begin{`` is left in the page's text
   (the table of contents included), no request left the machine or failed, and the console
   shows no error.

The browser check needs playwright (the test extra) and a Chromium on PATH (``.ci/run``
installs Debian's). Without them it is skipped with a line saying so, unless
``QUADSMC_REQUIRE_BROWSER=1`` (set by CI), which makes their absence a failure.
"""

from __future__ import annotations

import argparse
import functools
import os
import re
import shutil
import sys
import threading
from html.parser import HTMLParser
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import urlsplit

ROOT = Path(__file__).resolve().parents[1]

#: an address that leaves the site: a scheme's http(s) or a protocol-relative //host
_EXTERNAL = re.compile(r"^\s*(?:https?:)?//", re.IGNORECASE)
#: CSS that loads something: @import "x", @import url(x), url(x)
_CSS_LOADS = re.compile(
    r"""@import\s+(?:url\(\s*)?['"]?([^'")\s;]+)|url\(\s*['"]?([^'")\s]+)""", re.IGNORECASE
)
#: attributes that make the browser fetch something, by tag
_FETCHING = {
    "script": ("src",),
    "img": ("src", "srcset"),
    "iframe": ("src",),
    "source": ("src", "srcset"),
    "video": ("src", "poster"),
    "audio": ("src",),
    "track": ("src",),
    "embed": ("src",),
    "object": ("data",),
    "input": ("src",),
}
#: <link rel=...> values that only name a page and fetch nothing
_LINK_NAMES_ONLY = {"canonical", "alternate", "author", "license", "me", "next", "prev", "help"}
#: what is left of a formula that MathJax did not typeset
RAW_TEX = ("\\(", "\\[", "\\begin{")


def css_external(css: str) -> list[str]:
    """The external addresses that a style sheet loads (``@import``, ``url(...)``)."""
    found = []
    for m in _CSS_LOADS.finditer(css):
        url = m.group(1) or m.group(2)
        if _EXTERNAL.match(url):
            found.append(url)
    return found


class _References(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.found: list[str] = []
        self._in_style = False

    def _url(self, what: str, value: str | None):
        if not value:
            return
        # a srcset lists "url 1x, url 2x"
        urls = (
            [p.split()[0] for p in value.split(",") if p.split()] if "srcset" in what else [value]
        )
        self.found += [f"{what} {url.strip()}" for url in urls if _EXTERNAL.match(url)]

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "link":
            rels = set((a.get("rel") or "").lower().split())
            if not rels or not rels <= _LINK_NAMES_ONLY:
                self._url(f"<link rel={a.get('rel')!r} href>", a.get("href"))
        for name in _FETCHING.get(tag, ()):
            self._url(f"<{tag} {name}>", a.get(name))
        if a.get("style"):
            self.found += [f"<{tag} style> {u}" for u in css_external(a["style"])]
        self._in_style = tag == "style"

    def handle_endtag(self, tag):
        if tag == "style":
            self._in_style = False

    def handle_data(self, data):
        if self._in_style:
            self.found += [f"<style> {u}" for u in css_external(data)]


def html_external(html: str) -> list[str]:
    """The external addresses that a page makes the browser fetch (scripts, styles, fonts,
    images, frames), each as ``"<tag attr> url"``."""
    parser = _References()
    parser.feed(html)
    parser.close()
    return parser.found


def scan_site(site: Path) -> list[str]:
    """Every external reference in the site's HTML pages and CSS files, with its file."""
    problems = []
    for path in sorted(site.rglob("*")):
        if path.suffix not in (".html", ".css"):
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        found = html_external(text) if path.suffix == ".html" else css_external(text)
        problems += [f"{path.relative_to(site)}: {f}" for f in found]
    return problems


def math_pages(site: Path) -> list[Path]:
    """The pages with formulas (arithmatex's elements), relative to the site."""
    return [
        p.relative_to(site)
        for p in sorted(site.rglob("*.html"))
        if 'class="arithmatex"' in p.read_text(encoding="utf-8", errors="replace")
    ]


def find_chromium() -> str | None:
    for name in (os.environ.get("QUADSMC_CHROMIUM"), "chromium", "chromium-browser"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


class _Quiet(SimpleHTTPRequestHandler):
    def log_message(self, format, *args):
        pass


#: run in the page (once MathJax has typeset it, where it started): what a reader would see
_INSPECT = r"""
async (started) => {
  if (started) await MathJax.startup.promise;
  const math = [...document.querySelectorAll('.arithmatex')];
  const unrendered = math.filter(e => {
    const c = e.querySelector('mjx-container svg');
    return !c || !(c.getBoundingClientRect().width > 0);
  }).map(e => e.textContent.slice(0, 80));
  const body = document.body.cloneNode(true);
  body.querySelectorAll('script, style').forEach(e => e.remove());
  const toc = [...document.querySelectorAll('.md-nav--secondary .md-ellipsis')];
  return {
    math: math.length,
    containers: document.querySelectorAll('mjx-container').length,
    unrendered: unrendered,
    errors: [...document.querySelectorAll('mjx-merror, [data-mjx-error]')]
      .map(e => e.getAttribute('data-mjx-error') || e.textContent.slice(0, 80)),
    text: body.textContent,
    tocMath: toc.filter(e => e.querySelector('mjx-container')).length,
  };
}
"""


def render_check(
    site: Path,
    pages: list[Path],
    chromium: str,
    screenshots: Path | None = None,
    timeout_ms: float = 30_000,
) -> tuple[list[str], list[str]]:
    """Open each page in headless Chromium from a server on 127.0.0.1 and as a file, every
    other address blocked, and check that its math rendered (MathJax started within `timeout_ms`).
    Returns (problems, one summary line for each page whose MathJax started)."""
    from playwright.sync_api import sync_playwright

    handler = functools.partial(_Quiet, directory=str(site))
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    origin = f"http://127.0.0.1:{server.server_address[1]}"
    problems: list[str] = []
    summary: list[str] = []
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=chromium, headless=True, args=["--no-sandbox"]
            )
            context = browser.new_context(viewport={"width": 1400, "height": 900})
            left: list[str] = []

            def route(r):
                u = urlsplit(r.request.url)
                if f"{u.scheme}://{u.netloc}" == origin or u.scheme in ("file", "data", "blob"):
                    r.continue_()
                else:
                    left.append(r.request.url)
                    r.abort("internetdisconnected")

            context.route("**/*", route)
            for rel, how in [(rel, how) for rel in pages for how in ("http", "file")]:
                label = f"{rel} ({'from 127.0.0.1' if how == 'http' else 'as a file'})"
                page_problems: list[str] = []
                left.clear()
                pg = context.new_page()
                pg.on(
                    "console",
                    lambda m, out=page_problems: (
                        out.append(f"console {m.type}: {m.text}") if m.type == "error" else None
                    ),
                )
                pg.on("pageerror", lambda e, out=page_problems: out.append(f"page error: {e}"))
                pg.on(
                    "requestfailed",
                    lambda r, out=page_problems: (
                        None
                        if r.url in left
                        else out.append(f"request failed: {r.url} ({r.failure})")
                    ),
                )
                pg.on(
                    "response",
                    lambda r, out=page_problems: (
                        out.append(f"HTTP {r.status}: {r.url}") if r.status >= 400 else None
                    ),
                )
                url = (
                    f"{origin}/{rel.as_posix()}"
                    if how == "http"
                    else (site / rel).resolve().as_uri()
                )
                try:
                    pg.goto(url, wait_until="load", timeout=timeout_ms)
                    pg.wait_for_function(
                        "window.MathJax && MathJax.startup && MathJax.startup.promise",
                        timeout=timeout_ms,
                    )
                    started = True
                except Exception as e:  # a page that never loads MathJax: say so, go on
                    page_problems.append(f"MathJax did not start: {str(e).splitlines()[0]}")
                    started = False
                try:  # what a reader sees, rendered or not
                    seen = pg.evaluate(_INSPECT, started)
                except Exception as e:
                    page_problems.append(f"could not inspect the page: {str(e).splitlines()[0]}")
                    seen = None
                pg.wait_for_timeout(200)  # late requests (a lazily loaded part)
                page_problems += [f"request to the network (blocked): {u}" for u in left]
                if seen is not None:
                    raw = sorted({t for t in RAW_TEX if t in seen["text"]})
                    if raw:
                        at = seen["text"].find(raw[0])
                        snippet = " ".join(seen["text"][max(0, at - 40) : at + 60].split())
                        page_problems.append(f"raw TeX {raw} left in the page: ...{snippet}...")
                    if seen["math"] == 0 or seen["containers"] < seen["math"]:
                        page_problems.append(
                            f"{seen['containers']} rendered formulas for {seen['math']} math "
                            "elements"
                        )
                    page_problems += [f"not rendered: {t!r}" for t in seen["unrendered"][:5]]
                    page_problems += [f"TeX error: {t!r}" for t in seen["errors"][:5]]
                if seen is not None and started:
                    summary.append(
                        f"{label}: {seen['math']} math elements, {seen['containers']} rendered "
                        f"formulas ({seen['tocMath']} in the table of contents)"
                    )
                if screenshots is not None and how == "http":
                    screenshots.mkdir(parents=True, exist_ok=True)
                    name = rel.as_posix().replace("/", "_").removesuffix(".html")
                    pg.screenshot(path=str(screenshots / f"{name}.png"))
                pg.close()
                problems += [f"{label}: {x}" for x in page_problems]
            browser.close()
    finally:
        server.shutdown()
        server.server_close()
    return problems, summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("site", nargs="?", type=Path, default=ROOT / "out" / "site")
    ap.add_argument("--screenshots", type=Path, help="write a PNG of each math page here")
    args = ap.parse_args(argv)
    site: Path = args.site
    if not (site / "index.html").is_file():
        print(f"check_docs_site: no built site at {site} (mkdocs build first)", file=sys.stderr)
        return 2

    problems = scan_site(site)
    n_files = sum(1 for p in site.rglob("*") if p.suffix in (".html", ".css"))
    print(f"check_docs_site: {n_files} HTML and CSS files, {len(problems)} external references")

    pages = math_pages(site)
    required = os.environ.get("QUADSMC_REQUIRE_BROWSER") == "1"
    chromium = find_chromium()
    try:
        import playwright  # noqa: F401
    except ImportError:
        missing = "playwright is not installed"
    else:
        missing = None if chromium else "no chromium on PATH"
    if not pages:
        problems.append("no page with math (arithmatex) in the site")
    elif missing:
        line = f"check_docs_site: the math rendering check needs a browser: {missing}"
        if required:
            problems.append(f"QUADSMC_REQUIRE_BROWSER=1 but {missing}")
        else:
            print(f"{line}; skipped", file=sys.stderr)
    else:
        found, summary = render_check(site, pages, chromium, args.screenshots)
        problems += found
        for line in summary:
            print(f"check_docs_site: {line}, network blocked")

    for p in problems:
        print(f"check_docs_site: {p}", file=sys.stderr)
    if problems:
        print(f"check_docs_site: {len(problems)} problems", file=sys.stderr)
        return 1
    print("check_docs_site: the site works offline")
    return 0


if __name__ == "__main__":
    sys.exit(main())
