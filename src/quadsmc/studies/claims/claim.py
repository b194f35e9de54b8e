"""A claim checked on a run (`Claim`): what is measured, the value, what is expected and
within which tolerance, where the expectation comes from and whether the run shows it; and
the tolerances the claims use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

#: Relative tolerance of the tracking claims against the converged corrected design: the
#: project's target for its headline numbers (the default step is chosen to meet it).
CONVERGED_RTOL = 0.02
#: Relative tolerance used to compare bounds between runs (how far a claim's measure moved,
#: `quadsmc.reports.errata`), for measures of the order of the discretisation itself.
NO_WORSE_RTOL = 0.25
#: "Free of chattering": at most this fraction of the power above `HF_CUTOFF_HZ` of the same
#: design switching in u itself (an order of magnitude less; docs/derivation.md 7).
CHATTER_FRACTION = 0.1


@dataclass(frozen=True)
class Claim:
    """One claim of the paper checked on a run.

    Attributes
    ----------
    figure : str
        The figure whose caption makes the claim (``Fig. 1`` ... ``Fig. 8``).
    statement : str
        The claim in words.
    measure : str
        What is measured, over which window, in which unit.
    value : float
        The measured value.
    expected : float
        The value the claim expects (see `relation`).
    tolerance : float
        Allowed difference, in the unit of `value`.
    relation : str
        ``"=="``: ``|value - expected| <= tolerance``; ``"<="``: ``value <= expected +
        tolerance``; ``">"``: ``value > expected``.
    reference : str
        Where `expected` comes from.
    holds : bool
        Whether this run shows the claim.
    label : str
        The figure, with a letter where it makes several claims (``Fig. 2a``).
    """

    figure: str
    statement: str
    measure: str
    value: float
    expected: float
    tolerance: float
    relation: str
    reference: str
    holds: bool
    label: str = ""

    @property
    def threshold(self) -> str:
        """The expectation as text: ``"0.0068 +- 0.00014"``, ``"<= 0.012"``, ``"> 0.16"``."""
        if self.relation == "==":
            return f"{self.expected:.4g} +- {self.tolerance:.2g}"
        if self.relation == "<=":
            return f"<= {self.expected + self.tolerance:.4g}"
        return f"> {self.expected:.4g}"


def _claim(figure, statement, measure, value, expected, tolerance, relation, reference):
    value, expected = float(value), float(expected)
    if relation == "==":
        holds = abs(value - expected) <= tolerance
    elif relation == "<=":
        holds = value <= expected + tolerance
    else:
        holds = value > expected
    return Claim(
        figure,
        statement,
        measure,
        value,
        expected,
        float(tolerance),
        relation,
        reference,
        bool(holds and math.isfinite(value)),
    )


def _labelled(claims) -> list:
    """The claims with their `Claim.label`: the figure, lettered where it has several."""
    figures = [c.figure for c in claims]
    seen: dict = {}
    out = []
    for c in claims:
        if figures.count(c.figure) > 1:
            seen[c.figure] = seen.get(c.figure, 0) + 1
            out.append(replace(c, label=f"{c.figure}{'abcdefgh'[seen[c.figure] - 1]}"))
        else:
            out.append(replace(c, label=c.figure))
    return out
