"""The values each run of a study draws: run i of a study with seed S draws from
``SeedSequence(S, spawn_key=(i,))``, so any run is regenerated from the seed and its index
alone, and every controller of the study sees the same samples."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from quadsmc.studies.montecarlo.spec import Vary


def samples(
    seed: int, index: int, varies: Sequence[Vary], nominals: Mapping[str, float]
) -> dict[str, float]:
    """The values run ``index`` of a study with ``seed`` uses (pure function).

    Parameters
    ----------
    seed : int
        The study's seed, no unit.
    index : int
        The run's index in the study (from 0), no unit.
    varies : sequence of Vary
        The sampled fields.
    nominals : dict
        Field -> the scenario's value, in the field's own unit (kg, s, rad, ... as its
        docstring says; no unit for a gain): what ``relative`` scales.

    Returns
    -------
    dict
        Field -> value drawn for this run, in the field's unit; the same for every
        controller and every process.

    Examples
    --------
    >>> from quadsmc.studies.montecarlo import parse_vary, samples
    >>> varies = [parse_vary("plant.mass=±10%")]
    >>> samples(1, 0, varies, {"plant.mass": 0.65})
    {'plant.mass': 0.6758744911667887}
    >>> samples(1, 0, varies, {"plant.mass": 0.65}) == samples(1, 1, varies, {"plant.mass": 0.65})
    False
    """
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(index),)))
    return {v.field: v.draw(rng, nominals[v.field]) for v in varies}
