"""What a study samples: the ``--vary FIELD=SPEC`` text parsed into a `Vary`, and the
scenario's value of the field (what a relative spec scales).

``A..B`` is uniform on [A, B], ``±P%`` (or ``+-P%``) uniform within P % of the scenario's
value, ``N(MU,SIGMA)`` normal.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

from quadsmc.core.schema import ConfigError

if TYPE_CHECKING:
    import numpy as np

    from quadsmc.scenario.model import Scenario


@dataclass(frozen=True)
class Vary:
    """One sampled field: ``kind`` uniform, relative or normal with parameters a, b.

    Usually made by `parse_vary` from ``--vary`` text.

    Attributes
    ----------
    field : str
        Dotted scenario field holding a number (``plant.mass``, ``initial.roll``,
        ``disturbance.3.amplitude``).
    kind : str
        ``uniform`` on [a, b], ``relative`` (uniform within a fraction ``a`` of the
        scenario's value; ``b`` unused) or ``normal`` (mean a, standard deviation b).
    a, b : float
        The distribution's parameters, in the unit of the field (dimensionless for
        ``relative``'s fraction ``a``).

    Examples
    --------
    >>> import numpy as np
    >>> from quadsmc.studies.montecarlo import Vary
    >>> v = Vary("plant.mass", "uniform", 0.6, 0.7)
    >>> 0.6 <= v.draw(np.random.default_rng(0), nominal=0.65) <= 0.7
    True
    >>> round(Vary("plant.mass", "relative", 0.1, 0.0).draw(np.random.default_rng(0), 0.65), 4)
    0.6678
    """

    field: str
    kind: str
    a: float
    b: float

    def draw(self, rng: np.random.Generator, nominal: float) -> float:
        """One value from ``rng`` (a numpy Generator); ``nominal`` is the scenario's value,
        which ``relative`` scales."""
        if self.kind == "uniform":
            return float(rng.uniform(self.a, self.b))
        if self.kind == "relative":
            return float(nominal * (1.0 + rng.uniform(-self.a, self.a)))
        return float(rng.normal(self.a, self.b))


_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def parse_vary(text: str) -> Vary:
    """``FIELD=A..B``, ``FIELD=±P%`` or ``FIELD=N(MU,SIGMA)``; a clear error otherwise.

    Parameters
    ----------
    text : str
        A ``--vary`` specification: ``A..B`` uniform on [A, B] (A < B), ``±P%`` (or
        ``+-P%``) within P % of the scenario's value (0 < P < 100), ``N(MU,SIGMA)`` normal
        (SIGMA > 0); numbers in the field's unit.

    Returns
    -------
    Vary

    Raises
    ------
    ConfigError
        Text of none of these forms, or bounds out of order.

    Examples
    --------
    >>> from quadsmc.studies.montecarlo import parse_vary
    >>> parse_vary("plant.mass=0.55..0.75")
    Vary(field='plant.mass', kind='uniform', a=0.55, b=0.75)
    >>> parse_vary("plant.inertia_x=±20%")
    Vary(field='plant.inertia_x', kind='relative', a=0.2, b=0.0)
    >>> parse_vary("initial.roll=N(0.1, 0.02)")
    Vary(field='initial.roll', kind='normal', a=0.1, b=0.02)
    """
    if "=" not in text:
        raise ConfigError(f"--vary {text!r} must be FIELD=SPEC with SPEC A..B, ±P% or N(MU,SIGMA)")
    fld, spec = (p.strip() for p in text.split("=", 1))
    m = re.fullmatch(rf"({_NUM})\s*\.\.\s*({_NUM})", spec)
    if m:
        a, b = float(m.group(1)), float(m.group(2))
        if not a < b:
            raise ConfigError(f"--vary {text!r}: the range A..B needs A < B")
        return Vary(fld, "uniform", a, b)
    m = re.fullmatch(rf"(?:±|\+-|\+/-)\s*({_NUM})\s*%", spec)
    if m:
        p = float(m.group(1))
        if not 0 < p < 100:
            raise ConfigError(f"--vary {text!r}: the percentage must be in (0, 100)")
        return Vary(fld, "relative", p / 100.0, 0.0)
    m = re.fullmatch(rf"N\(\s*({_NUM})\s*,\s*({_NUM})\s*\)", spec)
    if m:
        mu, sigma = float(m.group(1)), float(m.group(2))
        if not sigma > 0:
            raise ConfigError(f"--vary {text!r}: SIGMA must be > 0")
        return Vary(fld, "normal", mu, sigma)
    raise ConfigError(
        f"--vary {text!r}: SPEC {spec!r} is none of A..B (uniform), ±P% "
        "(within P % of the scenario's value) or N(MU,SIGMA) (normal)"
    )


def _nominal(scenario: Scenario, fld: str) -> float:
    """The scenario's value of the dotted field ``fld`` (a clear error if it holds none)."""
    node = scenario.to_dict()
    for key in fld.split("."):
        if isinstance(node, list):
            if not key.isdigit() or int(key) >= len(node):
                raise ConfigError(f"--vary {fld}: {key!r} is not an index of that list")
            node = node[int(key)]
        elif isinstance(node, dict) and key in node:
            node = node[key]
        else:
            raise ConfigError(f"--vary {fld}: unknown field (see 'quadsmc show SCENARIO')")
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ConfigError(f"--vary {fld}: the field holds {node!r}, not a number")
    return float(node)
