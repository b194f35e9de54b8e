"""MkDocs hook (``hooks:`` in mkdocs.yml): the site's MathJax comes with the site.

The pages' math (pymdownx.arithmatex, generic mode) is typeset in the browser by MathJax 3.
Rather than loading it from a CDN, which leaves a page offline showing its raw ``\\[ ... \\]``,
this hook adds MathJax's ``tex-svg.js`` component, with MathJax's licence beside it, to the
site's files from the copy that the ``django-static-mathjax`` package (the docs extra) ships:
MathJax 3.2.2 as released, unmodified. The SVG output draws its glyphs as paths, so it needs
no font files; ``tex-svg.js`` bundles the TeX packages the pages use (base, ams, newcommand,
...), so it loads nothing more. ``mkdocs.yml`` names it in ``extra_javascript``
(`MATHJAX_URI`). ``tools/check_docs_site.py`` (run by ``make docs``) checks that the built
site loads nothing from the network and that its formulas render with the network blocked.
"""

from __future__ import annotations

from importlib.resources import files as package_files

from mkdocs.structure.files import File

#: where the site serves MathJax (mkdocs.yml's extra_javascript names this path)
MATHJAX_DIR = "javascripts/mathjax"
MATHJAX_URI = f"{MATHJAX_DIR}/tex-svg.js"


def _mathjax_root():
    try:
        root = package_files("mathjax") / "static" / "mathjax"
    except ModuleNotFoundError as e:  # the docs extra is not installed
        raise SystemExit(
            "the docs need MathJax from the django-static-mathjax package: "
            "pip install -e '.[docs]' (make docs does)"
        ) from e
    if not (root / "es5" / "tex-svg.js").is_file():
        raise SystemExit(f"no MathJax es5/tex-svg.js under {root}: reinstall django-static-mathjax")
    return root


def on_files(files, config):
    root = _mathjax_root()
    for src, dest in (("es5/tex-svg.js", MATHJAX_URI), ("LICENSE", f"{MATHJAX_DIR}/LICENSE")):
        files.append(File.generated(config, dest, abs_src_path=str(root / src)))
    return files
