"""What a long command is doing, said on stderr (`Progress`): a line per finished phase with
its time, a tqdm bar with the right total while it works when stderr is a terminal, nothing
but errors when quiet.

>>> import io
>>> out = io.StringIO()
>>> p = Progress(3, stream=out, bar=False)
>>> with p.phase("two figures", steps=2):
...     p.advance()
...     p.advance()
>>> with p.phase("the report"):
...     pass
>>> p.close()
>>> [line.split(" (")[0] for line in out.getvalue().splitlines()]
['  two figures', '  the report']
>>> p.done
3
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import IO, Any


class Phase:
    """A phase under way (`Progress.phase`): ``line`` is what is said when it ends."""

    def __init__(self, line: str) -> None:
        self.line = line


class Progress:
    """A command's progress: ``total`` steps (figures, runs, files), shown as a tqdm bar on
    a terminal (``bar=None``: when ``stream`` is one) and as a line per phase.

    Parameters
    ----------
    total : int
        Steps the whole command takes (the bar's total); 0 when unknown (no bar).
    unit : str
        What a step is, for the bar.
    quiet : bool
        Say nothing (``--quiet``): errors are the caller's to print.
    stream : file, optional
        Where to write; standard error by default.
    bar : bool, optional
        Force the bar on or off; by default shown only when ``stream`` is a terminal.
    log : callable, optional
        Where lines go instead of ``stream`` (a caller's logger; then no bar).
    """

    def __init__(
        self,
        total: int = 0,
        *,
        unit: str = "step",
        quiet: bool = False,
        stream: IO[str] | None = None,
        bar: bool | None = None,
        log: Callable[[str], object] | None = None,
    ) -> None:
        self.total = int(total)
        self.quiet = quiet
        self.log = log
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self._phase_steps = 0
        self.unit = unit
        self._bar: Any = None
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._want_bar = not quiet and log is None and (tty if bar is None else bar)
        self._open()

    def _open(self) -> None:
        if self._want_bar and self._bar is None and self.total > 0:
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, unit=self.unit, file=self.stream, leave=False)
            self._bar.update(self.done)

    def say(self, message: str) -> None:
        """One line (above the bar when there is one)."""
        if self.quiet:
            return
        if self.log is not None:
            self.log(message)
        elif self._bar is not None:
            self._bar.write(message, file=self.stream)
        else:
            print(message, file=self.stream, flush=True)

    def grow(self, n: int) -> None:
        """``n`` more steps than planned (known once a phase has begun: a run's figures)."""
        self.total += n
        if self._bar is not None:
            self._bar.total = self.total
            self._bar.refresh()
        else:
            self._open()

    def advance(self, n: int = 1, what: str = "") -> None:
        """``n`` more steps done; ``what`` names the one under way on the bar."""
        self.done += n
        self._phase_steps += n
        if self._bar is not None:
            if what:
                self._bar.set_postfix_str(what, refresh=False)
            self._bar.update(n)

    @contextmanager
    def phase(self, what: str, steps: int = 1) -> Iterator[Phase]:
        """A phase of ``steps`` steps: the bar names it while it runs; when it ends, the
        steps it did not advance itself are counted and ``  what (x.x s)`` is said (or the
        yielded `Phase`'s ``line``, set meanwhile to say what came of it)."""
        if self._bar is not None:
            self._bar.set_description_str(what, refresh=True)
        self._phase_steps = 0
        t0 = time.perf_counter()
        ph = Phase(what)
        yield ph
        if self._phase_steps < steps:
            self.advance(steps - self._phase_steps)
        self.say(f"  {ph.line} ({time.perf_counter() - t0:.1f} s)")

    def close(self) -> None:
        """Remove the bar (the lines stay); no bar is shown after."""
        self._want_bar = False
        if self._bar is not None:
            self._bar.close()
            self._bar = None
