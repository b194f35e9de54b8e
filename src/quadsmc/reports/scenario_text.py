"""What the reports read from a scenario file's text: its ``# ASSUMPTION:`` comments, and
the text without one of its tables."""

from __future__ import annotations

import re


def assumptions_from_text(text: str) -> list[str]:
    """The ``# ASSUMPTION:`` comment blocks of a scenario file, each with the lines it
    documents (up to the next blank line or comment block)."""
    out = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        m = re.search(r"#\s*ASSUMPTION:?\s*(.*)", line)
        if m and line.startswith("#"):
            words = [m.group(1)]
            i += 1
            while i < len(lines) and lines[i].strip().startswith("#"):
                words.append(lines[i].strip().lstrip("#").strip())
                i += 1
            out.append(" ".join(w for w in words if w))
            continue
        if m:  # trailing comment on a setting line
            out.append(f"`{line.split('#')[0].strip()}`: {m.group(1)}")
        i += 1
    return out


def without_section(text: str, section: str) -> str:
    """``text`` (TOML) without the lines of table ``[section]`` (up to the next table)."""
    out, skipping = [], False
    for line in text.splitlines():
        head = re.match(r"\s*\[\[?\s*([A-Za-z0-9_.]+)\s*\]\]?", line)
        if head:
            skipping = head.group(1) == section
        if not skipping:
            out.append(line)
    return "\n".join(out)
