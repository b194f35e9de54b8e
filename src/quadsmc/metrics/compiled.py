"""`quadsmc.metrics.flat_metrics` of lane-kernel batches, compiled, from the kernel's record:
the compiled twin of `quadsmc.metrics.formulas` (`flat_metrics`) for the Monte Carlo fast
path.

A Monte Carlo study keeps no trajectory: the lane kernel records the few signals the
metrics read at every saved sample (`quadsmc.sim.lanes.N_REC` rows per lane: outputs, applied
inputs, their rates and sigma) and `batch_metrics` turns each block of 16 runs into its
58 metrics in compiled code, the blocks spread over the cores. The definitions are those
of `quadsmc.metrics.formulas` (the same window, the same transient instants, the same Welch
estimate: detrended Hann segments overlapping by half, one-sided density), evaluated in a
different order of summation, so the values agree with ``flat_metrics`` of the same
samples to rounding (tests/metrics/test_fastmetrics.py: 1e-9 relative).

This module prepares what every run of a batch shares (`plan`) and calls the compiled
loops of `quadsmc.metrics.compiled_kernel` (`batch_metrics`), which also says why they are
reproducible bit for bit; their names stay importable from here.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any, NamedTuple

import numba
import numpy as np

from quadsmc.core.jit import function_copy as function_copy
from quadsmc.inputs.references import N_REF, pack_reference, reference
from quadsmc.metrics.compiled_kernel import _NM as _NM
from quadsmc.metrics.compiled_kernel import _batch, _batch_serial
from quadsmc.metrics.compiled_kernel import _hf_power as _hf_power
from quadsmc.metrics.compiled_kernel import _run as _run
from quadsmc.metrics.compiled_kernel import _worst_reaching as _worst_reaching
from quadsmc.metrics.formulas import _ROUNDING as _ROUNDING
from quadsmc.metrics.formulas import (
    HF_CUTOFF_HZ,
    METRICS,
    SETTLING_FLOOR,
    VEHICLE_METRICS,
    WELCH_SEGMENT_S,
    _all_instants,
    _uniform_step,
    transient_instants,
    window_mask,
)
from quadsmc.metrics.formulas import REACHING_FLOOR as REACHING_FLOOR
from quadsmc.metrics.formulas import REACHING_REL_BAND as REACHING_REL_BAND
from quadsmc.metrics.formulas import SIGN_REL_TOL as SIGN_REL_TOL
from quadsmc.sim import lanes
from quadsmc.vehicle.paper_model import CHANNELS

if TYPE_CHECKING:
    from quadsmc.scenario.model import Scenario

#: Column names of `batch_metrics`' rows, in `quadsmc.metrics.flat_metrics`' order.
NAMES = tuple(f"{c}.{k}" for c in CHANNELS for k in METRICS) + tuple(
    f"vehicle.{k}" for k in VEHICLE_METRICS
)
_NRL = lanes.N_REC * lanes.L  # values per sample of a block's record
L = lanes.L


class Plan(NamedTuple):
    """`plan`'s answer: what every run of a batch shares (indices, s, Hz, tables)."""

    i0: int  # first sample of the window
    i1: int  # one past its last
    j1: int  # one past the reaching segments' last sample
    span: float  # window length, s
    step: float  # sampling period, s
    fs: float  # sampling frequency, Hz
    nper: int  # samples per Welch segment
    hop: int  # samples between segment starts
    cos_t: np.ndarray  # cos(2 pi k n / nper): row n = 0 .. nper // 2, column k a bin
    sin_t: np.ndarray  # -sin(...)     above the cutoff
    weight: np.ndarray  # one-sided weight of each bin (2, or 1 at Nyquist)
    win: np.ndarray  # periodic Hann window
    wsum2: float  # sum of its squares
    df: float  # bin width, Hz
    refs: np.ndarray  # reference at the samples (n_save, 16)
    tk: np.ndarray  # transient instants, s
    starts: np.ndarray  # first sample of each reaching segment
    ends: np.ndarray  # one past its last
    facts: np.ndarray  # per channel: reference range, max |r|, r first, r last, monotone


def plan(scenario: Scenario, t: np.ndarray, window: tuple[float, float] | None) -> Plan:
    """What `batch_metrics` needs besides the record, shared by every run of a batch with
    the scenario's reference and transient instants: sample range, reference at the
    samples, Welch set-up, reaching segments (`Plan`). ``t``: the sample times (s);
    ``window``: (t0, t1) s or None (the run)."""
    window = window or (float(t[0]), float(t[-1]))
    m = window_mask(t, window)
    idx = np.flatnonzero(m)
    i0, i1 = int(idx[0]), int(idx[-1]) + 1
    tw = t[i0:i1]
    step = _uniform_step(tw)
    fs = 1.0 / step
    nper = max(2, min(int(round(WELCH_SEGMENT_S * fs)), i1 - i0))
    f = np.fft.rfftfreq(nper, 1.0 / fs)
    above = np.flatnonzero(f > HF_CUTOFF_HZ)
    k_lo = int(above[0]) if above.size and HF_CUTOFF_HZ < 0.5 * fs else nper  # none: NaN
    ks = np.arange(k_lo, nper // 2 + 1)
    n = np.arange(nper)
    # (n, k): the bins of one sample contiguous (the DFT's inner loop runs over the bins)
    ang = 2.0 * np.pi * ((n[: nper // 2 + 1, None] * ks[None, :]) % nper) / nper
    weight = np.where((ks >= 1) & (ks < (nper + 1) // 2), 2.0, 1.0)
    win = 0.5 - 0.5 * np.cos(2.0 * np.pi * n / nper)
    rtab = pack_reference(scenario.reference)
    refs = np.zeros((t.size, N_REF))
    _references(t, rtab, refs)
    # reaching segments, exactly as metrics._reaching_setup and reaching_times cut them
    # stands in for a Result: the transient instants read its t and scenario alone
    res: Any = SimpleNamespace(t=t, scenario=scenario)
    tk = transient_instants(res, window)
    j1 = i1
    if np.any(np.abs(_all_instants(res) - t[i1 - 1]) <= 1e-9):
        j1 = i1 - 1
    starts = i0 + np.searchsorted(t[i0:j1], tk - 1e-9, side="left")
    ends = np.append(starts[1:], j1)
    # what tracking_metrics takes from the reference alone, per channel: its range, the
    # size of the overshoot's tolerance, its first and last value, whether it is monotone
    facts = np.zeros((4, 5))
    for ch in range(4):
        r = refs[i0:i1, 4 * ch]
        steps = np.diff(r)
        rabs = float(np.abs(r).max())
        tiny = 1e-9 * (1.0 + rabs)
        monotone = bool(np.all(steps >= -tiny) or np.all(steps <= tiny))
        facts[ch] = (
            float(r.max() - r.min()),
            rabs,
            float(r[0]),
            float(r[-1]),
            1.0 if monotone else 0.0,
        )
    return Plan(
        i0,
        i1,
        j1,
        float(tw[-1] - tw[0]),
        step,
        fs,
        nper,
        nper - nper // 2,
        np.ascontiguousarray(np.cos(ang)),
        np.ascontiguousarray(-np.sin(ang)),
        weight,
        win,
        float(np.sum(win * win)),
        float(f[1] - f[0]) if f.size > 1 else math.nan,
        refs[:, :16].copy(),
        tk.astype(np.float64),
        starts.astype(np.int64),
        ends.astype(np.int64),
        facts,
    )


@numba.njit(cache=True)
def _references(t, rtab, out):
    for n in range(t.size):
        reference(t[n], rtab, out[n])


def batch_metrics(
    W: np.ndarray,
    rec: np.ndarray,
    info: np.ndarray,
    n_runs: int,
    t: np.ndarray,
    p: Plan,
    serial: bool = False,
) -> np.ndarray:
    """Metrics (n_runs, len(NAMES)) of the lane kernel's record ``rec`` (blocks,
    N_REC * LANES, n_save) with block arrays ``W`` and statuses ``info``; rows of runs that did not
    finish are NaN. ``p``: `plan`. ``serial``: on the calling thread only, the GIL
    released (for callers that run several batches at once in threads)."""
    out = np.full((n_runs, len(NAMES)), np.nan)
    (
        i0,
        i1,
        j1,
        span,
        step,
        fs,
        nper,
        hop,
        cos_t,
        sin_t,
        weight,
        win,
        wsum2,
        df,
        refs,
        tk,
        starts,
        ends,
        facts,
    ) = p
    floors = np.array([SETTLING_FLOOR[c] for c in CHANNELS])
    (_batch_serial if serial else _batch)(
        W,
        rec,
        info,
        n_runs,
        t,
        i0,
        i1,
        j1,
        span,
        step,
        fs,
        nper,
        hop,
        cos_t,
        sin_t,
        weight,
        win,
        wsum2,
        df,
        refs,
        tk,
        starts,
        ends,
        facts,
        floors,
        out,
    )
    return out
