"""A scenario as the text of its file, with the effective values: what ``quadsmc show``
prints (`commented_toml`).

`Scenario.to_toml` writes the resolved configuration alone (what ``result.save`` stores
and a tuning study's identity hashes). This module starts from the scenario's files
instead (read with tomlkit, which keeps comments), so each field keeps the comments above
it and after it (the ``# ASSUMPTION:`` notes of the built-in scenarios) and its value as
written when the value is unchanged; every other field is written out too: an override
given with ``--set`` with its new value (marked ``# --set``, with the file's value), the
defaults under a comment saying they are not in the file. An ``extends`` chain is merged
(the file's fields over its base's, an array replacing the base's), so the text is the
whole scenario: it loads back to an equal `Scenario`. Short arrays are written on one
line.
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Iterable
from dataclasses import dataclass, field

from quadsmc.scenario.loading import read_scenario_file, scenario_texts
from quadsmc.scenario.model import _tomlable, load_scenario
from quadsmc.scenario.overrides import apply_overrides

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Longest line an array is written on; a longer one gets a line per element.
LINE_LENGTH = 100

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


@dataclass
class _Note:
    """What a scenario file says about one field, table or array-of-tables entry."""

    leading: list = field(default_factory=list)  # the comment lines above it
    blank: bool = False  # a blank line above it (before its comments)
    trailing: str = ""  # the comment after it on its line ("# ...")
    gap: str = "  "  # the spaces before that comment
    text: str | None = None  # a value as written
    value: object = None  # that value
    array: bool = False  # an array (of tables or values): replaces the base's whole


@dataclass
class _Notes:
    """The comments of a chain of files, merged as their fields are."""

    by_path: dict = field(default_factory=dict)
    preambles: list = field(default_factory=list)  # (file's extends or None, comment lines)
    tail: list = field(default_factory=list)  # comments after a file's last field


def commented_toml(name_or_path: str, overrides: Iterable[str] = ()) -> str:
    """A scenario as the text of its file: the file's comments, the effective values.

    Parameters
    ----------
    name_or_path : str
        A built-in scenario (`quadsmc.builtin_scenarios`) or the path of a TOML scenario
        file (which may ``extends`` another: the chain is merged into one text).
    overrides : iterable of str
        ``FIELD=VALUE`` strings, as for ``quadsmc show --set``: each field appears with its
        new value and a ``# --set`` comment naming the file's.

    Returns
    -------
    str
        TOML text: every field of the scenario (defaults included, after a comment saying
        they are not in the file), each with the comments the file has above and after
        it; short arrays on one line. `quadsmc.load_scenario` of it gives a scenario equal
        to ``load_scenario(name_or_path, overrides)``.

    Raises
    ------
    ConfigError
        As `quadsmc.load_scenario`: an unknown scenario, invalid TOML or an invalid field.

    Examples
    --------
    >>> from quadsmc.scenario.commented import commented_toml
    >>> text = commented_toml("paper", ["solver.dt=5e-4"])
    >>> print(text.splitlines()[0])
    # The paper's Section 5 scenario. Every quantity the paper leaves unstated carries an
    >>> [line for line in text.splitlines() if line.startswith(("gamma", "dt "))]
    ['gamma = [0.6, 0.6, 0.6, 0.6]', 'dt = 0.0005  # --set (the scenario file: 2.5e-4)']
    >>> sum("ASSUMPTION" in line for line in text.splitlines()) > 10
    True
    """
    overrides = list(overrides)
    scenario = load_scenario(name_or_path, overrides)  # every error first, as for a run
    file_raw = read_scenario_file(name_or_path)
    values = _with_raw_only(_tomlable(scenario.to_dict()), apply_overrides(file_raw, overrides))
    try:
        notes = _merge_notes([_harvest(text) for text in scenario_texts(name_or_path)])
    except Exception:  # noqa: BLE001 (a file tomllib reads and tomlkit cannot: no comments)
        notes = _Notes()
    text = _Writer(notes, file_raw, _set_paths(overrides, values)).document(values)
    try:
        same = _canonical(tomllib.loads(text)) == _canonical(values)
    except tomllib.TOMLDecodeError:
        same = False
    if not same:  # pragma: no cover (a file laid out in a way the writer does not follow)
        return "# (the scenario file's comments could not be kept)\n" + scenario.to_toml()
    return text


# ------------------------------------------------------------------ reading the comments
def _harvest(text: str) -> tuple[dict, list, list]:
    """(path -> `_Note`, the file's preamble, its tail) of one scenario file's text.

    A path is a tuple of keys, an array of tables' entries by index. A comment above a
    field belongs to that field; one above a table's header (which the TOML parser files
    at the end of the table before) to that table; the comments above a file's first
    field are its preamble.
    """
    import tomlkit
    from tomlkit.items import AoT, Comment, Table, Whitespace

    notes: dict = {}
    pending: list = []
    blank = [False]
    first = [True]
    preamble: list = []

    def take(path, trivia, **extra) -> None:
        comments = list(pending)
        if first[0]:
            preamble.extend(comments)
            comments, first[0] = [], False
        comment = trivia.comment if trivia is not None else ""
        gap = trivia.comment_ws if trivia is not None and trivia.comment_ws else "  "
        notes[path] = _Note(comments, blank[0], comment, gap, **extra)
        pending.clear()
        blank[0] = False

    def visit(container, path: tuple) -> None:
        for key, item in container.body:
            if key is None:
                if isinstance(item, Comment):
                    pending.append(item.as_string().strip())
                elif isinstance(item, Whitespace) and "\n" in item.as_string():
                    blank[0] = True
                continue
            here = path + (key.key,)
            if isinstance(item, AoT):
                # the comments above its first header are the first entry's
                notes[here] = _Note(array=True)
                for i, table in enumerate(item.body):
                    take(here + (i,), table.trivia)
                    visit(table.value, here + (i,))
            elif isinstance(item, Table):
                take(here, item.trivia)
                visit(item.value, here)
            else:
                value = item.unwrap()
                take(
                    here,
                    item.trivia,
                    text=item.as_string(),
                    value=value,
                    array=isinstance(value, list),
                )

    visit(tomlkit.parse(text), ())
    return notes, preamble, list(pending)


def _merge_notes(files: list) -> _Notes:
    """The notes of a chain of files, base first, merged as `read_scenario_file` merges
    their fields: a later file's note of a field replaces the base's (a table's header
    keeps the base's comments when the later file has none), an array the later file
    gives drops the base's entries' notes."""
    out = _Notes()
    for n, (notes, preamble, tail) in enumerate(files):
        extends = notes.pop(("extends",), None)
        if preamble or extends is not None:
            out.preambles.insert(0, (extends if n else None, preamble))
        for path, note in notes.items():
            if note.array:  # the base's entries go; the array keeps its place
                for old in [
                    p for p in out.by_path if len(p) > len(path) and p[: len(path)] == path
                ]:
                    del out.by_path[old]
            old_note = out.by_path.get(path)
            if (
                old_note is not None
                and note.text is None
                and not (note.leading or note.trailing)
                and old_note.text is None
            ):
                continue  # a table's header the later file repeats without a comment
            out.by_path[path] = note
        out.tail.extend(tail)
    return out


# ------------------------------------------------------------------ writing the document
class _Writer:
    """The text of a scenario's values in the layout and with the comments of ``notes``."""

    def __init__(self, notes: _Notes, file_raw: dict, set_paths: set) -> None:
        self.notes = notes
        self.file_raw = file_raw
        self.set_paths = set_paths
        self.lines: list = []
        self.order: dict = {}
        for path in notes.by_path:
            self.order.setdefault(path[:-1], [])
            if path[-1] not in self.order[path[:-1]]:
                self.order[path[:-1]].append(path[-1])

    def document(self, values: dict) -> str:
        # the file's own first, then (after its extends) its base's, and so on
        preambles = self.notes.preambles
        for n, (extends, comments) in enumerate(preambles):
            self.lines.extend(comments)
            if extends is None:
                continue
            if self.lines:
                self.lines.append("#")
            self.lines.extend(extends.leading)
            said = extends.trailing.lstrip("#").strip()
            line = f"# extends = {extends.text} (merged in" + (
                ": this text is the whole scenario" if n == 0 else ""
            )
            line += f"; {said})" if said else ")"
            if n + 1 < len(preambles) and preambles[n + 1][1]:
                line += ", whose file begins:"
            self.lines.append(line)
        self.body((), values)
        if self.notes.tail:
            self.lines.append("")
            self.lines.extend(self.notes.tail)
        return "\n".join(self.lines) + "\n"

    # -- one table's body: its values, then its tables, then its arrays of tables
    def body(self, path: tuple, table: dict) -> None:
        keys = self._keys(path, table)
        plain = [k for k in keys if _kind(table[k]) == "value"]
        nested = [k for k in keys if _kind(table[k]) != "value"]
        raw = _at(self.file_raw, path)
        first = True
        defaults_said = False
        for k in plain:
            here = path + (k,)
            in_file = isinstance(raw, dict) and k in raw
            if not in_file and not defaults_said and here not in self.set_paths:
                if raw is not None:  # a table the file has: say where its others come from
                    if not first:
                        self.lines.append("")
                    preset = isinstance(raw, dict) and "preset" in raw
                    self.lines.append(_PRESET if preset else _DEFAULTS)
                defaults_said = True
            self.value(here, k, table[k], first)
            first = False
        for k in nested:
            here = path + (k,)
            if _kind(table[k]) == "table":
                self.header(here, f"[{_dotted(here)}]", here)
                self.body(here, table[k])
            else:
                for i, entry in enumerate(table[k]):
                    self.header(here + (i,), f"[[{_dotted(here)}]]", here)
                    self.body(here + (i,), entry)

    def header(self, path: tuple, text: str, table_path: tuple) -> None:
        note = self.notes.by_path.get(path)
        if self.lines:
            self.lines.append("")
        if _at(self.file_raw, table_path) is None:
            self.lines.append(_MODEL_DEFAULTS if path == ("model",) else _TABLE_DEFAULTS)
        if note is not None:
            self.lines.extend(note.leading)
            text += _trailing(note)
        self.lines.append(text)

    def value(self, path: tuple, key: str, v, first: bool) -> None:
        note = self.notes.by_path.get(path)
        if note is not None:
            if note.blank and not first:
                self.lines.append("")
            self.lines.extend(note.leading)
        prefix = f"{_key(key)} = "
        written = note.text if note is not None else None
        same = written is not None and _same(note.value if note else None, v)
        text = written if written is not None and same else _render(v, len(prefix))
        if path in self.set_paths:
            was = f" (the scenario file: {written})" if written is not None and not same else ""
            comment = f"  # --set{was}"
        else:
            comment = _trailing(note) if note is not None else ""
        self.lines.append(f"{prefix}{text}{comment}")

    def _keys(self, path: tuple, table: dict) -> list:
        """The keys of ``table`` in the files' order; in a table the others after them
        (under the defaults' comment), at the top level each table the files lack after
        the one it follows in `Scenario.to_dict` (``[model]`` after ``[plant]``)."""
        keys = [k for k in self.order.get(path, []) if k in table]
        if path:
            return keys + [k for k in table if k not in keys]
        for i, k in enumerate(table):
            if k not in keys:
                before = [j for j in list(table)[:i] if j in keys]
                keys.insert(keys.index(before[-1]) + 1 if before else 0, k)
        return keys


_DEFAULTS = "# not in the scenario file (the defaults):"
_PRESET = "# not in the scenario file (the preset's values):"
_TABLE_DEFAULTS = "# not in the scenario file: every field its default"
_MODEL_DEFAULTS = "# not in the scenario file: the design model is the file's [plant]"


def _trailing(note: _Note) -> str:
    return f"{note.gap}{note.trailing}" if note.trailing else ""


def _kind(v) -> str:
    if isinstance(v, dict):
        return "table"
    if isinstance(v, list) and v and all(isinstance(e, dict) for e in v):
        return "tables"
    return "value"


def _at(tree, path: tuple):
    """The node of ``tree`` at ``path``, or None where there is none."""
    node = tree
    for k in path:
        if isinstance(node, dict) and isinstance(k, str) and k in node:
            node = node[k]
        elif isinstance(node, list) and isinstance(k, int) and k < len(node):
            node = node[k]
        else:
            return None
    return node


def _key(k: str) -> str:
    if _BARE_KEY.fullmatch(k):
        return k
    import tomlkit

    return tomlkit.string(k).as_string()


def _dotted(path: tuple) -> str:
    return ".".join(_key(k) for k in path if isinstance(k, str))


def _render(v, indent: int = 0, wrap: bool = True) -> str:
    """``v`` as a TOML value: an array on one line when it fits `LINE_LENGTH` (with
    ``indent`` columns before it) or ``wrap`` is false, else one element a line (each
    element on one line)."""
    if isinstance(v, list):
        inline = "[" + ", ".join(_render(e, wrap=False) for e in v) + "]"
        if not wrap or not v or indent + len(inline) <= LINE_LENGTH:
            return inline
        return "[\n" + "".join(f"    {_render(e, wrap=False)},\n" for e in v) + "]"
    if isinstance(v, dict):
        items = (f"{_key(k)} = {_render(e, wrap=False)}" for k, e in v.items())
        return "{" + ", ".join(items) + "}"
    import tomlkit

    return tomlkit.item(v).as_string()


def _same(a, b) -> bool:
    """Equal values of the same types (1 and 1.0 differ: the text written must parse to
    the value)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return bool(a == b)


def _canonical(tree) -> str:
    return json.dumps(tree, sort_keys=True, default=str)


def _with_raw_only(values, raw):
    """``values`` with the fields ``raw`` gives that they lack (a plant's ``preset``: its
    fields are written out too, and win), so the file's line and its comment stay."""
    if isinstance(values, dict) and isinstance(raw, dict):
        out = {k: _with_raw_only(v, raw.get(k)) for k, v in values.items()}
        for k, v in raw.items():
            if k not in out and k != "extends" and not isinstance(v, (dict, list)):
                out[k] = v
        return out
    if isinstance(values, list) and isinstance(raw, list) and len(values) == len(raw):
        return [_with_raw_only(v, r) for v, r in zip(values, raw)]
    return values


def _set_paths(overrides: list, values: dict) -> set:
    """The paths the ``FIELD=VALUE`` overrides set, list entries by index."""
    out = set()
    for item in overrides:
        node: object = values
        path: tuple = ()
        for k in item.split("=", 1)[0].strip().split("."):
            if isinstance(node, list) and k.isdigit() and int(k) < len(node):
                path, node = path + (int(k),), node[int(k)]
            elif isinstance(node, dict):
                path, node = path + (k,), node.get(k)
            else:
                break
        out.add(path)
    return out
