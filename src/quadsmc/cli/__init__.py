# PYTHON_ARGCOMPLETE_OK (argcomplete's marker: shell completion where it is installed)
"""Command-line interface: parse, validate, call the library, write files.

Exit status: 0 success, 1 a fault (a full disk, a read-only or unreachable path, an internal
error: one line on stderr; ``--debug`` prints an internal error's traceback), 2 bad input
(one line on stderr, before any work), 3 a diverged run, 130 interrupted.

The commands live one family to a module: `quadsmc.cli.parser` (the grammar),
`quadsmc.cli.listing` (``scenarios``, ``show``, ``controllers``, ``metrics``),
`quadsmc.cli.run` (``run``, ``errata``), `quadsmc.cli.compare`, `quadsmc.cli.montecarlo` and
`quadsmc.cli.animate`; ``tune`` is `quadsmc.studies.tuning`'s. `main` is the console
script's entry point (``quadsmc = "quadsmc.cli:main"``); ``python -m quadsmc.cli`` runs it
too.

Shell completion: with the optional argcomplete (``pip install 'quadsmc[completion]'``),
``eval "$(register-python-argcomplete quadsmc)"`` in bash or zsh completes commands,
options, choices and scenario names (`quadsmc.cli.parser.complete_scenario`).
"""

from __future__ import annotations

import argparse
import os

from quadsmc import __version__
from quadsmc.cli.animate import _animate
from quadsmc.cli.common import (  # noqa: F401
    EXIT_BAD_INPUT,
    EXIT_DIVERGED,
    EXIT_FAULT,
    _fail,
    _window,
)
from quadsmc.cli.compare import _compare
from quadsmc.cli.listing import _controllers, _metrics, _scenarios, _show
from quadsmc.cli.montecarlo import _montecarlo
from quadsmc.cli.parser import _add_set, _parser  # noqa: F401
from quadsmc.cli.run import _errata, _run
from quadsmc.core.schema import ConfigError

__all__ = ["main", "EXIT_BAD_INPUT", "EXIT_DIVERGED", "EXIT_FAULT"]


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    _autocomplete(parser)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        if exc.code in (0, None):
            raise  # --help and its usage: argparse's own exit
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT  # its line is out
    if args.version:
        print(__version__)
        return 0
    if args.command is None:
        _parser().print_help()
        return 0
    from quadsmc.core.jit import COMPILE_NOTICE

    if getattr(args, "quiet", False):
        COMPILE_NOTICE.silenced = True  # for this command
    try:
        return _dispatch(args, argv)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        return _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    except KeyboardInterrupt:
        return _fail(
            "interrupted: every file written is whole (a folder's report.md comes last); "
            "the same command again resumes or redoes the rest",
            130,
        )
    except OSError as exc:
        # the machine's faults: name the path and what the system said, no traceback
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        return _fail(f"{exc.strerror or exc}{where}", EXIT_FAULT)
    except MemoryError:
        return _fail("out of memory: a larger solver.save_every or a shorter run", EXIT_FAULT)
    except Exception as exc:  # noqa: BLE001 (the last resort: one line, --debug for more)
        if args.debug:
            raise
        first = str(exc).splitlines()[0] if str(exc) else ""
        return _fail(
            f"internal error: {type(exc).__name__}: {first} (quadsmc --debug ... prints the "
            "traceback for a bug report)",
            EXIT_FAULT,
        )
    finally:
        COMPILE_NOTICE.silenced = False


def _autocomplete(parser: argparse.ArgumentParser) -> None:
    """Answer the shell's completion request (and exit) when argcomplete asks for one; a
    no-op otherwise, or without argcomplete installed."""
    if "_ARGCOMPLETE" not in os.environ:  # not completing: argcomplete is not even imported
        return
    try:
        import argcomplete
    except ImportError:
        return
    argcomplete.autocomplete(parser)


def _dispatch(args: argparse.Namespace, argv: list[str] | None) -> int:
    if args.command == "scenarios":
        return _scenarios(args)
    if args.command == "show":
        return _show(args)
    if args.command == "errata":
        return _errata(args)
    if args.command == "metrics":
        return _metrics(args)
    if args.command == "controllers":
        return _controllers(args)
    if args.command == "export-c":
        from quadsmc.cli.run import _export_c

        return _export_c(args)
    if args.command == "compile":
        from quadsmc.cli.compile import _compile

        return _compile(args)
    if args.command == "compare":
        return _compare(args, argv)
    if args.command == "animate":
        return _animate(args)
    if args.command == "montecarlo":
        return _montecarlo(args)
    if args.command == "tune":
        from quadsmc.studies.tuning import run_cli  # the studies load only when asked for

        return run_cli(args)
    if args.command == "run":
        return _run(args, argv)
    raise AssertionError(args.command)
