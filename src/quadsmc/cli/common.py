"""What every command shares: the exit statuses, the one-line error and the ``--window``
option's parser."""

from __future__ import annotations

import sys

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
