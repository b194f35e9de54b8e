"""How a run ended: the one list of statuses, for every integrator.

The compiled kernels write an integer code in their ``info`` row (``STATUS_*``, used by
both `quadsmc.sim.scalar` and `quadsmc.sim.lanes`, and by the SciPy path); a `Result`
carries the `Status` it maps to (a ``str`` enum: ``result.status == "ok"`` and
``result.status == Status.OK`` are the same test) and a message naming the state, its
limit and the time.

Examples
--------
>>> from quadsmc.sim.status import Status, status_of
>>> status_of(STATUS_LIMIT) is Status.DIVERGED, Status.OK == "ok"
(True, True)
>>> Status.DIVERGED.meaning
'a state left its divergence limit or became non-finite'
"""

from __future__ import annotations

from enum import Enum

#: The kernels' codes (info[0]): finished, a state became non-finite, a state left its limit.
STATUS_OK, STATUS_NONFINITE, STATUS_LIMIT = 0, 1, 2


class Status(str, Enum):
    """A run's status: ``Status("ok") is Status.OK``; `meaning` says what it is."""

    OK = "ok"
    DIVERGED = "diverged"

    @property
    def meaning(self) -> str:
        return _MEANINGS[self]


_MEANINGS = {
    Status.OK: "the run reached t_final",
    Status.DIVERGED: "a state left its divergence limit or became non-finite",
}


def status_of(code: int) -> Status:
    """The `Status` of a kernel code.

    Parameters
    ----------
    code : int
        A kernel's status code (``STATUS_*``, no unit).

    Examples
    --------
    >>> status_of(STATUS_OK).value, status_of(STATUS_NONFINITE).value
    ('ok', 'diverged')
    """
    return Status.OK if int(code) == STATUS_OK else Status.DIVERGED
