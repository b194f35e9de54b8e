"""Output folders a user can trust: one writer at a time, and no file of the user's written
over or mixed in unasked.

`claim` is what every command that writes a folder (``run``, ``errata``, ``compare``,
``montecarlo``) does first, before any work:

* **one writer**: an exclusive lock on ``.quadsmc.lock`` in the folder (``flock``: the
  system drops it when the process ends, so a killed run never leaves it stuck); a second
  writer is refused in one line;
* **a folder quadsmc owns**: the folder records which command writes it (``.quadsmc.json``).
  A folder another command wrote, or one holding files quadsmc did not write, is refused
  unless ``force`` (``--force``); a folder the same command wrote before is written again
  (a rerun resumes what it can and replaces the rest).

Folders written before this record existed are recognised by quadsmc's own files in them
(``complete.json``, ``provenance.json``, ``study.json``, ``report.md``).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from collections.abc import Iterator
from pathlib import Path

from quadsmc.core.schema import ConfigError

LOCK = ".quadsmc.lock"
OWNER = ".quadsmc.json"
#: Files by which a folder written by an earlier quadsmc (before `OWNER`) is recognised.
QUADSMC_FILES = ("complete.json", "provenance.json", "study.json", "report.md", "errata.json")


@contextlib.contextmanager
def claim(path: str | os.PathLike, command: str, *, force: bool = False) -> Iterator[Path]:
    """Hold ``path`` for writing by ``command`` (``run``, ``compare``, ...) while the
    ``with`` block runs: the folder is made, locked against a second writer, and checked
    to be quadsmc's and this command's (`force`: write even so).

    Raises
    ------
    ConfigError
        ``path`` is a file, another process writes it, another command wrote it, or it holds
        files quadsmc did not write; the message names the folder and what to do.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r} exists and is not a folder")
    foreign = [] if force else _foreign(out, command)
    if foreign:
        raise ConfigError(foreign[0])
    made = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out / LOCK, os.O_CREAT | os.O_RDWR, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ConfigError(
                f"{out} is being written by another quadsmc process: wait for it to finish, "
                "or give another --out"
            ) from None
        record = out / OWNER
        tmp = record.with_name(record.name + ".part")
        tmp.write_text(json.dumps({"command": command}) + "\n")
        os.replace(tmp, record)
        yield out
    except BaseException:
        if made and {p.name for p in out.iterdir()} <= {LOCK, OWNER}:
            # refused or failed before writing anything: leave no folder behind
            for name in (OWNER, LOCK):
                (out / name).unlink(missing_ok=True)
            out.rmdir()
        raise
    finally:
        os.close(fd)  # releases the lock


def _foreign(out: Path, command: str) -> list[str]:
    """Why ``out`` may not be written by ``command`` without --force (empty: it may)."""
    if not out.is_dir():
        return []
    names = sorted(p.name for p in out.iterdir() if p.name not in (LOCK, OWNER))
    try:
        owner = json.loads((out / OWNER).read_text()).get("command")
    except (OSError, ValueError, AttributeError):
        owner = None
    if owner is not None and owner != command:
        return [
            f"{out} was written by 'quadsmc {owner}', not 'quadsmc {command}': give another "
            "--out, or --force to write into it anyway"
        ]
    if owner is None and names and not any(n in QUADSMC_FILES for n in names):
        shown = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")
        return [
            f"{out} holds files quadsmc did not write ({shown}): give an empty or new "
            "--out, or --force to write beside them"
        ]
    return []
