"""Former name of `quadsmc.studies.montecarlo.fast`, the fast path of a Monte Carlo chunk.

Every name read here is that module's (the same object), and one set here (a test's
monkeypatch) is set there, where the code reads it (`quadsmc.studies._seams.alias`).
"""

from quadsmc.studies import _seams
from quadsmc.studies.montecarlo import fast

_seams.alias(__name__, fast)
