"""Reaching times of a sliding variable: how long it takes to come back to the surface
after each transient of the run (`reaching_times`), the transients of a run
(`transient_instants`) and a channel's sliding variable (`sliding_signal`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from quadsmc.metrics.windows import window_mask
from quadsmc.vehicle.paper_model import CHANNELS

if TYPE_CHECKING:
    from quadsmc.sim.result import Result

#: Default band of `reaching_times`: this fraction of the segment's peak |sliding| ...
REACHING_REL_BAND = 1e-2
#: ... but never narrower than this (unit of the sliding variable). About twice the largest
#: chattering of sigma once on the surface in the paper scenario (measured acceleration,
#: dt = 1e-3: up to 9e-3 on roll, 2e-4 to 7e-4 on the other channels), so a transient that
#: does not knock sigma off the surface reads 0 s instead of NaN (a band narrower than the
#: discretisation chattering can never be entered).
REACHING_FLOOR = 2e-2
#: Disturbance channels a sliding variable can see: x and y act on the horizontal position
#: only, which no controller here regulates, so their terms are no transients.
_CONTROLLED = frozenset(CHANNELS)


def reaching_times(
    t: ArrayLike,
    sliding: ArrayLike,
    transients: ArrayLike,
    band: float | None = None,
    *,
    rel_band: float = REACHING_REL_BAND,
    band_floor: float = REACHING_FLOOR,
) -> np.ndarray:
    """Time after each transient until |sliding| enters the band for good.

    The transients, sorted, cut the samples into segments: the segment of ``t_k`` holds the
    samples with ``t_k <= t < t_(k+1)`` (up to the last sample for the last transient). Its
    reaching time is ``t_i - t_k`` with ``t_i`` the earliest sample of the segment from which
    |sliding| stays within the band to the segment's end, so it resolves one sample period.

    Parameters
    ----------
    t : array_like
        Times, s (increasing).
    sliding : array_like
        The sliding variable (any unit).
    transients : array_like
        Instants t_k, s, within ``[t[0], t[-1]]``; exact duplicates count once.
    band : float, optional
        Absolute half-width of the band for every segment (unit of ``sliding``). By default
        each segment has its own, ``max(rel_band * peak, band_floor)`` with ``peak`` the
        segment's max |sliding|: relative so the measure does not depend on the size of the
        excursion, floored (`REACHING_FLOOR`) above the discretisation chattering of a
        sliding variable held on its surface.
    rel_band, band_floor : float
        The default band's parts (`REACHING_REL_BAND`, `REACHING_FLOOR`): ``rel_band``
        dimensionless, ``band_floor`` in the unit of ``sliding``.

    Returns
    -------
    ndarray
        Reaching time per sorted distinct transient, s; NaN where |sliding| is still outside
        the band at the segment's end (it never reaches before the next transient or the
        end of the samples) and where the segment holds no sample.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> s = np.exp(-t)                                   # band 1e-2: ln(100) = 4.605 s
    >>> reaching_times(t, s, [0.0], rel_band=1e-2, band_floor=0.0).round(3).tolist()
    [4.606]
    """
    t = np.asarray(t, dtype=np.float64)
    mag = np.abs(np.asarray(sliding, dtype=np.float64))
    tk = np.unique(np.asarray(transients, dtype=np.float64))
    if tk.size and (tk[0] < t[0] - 1e-9 or tk[-1] > t[-1] + 1e-9):
        raise ValueError(f"transients must lie in [{t[0]:g}, {t[-1]:g}] s, the samples' span")
    starts = np.searchsorted(t, tk - 1e-9, side="left")  # first sample at or after t_k
    ends = np.append(starts[1:], t.size)
    out = np.full(tk.size, np.nan)
    for k in range(tk.size):
        seg = mag[starts[k] : ends[k]]
        if seg.size == 0:
            continue
        half = band if band is not None else max(rel_band * float(seg.max()), band_floor)
        outside = np.flatnonzero(seg > half)
        if outside.size == 0:
            out[k] = max(0.0, float(t[starts[k]] - tk[k]))
        elif outside[-1] < seg.size - 1:
            out[k] = float(t[starts[k] + outside[-1] + 1] - tk[k])
    return out


def _all_instants(result: Result) -> np.ndarray:
    """Every finite transient instant of the run (see `transient_instants`), sorted."""
    instants = [float(result.t[0])]
    scenario = getattr(result, "scenario", None)
    for r in getattr(scenario, "reference", ()) or ():
        if r.kind == "constant":
            continue
        # A waypoint trajectory starts moving at its first waypoint and does not stop
        # before its last, so only its start is a transient.
        instants.append(r.times[0] if r.times else r.t_start)
        if r.kind == "sinusoid":
            instants.append(r.t_end)
    for d in getattr(scenario, "disturbances", ()) or ():
        if d.channel in _CONTROLLED:
            instants += [d.t_start, d.t_end]
    return np.unique(np.array([x for x in instants if math.isfinite(x)], dtype=np.float64))


def _reaching_setup(
    result: Result, window: tuple[float, float] | None
) -> tuple[np.ndarray, np.ndarray]:
    """(sample indices, transients) for the reaching times in ``window``: the window's
    samples, less its last one when that is itself a transient instant (the sample already
    belongs to the phase that transient starts, e.g. d_z switching off at 30 s in a 20-30 s
    window, and would otherwise count against the previous one), and
    `transient_instants`."""
    t = result.t
    window = window or (float(t[0]), float(t[-1]))
    idx = np.flatnonzero(window_mask(t, window))
    tk = transient_instants(result, window)
    if np.any(np.abs(_all_instants(result) - t[idx[-1]]) <= 1e-9):
        idx = idx[:-1]
    return idx, tk


def transient_instants(result: Result, window: tuple[float, float] | None = None) -> np.ndarray:
    """The instants, s, that start a reaching phase in ``result`` within ``window``.

    They are the run's start; each reference term's ``t_start`` (``smooth_step`` counts from
    its start; a ``sinusoid`` also at its finite ``t_end``; a ``constant`` term is none; a
    waypoint kind's first waypoint time);
    and each disturbance term's finite ``t_start`` and ``t_end``, on the four controlled
    channels (x and y disturbances act on the horizontal position only, which no controller
    regulates). Every channel takes them all: the channels are coupled (e.g. the thrust's
    rotor speeds enter the attitude dynamics), so an excursion of one channel's sliding
    variable caused by another channel's transient is charged to that transient rather than
    to the run's start. Kept are the instants from the window's first sample to before its
    last; instants closer than one sample period keep the earliest. The instants are sorted.
    """
    t = result.t
    window = window or (float(t[0]), float(t[-1]))
    tw = t[window_mask(t, window)]
    tk = _all_instants(result)
    tk = tk[(tk >= tw[0] - 1e-9) & (tk < tw[-1] - 1e-9)]
    if tk.size < 2:
        return tk
    first = np.searchsorted(tw, tk - 1e-9, side="left")
    keep = np.concatenate(([True], first[1:] != first[:-1]))
    return tk[keep]


def sliding_signal(result: Result, channel: str) -> np.ndarray | None:
    """The channel's sliding variable: signal ``sliding_{channel}`` if the controller has
    one, else ``sigma_{channel}`` (the proposed controller's second layer, eq. 35), else
    ``None`` (e.g. the PID baseline)."""
    for name in (f"sliding_{channel}", f"sigma_{channel}"):
        if name in result.signals:
            return result.signals[name]
    return None


def channel_reaching_times(
    result: Result,
    channel: str,
    window: tuple[float, float] | None = None,
    band: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Every reaching time of ``channel``'s sliding variable in ``window``.

    Returns
    -------
    instants, times : ndarray
        The transients of `transient_instants` (s) and the reaching time after each
        (s, `reaching_times` with its default band unless ``band`` is given); the
        times are all NaN when the controller has no sliding variable.
    """
    idx, tk = _reaching_setup(result, window)
    sliding = sliding_signal(result, channel)
    if sliding is None:
        return tk, np.full(tk.size, np.nan)
    return tk, reaching_times(result.t[idx], sliding[idx], tk, band)
