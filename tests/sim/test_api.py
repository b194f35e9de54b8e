"""The public API's help: every object the API reference lists documents itself.

"Public" means listed on an API reference page: each ``::: dotted.path`` directive of
``docs/api/*.md`` renders that object and, with ``members: [a, b]``, those members too, so a
new page entry is tested as soon as it is added. Of those, every callable (function, class,
method) is checked; constants (``ABLATIONS``, ``PAPER_2015``), properties and modules are
not callables and are left to the docs build.

The rules, for each public callable (a class is checked through its constructor: its
docstring together with its ``__init__``'s, as the docs merge them, and dataclass fields
count as parameters):

1. **Parameters documented.** Its numpydoc docstring has a ``Parameters`` section (for a
   class: ``Parameters`` or ``Attributes``) with an entry for every parameter of its
   signature (``self`` and ``cls`` excluded; ``*args`` and ``**kwargs`` by name, with or
   without the stars); an entry may name several parameters (``a, b : float``).
2. **Units.** Every parameter whose default is an int or a float (a bool is neither) or whose
   annotation names ``int`` or ``float`` has a unit in its entry's description: one of
   `UNITS` as a whole word (not inside a longer word nor a possessive's "s"), outside
   double-backtick code spans. Numbers that are no physical quantity say
   ``dimensionless`` (a ratio, a weight) or ``no unit`` (a seed, an index); a unit
   relative to another quantity says ``unit of ...`` (e.g. "unit of the varied field").
   The check catches a missing unit, not a wrong one, and a one-letter unit (s, m, N) is
   also matched by a symbol of that name.
3. **Examples.** The docstring has an ``Examples`` section with at least one ``>>>`` line.
   The examples run as doctests (``--doctest-modules`` over ``src/quadsmc``), so they are
   kept short.
4. **Unknown keywords rejected.** Calling it with ``definitely_not_a_parameter=1`` (and no
   positional argument: Python rejects an unexpected keyword before it reports missing
   arguments, checked by `test_python_rejects_unknown_keywords_first`) raises TypeError
   naming the keyword. A callable that takes ``**kwargs`` validates the names itself.
5. **help() shows it.** ``pydoc.render_doc(obj, renderer=pydoc.plaintext)`` (what ``help``
   prints) names every parameter and contains "Examples".
"""

from __future__ import annotations

import importlib
import inspect
import pydoc
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
API_PAGES = ROOT / "docs" / "api"

#: Accepted units (rule 2), matched as whole words: SI units and their compounds, rates,
#: counts, and the words for numbers without a physical unit.
UNITS = (
    "s",
    "ms",
    "m",
    "rad",
    "deg",
    "N",
    "kg",
    "Hz",
    "m/s",
    "m/s^2",
    "rad/s",
    "rad/s^2",
    "1/s",
    "1/s^2",
    "1/s^3",
    "N m",
    "N s^2",
    "N m s^2",
    "kg m^2",
    "N s/m",
    "%",
    "dimensionless",
    "no unit",
    "unit of",
    "samples",
    "runs",
    "trials",
    "steps",
    "px",
    "frames",
    "dpi",
)
_UNIT_RE = re.compile(
    r"(?<![\w/^'\u2019-])(?:"
    + "|".join(re.escape(u) for u in sorted(UNITS, key=len, reverse=True))
    + r")(?![\w/^'\u2019-])"
)
_CODE_SPAN = re.compile(r"``.*?``", re.S)

BAD_KEYWORD = "definitely_not_a_parameter"


# ------------------------------------------------------------------ what is public
def api_entries() -> list:
    """Dotted paths of every object the API reference pages render, in page order."""
    out = []
    for md in sorted(API_PAGES.glob("*.md")):
        text = md.read_text()
        for m in re.finditer(r"^::: ([\w.]+)[ \t]*\n((?:[ \t]+.*\n?)*)", text, re.M):
            path, opts = m.group(1), m.group(2)
            out.append(path)
            members = re.search(r"^\s*members:\s*\[(.*?)\]", opts, re.M | re.S)
            if members:
                out += [
                    f"{path}.{name.strip()}" for name in members.group(1).split(",") if name.strip()
                ]
    return list(dict.fromkeys(out))


def resolve(path: str):
    """The object at a dotted path: the longest importable module, then attributes.

    Attributes are read from the class ``__dict__`` where they are defined, so a
    property is the property (not its value) and a classmethod stays recognisable."""
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for p in parts[i:]:
            if inspect.isclass(obj):
                raw = inspect.getattr_static(obj, p)
                obj = raw if isinstance(raw, property) else getattr(obj, p)
            else:
                obj = getattr(obj, p)
        return obj
    raise ImportError(path)


def public_callables() -> list:
    return [
        (p, obj) for p in api_entries() if callable(obj := resolve(p)) and not inspect.ismodule(obj)
    ]


PUBLIC = public_callables()
IDS = [p for p, _ in PUBLIC]


def test_the_api_pages_list_the_public_api():
    """The parser finds the pages' entries (an empty or truncated list would pass every
    other test here vacuously)."""
    entries = api_entries()
    for expected in (
        "quadsmc.simulate",
        "quadsmc.load_scenario",
        "quadsmc.Result.save",
        "quadsmc.Scenario.replace_controller",
        "quadsmc.studies.montecarlo.run_study",
        "quadsmc.ASOTBSMC",
        "quadsmc.reports.interactive.channel_figure",
    ):
        assert expected in entries
        assert expected in IDS
    assert len(PUBLIC) >= 55, len(PUBLIC)
    # Non-callables listed on the pages are resolved but not checked as callables.
    assert "quadsmc.PAPER_2015" in entries and "quadsmc.PAPER_2015" not in IDS


# ------------------------------------------------------------------ numpydoc sections
def sections(doc: str) -> dict:
    """``{section title: its lines}`` of a numpydoc docstring (cleaned of indentation)."""
    lines = doc.splitlines()
    out, title = {}, None
    i = 0
    while i < len(lines):
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if (
            lines[i].strip()
            and re.fullmatch(r"-{3,}", nxt.strip())
            and not lines[i].startswith(" ")
        ):
            title = lines[i].strip()
            out[title] = []
            i += 2
            continue
        if title is not None:
            out[title].append(lines[i])
        i += 1
    return out


def entries(lines) -> dict:
    """``{name: description}`` of a Parameters/Attributes section's entries."""
    out, names = {}, None
    for line in lines:
        if line.strip() and not line[0].isspace():
            head = line.split(" : ", 1)[0].strip()
            names = [n.strip().lstrip("*") for n in head.split(",")]
            for n in names:
                out[n] = ""
        elif names is not None:
            for n in names:
                out[n] += line.strip() + " "
    return out


def docstring_of(obj) -> str:
    """The docstring the reference shows: for a class, its own and its ``__init__``'s."""
    doc = inspect.getdoc(obj) or ""
    if inspect.isclass(obj):
        init = obj.__dict__.get("__init__")
        init_doc = inspect.getdoc(init) if init is not None and init.__doc__ else ""
        if init_doc:
            doc += "\n\n" + init_doc
    return doc


def documented(obj) -> dict:
    secs = sections(docstring_of(obj))
    names = list(secs.get("Parameters", []))
    if inspect.isclass(obj):
        names += ["", *secs.get("Attributes", [])]
    return entries(names)


def parameters(obj) -> list:
    return [p for p in inspect.signature(obj).parameters.values() if p.name not in ("self", "cls")]


def needs_unit(p: inspect.Parameter) -> bool:
    d = p.default
    if d is not p.empty and not isinstance(d, bool) and isinstance(d, (int, float)):
        return True
    ann = p.annotation
    if ann is p.empty:
        return False
    text = ann if isinstance(ann, str) else getattr(ann, "__name__", str(ann))
    return bool(re.search(r"\b(int|float)\b", text))


def has_unit(description: str) -> bool:
    return bool(_UNIT_RE.search(_CODE_SPAN.sub(" ", description)))


# ------------------------------------------------------------------ the rules
@pytest.mark.parametrize("path,obj", PUBLIC, ids=IDS)
def test_parameters_are_documented(path, obj):
    """Rule 1: a Parameters (classes: or Attributes) entry for every parameter."""
    params = parameters(obj)
    if not params:
        return
    docs = documented(obj)
    assert docs, f"{path}: no Parameters section"
    missing = [p.name for p in params if p.name not in docs]
    assert not missing, f"{path}: parameters without an entry: {missing}"


@pytest.mark.parametrize("path,obj", PUBLIC, ids=IDS)
def test_numeric_parameters_have_units(path, obj):
    """Rule 2: int and float parameters give their unit (see `UNITS`)."""
    docs = documented(obj)
    bad = [p.name for p in parameters(obj) if needs_unit(p) and not has_unit(docs.get(p.name, ""))]
    assert not bad, f"{path}: numeric parameters without a unit: {bad}"


@pytest.mark.parametrize("path,obj", PUBLIC, ids=IDS)
def test_has_a_runnable_example(path, obj):
    """Rule 3: an Examples section with a ``>>>`` line (run by --doctest-modules)."""
    examples = sections(docstring_of(obj)).get("Examples")
    assert examples is not None, f"{path}: no Examples section"
    assert any(line.lstrip().startswith(">>>") for line in examples), (
        f"{path}: its Examples section has no >>> line"
    )


def _scenario():
    import quadsmc

    return quadsmc.load_scenario("paper", ["solver.t_final=0.5"])


#: Instances for rule 4's methods that take ``**kwargs``: called unbound, such a method
#: would report its missing ``self`` rather than the keyword its ``**kwargs`` absorbed.
INSTANCES = {"quadsmc.Scenario": _scenario}


@pytest.mark.parametrize("path,obj", PUBLIC, ids=IDS)
def test_unknown_keyword_is_rejected(path, obj):
    """Rule 4: an unknown keyword raises TypeError naming it."""
    owner, name = path.rsplit(".", 1)
    takes_kwargs = any(p.kind == p.VAR_KEYWORD for p in parameters(obj))
    if takes_kwargs and inspect.isfunction(obj) and inspect.isclass(resolve(owner)):
        assert owner in INSTANCES, f"{path}: add an instance of {owner} to INSTANCES"
        obj = getattr(INSTANCES[owner](), name)
    with pytest.raises(TypeError, match=BAD_KEYWORD):
        obj(**{BAD_KEYWORD: 1})


@pytest.mark.parametrize("path,obj", PUBLIC, ids=IDS)
def test_help_shows_parameters_and_examples(path, obj):
    """Rule 5: help() prints every parameter's name and the Examples."""
    text = pydoc.render_doc(obj, renderer=pydoc.plaintext)
    assert "Examples" in text, path
    missing = [p.name for p in parameters(obj) if p.name not in text]
    assert not missing, f"{path}: help() does not show {missing}"


def test_python_rejects_unknown_keywords_first():
    """Rule 4 calls without positional arguments: Python reports an unexpected keyword
    before missing positional or keyword-only arguments, for functions, methods and
    dataclass constructors alike."""
    from dataclasses import dataclass

    def f(a, b=1, *, c):
        pass

    @dataclass
    class D:
        x: float

        def m(self, y):
            pass

    for call in (f, D, D.m, D(1.0).m):
        with pytest.raises(TypeError, match=BAD_KEYWORD):
            call(**{BAD_KEYWORD: 1})


def test_replace_controller_names_the_allowed_fields():
    """``Scenario.replace_controller(**changes)`` validates the names itself: the error is a
    TypeError (like any unknown keyword) and a ConfigError (like any unknown field), names
    the bad key and lists the controller's fields; valid changes still apply."""
    import quadsmc

    s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    with pytest.raises(TypeError, match="alpah") as exc:
        s.replace_controller(alpah=(1.0, 2.0, 2.0, 3.0))
    assert isinstance(exc.value, quadsmc.ConfigError)
    assert "alpha" in str(exc.value) and "eta" in str(exc.value)
    assert s.replace_controller(gamma=0.7).controller.gamma == (0.7,) * 4
