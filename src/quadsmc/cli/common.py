"""What every command shares: the exit statuses, the one-line error and the ``--window``
option's parser."""

from __future__ import annotations

import argparse
import math
import sys

EXIT_FAULT = 1  # the machine's: a full disk, a read-only or missing path, an internal error
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3


def _fail(msg: str, code: int = EXIT_BAD_INPUT) -> int:
    print(f"quadsmc: error: {msg}", file=sys.stderr)
    return code


def _window(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        t0, t1 = (float(v) for v in text.split(":"))
    except ValueError:
        raise ValueError(f"--window {text!r} must be T0:T1 in seconds, e.g. 20:30") from None
    if not t0 < t1:
        raise ValueError(f"--window {text!r}: T0 must be smaller than T1")
    return t0, t1


class OneLineParser(argparse.ArgumentParser):
    """argparse's parser whose errors are the project's one line (no usage block): the
    option, the value and what is allowed, exit 2."""

    def error(self, message: str):
        raise SystemExit(_fail(f"{self.prog}: {message}"))


def out_path(text: str) -> str:
    """An ``--out`` value: a path, not empty (an empty one would write into the current
    directory)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            f"--out {text!r} is empty: give the folder (or file) to write into"
        )
    return text


def finite_float(text: str) -> float:
    """A finite number (``nan`` and ``inf`` refused)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def positive_int(text: str) -> int:
    """An integer of at least 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be at least 1")
    return v


#: The result files `quadsmc run` can write (`quadsmc.sim.result.Result.save`).
RESULT_FORMATS = ("npz", "csv", "mat")


def result_formats(text: str) -> tuple[str, ...]:
    """A ``--format`` value: comma-separated result formats; ``npz`` is always included
    (what ``quadsmc metrics``, ``animate`` and a resumed run read back)."""
    names = [n.strip().lower() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in RESULT_FORMATS]
    if bad or not names:
        raise argparse.ArgumentTypeError(
            f"{text!r}: the formats are {', '.join(RESULT_FORMATS)}, comma-separated"
        )
    return tuple(f for f in RESULT_FORMATS if f == "npz" or f in names)


def say(args: argparse.Namespace):
    """Where a command's progress lines go: stderr, or nowhere under ``--quiet``."""
    if getattr(args, "quiet", False):
        return lambda message: None
    return lambda message: print(message, file=sys.stderr, flush=True)


def emit_json(args: argparse.Namespace, summary: dict) -> None:
    """Under ``--json``, ``summary`` (with the version and commit) as one line on stdout."""
    if not getattr(args, "json", False):
        return
    import json

    from quadsmc.core.provenance import git_commit, package_version
    from quadsmc.metrics.formulas import jsonable

    body = {"command": args.command, **summary, "version": package_version()}
    body["git_commit"] = git_commit()
    print(json.dumps(jsonable(body), default=str), flush=True)
