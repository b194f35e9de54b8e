"""`quadsmc.metrics.flat_metrics` of lane-kernel batches, compiled, from the kernel's record.

A Monte Carlo study keeps no trajectory: the lane kernel records the few signals the
metrics read at every saved sample (`quadsmc.sim.lanes.N_REC` rows per lane: outputs, applied
inputs, their rates and sigma) and `batch_metrics` turns each block of 16 runs into its
58 metrics in compiled code, the blocks spread over the cores. The definitions are those
of `quadsmc.metrics` (the same window, the same transient instants, the same Welch
estimate: detrended Hann segments overlapping by half, one-sided density), evaluated in a
different order of summation, so the values agree with ``flat_metrics`` of the same
samples to rounding (tests/metrics/test_fastmetrics.py: 1e-9 relative). The Welch power above the
cutoff is a direct DFT of the bins above it (folded: x_n and x_(N-n) share a cosine).

Reproducible bit for bit: a run's metrics are a function of its own record and the
study's `plan` alone, summed in a fixed order, whatever the block, the lane, the chunk,
the thread, the process. Nothing here is compiled with ``fastmath``: numba keeps a
function's code twice, on its own and linked into each caller (re-optimised there), and
which copy runs depends on the process's history (compiled in it, or loaded from numba's
cache before or after its caller). With reassociation allowed, the copies summed the Welch
DFT in different orders: a study resumed in a fresh process differed from the
uninterrupted one in ``hf_power`` by up to 7e-15 relative. Without it, LLVM may vectorise
only what keeps IEEE order (the bins, each summed over n in order, `_hf_power`), so every
copy gives the same bits.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import NamedTuple

import numba
import numpy as np

from quadsmc.core.jit import function_copy
from quadsmc.inputs.references import N_REF, pack_reference, reference
from quadsmc.metrics.formulas import (
    _ROUNDING,
    HF_CUTOFF_HZ,
    METRICS,
    REACHING_FLOOR,
    REACHING_REL_BAND,
    SETTLING_FLOOR,
    SIGN_REL_TOL,
    VEHICLE_METRICS,
    WELCH_SEGMENT_S,
    _all_instants,
    _uniform_step,
    transient_instants,
    window_mask,
)
from quadsmc.sim import lanes
from quadsmc.vehicle.paper_model import CHANNELS

#: Column names of `batch_metrics`' rows, in `quadsmc.metrics.flat_metrics`' order.
NAMES = tuple(f"{c}.{k}" for c in CHANNELS for k in METRICS) + tuple(
    f"vehicle.{k}" for k in VEHICLE_METRICS
)
_NM = len(METRICS)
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


def plan(scenario, t, window):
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
    res = SimpleNamespace(t=t, scenario=scenario)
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


def batch_metrics(W, rec, info, n_runs, t, p, serial=False):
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


def _batch(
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
):
    nblk = rec.shape[0]
    for blk in numba.prange(nblk):
        # the Welch DFT's scratch: segment, its folded sums and differences, re and im of
        # the bins
        work = np.empty((5, max(nper, cos_t.shape[1])))
        for b in range(L):
            r = blk * L + b
            if r >= n_runs or info[r, 0] != 0.0:
                continue  # padding, or a run that did not finish (its row stays NaN)
            _run(
                W[blk],
                rec[blk],
                b,
                t,
                i0,
                i1,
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
                work,
                out[r],
            )


_batch_serial = numba.njit(cache=True, nogil=True, error_model="numpy")(
    function_copy(_batch, "_batch_serial")
)
_batch = numba.njit(cache=True, parallel=True, error_model="numpy")(_batch)


@numba.njit(cache=True, error_model="numpy")
def _hf_power(u, i0, i1, nper, hop, cos_t, sin_t, weight, win, work):
    """Sum over the Welch segments of the weighted |X_k|^2 of the signal ``u`` (a
    record row) above the cutoff: each bin from the detrended, windowed segment x with
    the bins' cosines and sines (``cos_t``, ``sin_t``: row n, column k), folded (x_n and
    x_(N-n) share cos and, with opposite signs, sin: half the products). Every sum in a
    fixed order: the mean over n, each bin's re and im over n = 0, N/2, 1, 2, ... (four
    n per pass over the bins, the same additions), the total over the segments and bins;
    the bins are independent, so LLVM vectorises over them without reordering a sum.
    ``work``: scratch (5, max(nper, bins))."""
    nseg = (i1 - i0 - nper) // hop + 1
    nk = cos_t.shape[1]
    nh = (nper - 1) // 2  # pairs (n, N - n), n = 1 .. nh
    even = nper % 2 == 0
    x = work[0]
    a = work[1]
    d = work[2]
    re = work[3]
    im = work[4]
    acc = 0.0
    for seg in range(nseg):
        s0 = i0 + seg * hop
        mean = 0.0
        for n in range(nper):
            mean += u[s0 + n]
        mean /= nper
        for n in range(nper):
            x[n] = (u[s0 + n] - mean) * win[n]
        for n in range(nh):
            a[n] = x[n + 1] + x[nper - 1 - n]
            d[n] = x[n + 1] - x[nper - 1 - n]
        x0 = x[0]
        for k in range(nk):
            re[k] = x0
            im[k] = 0.0
        if even:
            xm = x[nper // 2]
            cm = cos_t[nper // 2]
            for k in range(nk):
                re[k] += xm * cm[k]
        n = 0
        while n + 4 <= nh:  # re[k] += a_n cos_nk for four n in turn, one load of re[k]
            a0, a1, a2, a3 = a[n], a[n + 1], a[n + 2], a[n + 3]
            d0, d1, d2, d3 = d[n], d[n + 1], d[n + 2], d[n + 3]
            c0, c1, c2, c3 = cos_t[n + 1], cos_t[n + 2], cos_t[n + 3], cos_t[n + 4]
            q0, q1, q2, q3 = sin_t[n + 1], sin_t[n + 2], sin_t[n + 3], sin_t[n + 4]
            for k in range(nk):
                v = re[k]
                v += a0 * c0[k]
                v += a1 * c1[k]
                v += a2 * c2[k]
                v += a3 * c3[k]
                re[k] = v
                w = im[k]
                w += d0 * q0[k]
                w += d1 * q1[k]
                w += d2 * q2[k]
                w += d3 * q3[k]
                im[k] = w
            n += 4
        while n < nh:
            an = a[n]
            dn = d[n]
            c = cos_t[n + 1]
            q = sin_t[n + 1]
            for k in range(nk):
                re[k] += an * c[k]
                im[k] += dn * q[k]
            n += 1
        for k in range(nk):
            acc += weight[k] * (re[k] * re[k] + im[k] * im[k])
    return acc


@numba.njit(cache=True, error_model="numpy")
def _run(
    w,
    rb,
    b,
    t,
    i0,
    i1,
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
    work,
    row,
):
    """The metrics of lane b, one pass over the window per channel for everything but the
    sign changes (whose tolerance needs the window's largest rate first) and one per
    reaching segment."""
    n = i1 - i0
    t0 = t[i0]
    nseg = (n - nper) // (nper - nper // 2) + 1
    for ch in range(4):
        y_ = rb[(lanes.REC_Y + ch) * L + b]
        u_ = rb[(lanes.REC_U + ch) * L + b]
        s_ = rb[(lanes.REC_SIGMA + ch) * L + b]
        base = ch * _NM
        rrange, rabs, r_first, r_last, monotone = (
            facts[ch, 0],
            facts[ch, 1],
            facts[ch, 2],
            facts[ch, 3],
            facts[ch, 4] != 0.0,
        )
        dr = r_last - r_first
        e0 = y_[i0] - refs[i0, 4 * ch]
        ae0 = abs(e0)
        band = max(0.02 * max(rrange, ae0), floors[ch])
        # which overshoot tracking_metrics takes: of the reference's change, of the initial
        # error, or none
        case = (
            0
            if not monotone
            else (1 if abs(dr) > 1e-6 * (1.0 + rabs) else (2 if ae0 > band else 0))
        )
        sg = (
            (1.0 if dr > 0 else -1.0)
            if case == 1
            else (1.0 if e0 > 0 else (-1.0 if e0 < 0 else 0.0))
        )
        peak = -math.inf
        ise = iae = itae = energy = tv = max_ae = 0.0
        umax = -math.inf
        umin = math.inf
        uabs = 0.0
        dsum = dsq = 0.0  # sums of u - u(t0), for the variance
        mag_max = 0.0
        last_out = -1
        ep = aep = up = 0.0
        u_first = u_[i0]
        for i in range(i0, i1):
            yy = y_[i]
            e = yy - refs[i, 4 * ch]
            ae = abs(e)
            u = u_[i]
            if i > i0:
                h = t[i] - t[i - 1]
                ise += 0.5 * (e * e + ep * ep) * h
                iae += 0.5 * (ae + aep) * h
                itae += 0.5 * ((t[i] - t0) * ae + (t[i - 1] - t0) * aep) * h
                energy += 0.5 * (u * u + up * up) * h
                tv += abs(u - up)
                mag_max = max(mag_max, abs((u - up) / step))
            ep = e
            aep = ae
            up = u
            max_ae = max(max_ae, ae)
            if ae > band:
                last_out = i
            if case == 1:
                peak = max(peak, (yy - r_last) * sg)
            elif case == 2:
                peak = max(peak, -e * sg)
            umax = max(umax, u)
            umin = min(umin, u)
            uabs = max(uabs, abs(u))
            d = u - u_first
            dsum += d
            dsq += d * d
        row[base + 0] = math.sqrt(ise / span) if span > 0 else ae0
        row[base + 1] = iae
        row[base + 2] = ise
        row[base + 3] = itae
        row[base + 4] = max_ae
        if last_out < 0:
            row[base + 5] = 0.0
        elif last_out == i1 - 1:
            row[base + 5] = math.nan
        else:
            row[base + 5] = t[last_out + 1] - t0
        if case == 1:
            row[base + 6] = max(0.0, peak / abs(dr) * 100)
        elif case == 2:
            row[base + 6] = max(0.0, peak / ae0 * 100)
        else:
            row[base + 6] = math.nan
        row[base + 7] = energy
        row[base + 8] = tv
        # hf_power (metrics.hf_power) from the lane's own DFT sums
        hf = math.nan
        if df == df and HF_CUTOFF_HZ < 0.5 * fs:
            hf = _hf_power(u_, i0, i1, nper, hop, cos_t, sin_t, weight, win, work)
        if hf != hf:
            row[base + 10] = math.nan
            row[base + 11] = math.nan
        else:
            power = hf / nseg / (fs * wsum2) * df
            mean_d = dsum / n
            var = max(dsq / n - mean_d * mean_d, 0.0)
            row[base + 10] = power
            constant = (umax - umin) <= _ROUNDING * uabs
            row[base + 11] = min(1.0, power / var) if var > 0.0 and not constant else math.nan
        # control_rate_tv and udot_sign_changes_per_s of the forward difference
        # (metrics.channel_metrics)
        tol = max(SIGN_REL_TOL * mag_max, _ROUNDING * uabs / step)
        changes = 0
        prev = 0.0
        rate_tv = 0.0
        rate_p = 0.0
        for i in range(i0, i1 - 1):
            rate = (u_[i + 1] - u_[i]) / step
            if i > i0:
                rate_tv += abs(rate - rate_p)
            rate_p = rate
            if abs(rate) > tol:
                sr = 1.0 if rate > 0 else -1.0
                if prev != 0.0 and sr != prev:
                    changes += 1
                prev = sr
        row[base + 9] = rate_tv
        row[base + 12] = changes / (t[i1 - 2] - t0)
        row[base + 13] = _worst_reaching(s_, t, tk, starts, ends)
    # vehicle: rotor thrusts of the applied inputs (plant.thrusts_of with the plant's mixer)
    inv_c = w[(lanes.R_P + lanes.Q_INV_C) * L + b]
    inv_arm = w[(lanes.R_P + lanes.Q_INV_ARM) * L + b]
    u0_ = rb[lanes.REC_U * L + b]
    u1_ = rb[(lanes.REC_U + 1) * L + b]
    u2_ = rb[(lanes.REC_U + 2) * L + b]
    u3_ = rb[(lanes.REC_U + 3) * L + b]
    fmax = -math.inf
    fmin = math.inf
    for i in range(i0, i1):
        a = 0.5 * (u3_[i] + u2_[i] * inv_c)
        bb = 0.5 * (u3_[i] - u2_[i] * inv_c)
        f1 = 0.5 * (a - u0_[i] * inv_arm)
        f2 = 0.5 * (bb + u1_[i] * inv_arm)
        f3 = 0.5 * (a + u0_[i] * inv_arm)
        f4 = 0.5 * (bb - u1_[i] * inv_arm)
        fmax = max(fmax, max(max(f1, f2), max(f3, f4)))
        fmin = min(fmin, min(min(f1, f2), min(f3, f4)))
    row[4 * _NM] = fmax
    row[4 * _NM + 1] = fmin


@numba.njit(cache=True, error_model="numpy")
def _worst_reaching(sig, t, tk, starts, ends):
    """max of metrics.reaching_times over the transients (NaN if any is NaN or none):
    each segment in one pass. The band max(rel * peak, floor) only grows with the running
    peak, and a new peak above the floor lies outside its own band and after every earlier
    sample, so the last sample outside the final band is the last one outside the running
    band at its time."""
    if tk.size == 0:
        return math.nan
    worst = -math.inf
    for k in range(tk.size):
        a, z = starts[k], ends[k]
        if z <= a:
            return math.nan
        peak = 0.0
        half = REACHING_FLOOR
        last = -1
        for i in range(a, z):
            m = abs(sig[i])
            if m > peak:
                peak = m
                half = max(REACHING_REL_BAND * peak, REACHING_FLOOR)
            if m > half:
                last = i
        if last < 0:
            v = max(0.0, t[a] - tk[k])
        elif last < z - 1:
            v = t[last + 1] - tk[k]
        else:
            return math.nan
        worst = max(worst, v)
    return worst
