"""``python -m quadsmc.cli``: the command line, as the ``quadsmc`` script runs it."""

import sys

from quadsmc.cli import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
