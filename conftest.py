"""Collection rules at the repository root (they reach the doctests under src/).

The RotorPy adapter's examples fly RotorPy's vehicle, so they are collected only where the
optional ``rotorpy`` package is installed (``pip install 'quadsmc[rotorpy]'``).
"""

import importlib.util

collect_ignore = ([] if importlib.util.find_spec("rotorpy")
                  else ["src/quadsmc/rotorpy_adapter.py"])
