"""The compiled loops of `quadsmc.metrics.compiled`: one block of lanes per thread
(`_batch`, and `_batch_serial` on the calling thread), one lane's metrics in one pass per
channel (`_run`), the Welch power above the cutoff (`_hf_power`) and the worst reaching time
(`_worst_reaching`). Straight-line kernel code, in one module because the loops call each
other as compiled globals; `quadsmc.metrics.compiled` prepares what they share and calls
them.

The Welch power above the cutoff is a direct DFT of the bins above it (folded: x_n and
x_(N-n) share a cosine).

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

import numba
import numpy as np

from quadsmc.core.jit import function_copy
from quadsmc.metrics.effort import _ROUNDING, HF_CUTOFF_HZ, SIGN_REL_TOL
from quadsmc.metrics.formulas import METRICS
from quadsmc.metrics.reaching import REACHING_FLOOR, REACHING_REL_BAND
from quadsmc.sim import lanes

#: Metrics per channel: a lane's row holds 4 channels of them, then the vehicle's.
_NM = len(METRICS)
L = lanes.L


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
