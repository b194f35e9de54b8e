"""The specialised block integrator (`kernel_for`, `_build`): one compiled stage and step
loop per option set (`LaneOptions`), its switches compile-time constants of a closure.
Straight-line kernel code, long because the whole closed loop of one lane is written out
in the stage so that LLVM vectorises it over the lanes (see `quadsmc.sim.lanes`)."""

from __future__ import annotations

import math
import threading

import numba
import numpy as np

from quadsmc.core.jit import FASTMATH, function_copy
from quadsmc.core.vmath import vsincos
from quadsmc.inputs.disturbances import DIST_RATE_SINE, DR
from quadsmc.inputs.references import N_REF
from quadsmc.sim.lanes.plant import _disturbances, _ideal_plant
from quadsmc.sim.lanes.rows import (
    CHUNK,
    LP_B1,
    LP_B2,
    LP_GAMMA,
    LP_IX,
    LP_IY,
    LP_IZ,
    LP_LAM0,
    LP_LAM1,
    LP_LIP,
    LP_NEPS,
    LP_TMAX,
    LP_TMIN,
    LP_USE_UN,
    LS_INT,
    LS_K,
    LS_RED0,
    LS_RED1,
    LS_U,
    LS_ZETA,
    N_REC,
    NY,
    Q_G,
    Q_GX,
    Q_GY,
    Q_IIX,
    Q_IIY,
    Q_IIZ,
    Q_IM,
    Q_INV_ARM,
    Q_INV_C,
    Q_INV_K,
    Q_RX,
    Q_RY,
    Q_RZ,
    R_A,
    R_C,
    R_DT,
    R_K,
    R_LIVE,
    R_M,
    R_P,
    R_RS,
    R_SIG,
    R_UB,
    R_Y,
    REC_BUF,
    L,
)
from quadsmc.sim.lanes.steps import (
    _diverged,
    _flush,
    _interval,
    _put,
    _record,
    _record_input,
    _ref16,
    _save,
    _save_means,
    _start,
    _table_inputs,
    _time_inputs,
    _time_table,
    _update,
    _weigh,
)
from quadsmc.sim.lanes.vector import (
    _adapt,
    _fifths,
    _inline_into_callers,
    _pows,
    _residual,
    _second,
    _sign,
    _surface,
    _wide_vectors,
)


def kernel_for(key):
    """The compiled block integrator for one option set (`LaneOptions`); compiled once
    per process and option set (cached on disk by numba). Its ``serial`` attribute is the
    same integrator on the calling thread only, the GIL released."""
    fn = _KERNELS.get(key)
    if fn is None:
        with _KERNELS_LOCK:  # Monte Carlo chunks in threads ask for it at once
            fn = _KERNELS.get(key)
            if fn is None:
                fn = _KERNELS[key] = _build(*key)
    return fn


_KERNELS: dict = {}


_KERNELS_LOCK = threading.Lock()


def _build(SRC, SING, NREG, LAW, ADAPT, HELD, MASK, SAME_OMEGA, RSHARED, FIFTHS):
    NA = NY if SRC == 2 else LS_RED0  # states that move (the differentiator's only if used)
    RS0 = (MASK & 1) != 0
    RS1 = (MASK & 2) != 0
    RS2 = (MASK & 4) != 0
    RS3 = (MASK & 8) != 0
    RS4 = (MASK & 16) != 0
    RS5 = (MASK & 32) != 0

    def stage(W, dt, c_in, st, h, q):
        """One RK4 stage of every lane: the closed loop at Y + c_in K, then the stage's
        share of the update (st 0..3: A = k1, A += 2 k, A += 2 k, Y += dt/6 (A + k4)).
        ``h``: how sgn() is held (see `_sign`); ``q``: the block's reference (16 values,
        with RSHARED)."""
        _wide_vectors()
        _inline_into_callers()
        dt6 = dt / 6.0
        (q0, q1, q2, q3, q4, q5, q6, q7, q8, q9, q10, q11, q12, q13, q14, q15) = q
        for b in range(L):
            y0 = W[(R_Y + 0) * L + b] + c_in * W[(R_K + 0) * L + b]
            y1 = W[(R_Y + 1) * L + b] + c_in * W[(R_K + 1) * L + b]
            y2 = W[(R_Y + 2) * L + b] + c_in * W[(R_K + 2) * L + b]
            y3 = W[(R_Y + 3) * L + b] + c_in * W[(R_K + 3) * L + b]
            y6 = W[(R_Y + 6) * L + b] + c_in * W[(R_K + 6) * L + b]
            y7 = W[(R_Y + 7) * L + b] + c_in * W[(R_K + 7) * L + b]
            y8 = W[(R_Y + 8) * L + b] + c_in * W[(R_K + 8) * L + b]
            y9 = W[(R_Y + 9) * L + b] + c_in * W[(R_K + 9) * L + b]
            y10 = W[(R_Y + 10) * L + b] + c_in * W[(R_K + 10) * L + b]
            y11 = W[(R_Y + 11) * L + b] + c_in * W[(R_K + 11) * L + b]
            zt0 = W[(R_Y + LS_ZETA) * L + b] + c_in * W[(R_K + LS_ZETA) * L + b]
            zt1 = W[(R_Y + LS_ZETA + 1) * L + b] + c_in * W[(R_K + LS_ZETA + 1) * L + b]
            zt2 = W[(R_Y + LS_ZETA + 2) * L + b] + c_in * W[(R_K + LS_ZETA + 2) * L + b]
            zt3 = W[(R_Y + LS_ZETA + 3) * L + b] + c_in * W[(R_K + LS_ZETA + 3) * L + b]
            in0 = W[(R_Y + LS_INT) * L + b] + c_in * W[(R_K + LS_INT) * L + b]
            in1 = W[(R_Y + LS_INT + 1) * L + b] + c_in * W[(R_K + LS_INT + 1) * L + b]
            in2 = W[(R_Y + LS_INT + 2) * L + b] + c_in * W[(R_K + LS_INT + 2) * L + b]
            in3 = W[(R_Y + LS_INT + 3) * L + b] + c_in * W[(R_K + LS_INT + 3) * L + b]
            u0 = W[(R_Y + LS_U) * L + b] + c_in * W[(R_K + LS_U) * L + b]
            u1 = W[(R_Y + LS_U + 1) * L + b] + c_in * W[(R_K + LS_U + 1) * L + b]
            u2 = W[(R_Y + LS_U + 2) * L + b] + c_in * W[(R_K + LS_U + 2) * L + b]
            u3 = W[(R_Y + LS_U + 3) * L + b] + c_in * W[(R_K + LS_U + 3) * L + b]
            kh0 = W[(R_Y + LS_K) * L + b] + c_in * W[(R_K + LS_K) * L + b]
            kh1 = W[(R_Y + LS_K + 1) * L + b] + c_in * W[(R_K + LS_K + 1) * L + b]
            kh2 = W[(R_Y + LS_K + 2) * L + b] + c_in * W[(R_K + LS_K + 2) * L + b]
            kh3 = W[(R_Y + LS_K + 3) * L + b] + c_in * W[(R_K + LS_K + 3) * L + b]
            p = R_P * L + b
            m = R_M * L + b
            c = R_C * L + b
            sphi, cphi = vsincos(y0)
            stheta, ctheta = vsincos(y1)

            # controller output: the integrated control, thrust held within its bounds
            uo3 = min(max(u3, W[c + LP_TMIN * L]), W[c + LP_TMAX * L])

            # disturbances (eq. 62) and the plant, eqs. (16)-(20)
            dist = _disturbances(W, b, y6, y7, y8, y9, y10, y11, RS0, RS1, RS2, RS3, RS4, RS5)
            om, a0, a1, a2, a3, a4, a5 = _ideal_plant(
                W, p, y6, y7, y8, u0, u1, u2, uo3, dist, sphi, cphi, stheta, ctheta
            )

            # the controller (asotbsmc.derivative, second layer, Omega' neglected)
            if SAME_OMEGA:
                omm = om  # the same mixer and rotors, the same (unbounded) thrust
            else:
                omm = _residual(
                    u0, u1, u2, u3, W[m + Q_INV_C * L], W[m + Q_INV_ARM * L], W[m + Q_INV_K * L]
                )
            gn0 = W[m + Q_IIX * L]
            gn1 = W[m + Q_IIY * L]
            gn2 = W[m + Q_IIZ * L]
            gn3 = ctheta * cphi * W[m + Q_IM * L]
            if SRC == 0:
                c0 = a0
                c1 = a1
                c2 = a2
                c3 = a3
            elif SRC == 1:
                c0 = y7 * y8 * W[m + Q_RX * L] - W[m + Q_GX * L] * y7 * omm + gn0 * u0
                c1 = y6 * y8 * W[m + Q_RY * L] + W[m + Q_GY * L] * y6 * omm + gn1 * u1
                c2 = y6 * y7 * W[m + Q_RZ * L] + gn2 * u2
                c3 = -W[m + Q_G * L] + gn3 * u3
            else:
                c0 = W[(R_Y + LS_RED1) * L + b] + c_in * W[(R_K + LS_RED1) * L + b]
                c1 = W[(R_Y + LS_RED1 + 1) * L + b] + c_in * W[(R_K + LS_RED1 + 1) * L + b]
                c2 = W[(R_Y + LS_RED1 + 2) * L + b] + c_in * W[(R_K + LS_RED1 + 2) * L + b]
                c3 = W[(R_Y + LS_RED1 + 3) * L + b] + c_in * W[(R_K + LS_RED1 + 3) * L + b]
                rd0 = W[(R_Y + LS_RED0) * L + b] + c_in * W[(R_K + LS_RED0) * L + b]
                rd1 = W[(R_Y + LS_RED0 + 1) * L + b] + c_in * W[(R_K + LS_RED0 + 1) * L + b]
                rd2 = W[(R_Y + LS_RED0 + 2) * L + b] + c_in * W[(R_K + LS_RED0 + 2) * L + b]
                rd3 = W[(R_Y + LS_RED0 + 3) * L + b] + c_in * W[(R_K + LS_RED0 + 3) * L + b]
                lam0 = W[c + LP_LAM0 * L]
                lam1 = W[c + LP_LAM1 * L]
                er0 = rd0 - y6
                er1 = rd1 - y7
                er2 = rd2 - y8
                er3 = rd3 - y9
                sg0 = _sign(W, b, 4, er0, HELD, h)
                sg1 = _sign(W, b, 5, er1, HELD, h)
                sg2 = _sign(W, b, 6, er2, HELD, h)
                sg3 = _sign(W, b, 7, er3, HELD, h)
                lp0 = W[c + LP_LIP * L]
                lp1 = W[c + (LP_LIP + 1) * L]
                lp2 = W[c + (LP_LIP + 2) * L]
                lp3 = W[c + (LP_LIP + 3) * L]
                dr00 = -lam1 * math.sqrt(abs(lp0 * abs(er0))) * sg0 + c0
                dr01 = -lam1 * math.sqrt(abs(lp1 * abs(er1))) * sg1 + c1
                dr02 = -lam1 * math.sqrt(abs(lp2 * abs(er2))) * sg2 + c2
                dr03 = -lam1 * math.sqrt(abs(lp3 * abs(er3))) * sg3 + c3
                dr10 = -lam0 * lp0 * sg0
                dr11 = -lam0 * lp1 * sg1
                dr12 = -lam0 * lp2 * sg2
                dr13 = -lam0 * lp3 * sg3

            e0, z10, z20, md0, sf0, sd0 = _surface(
                W, b, 0, y0, y6, zt0, in0, c0, RSHARED, (q0, q1, q2, q3)
            )
            e1, z11, z21, md1, sf1, sd1 = _surface(
                W, b, 1, y1, y7, zt1, in1, c1, RSHARED, (q4, q5, q6, q7)
            )
            e2, z12, z22, md2, sf2, sd2 = _surface(
                W, b, 2, y2, y8, zt2, in2, c2, RSHARED, (q8, q9, q10, q11)
            )
            e3, z13, z23, md3, sf3, sd3 = _surface(
                W, b, 3, y3, y9, zt3, in3, c3, RSHARED, (q12, q13, q14, q15)
            )
            as0 = abs(sf0)
            as1 = abs(sf1)
            as2 = abs(sf2)
            as3 = abs(sf3)
            if FIFTHS:
                pw0, pm0 = _fifths(as0, FIFTHS)
                pw1, pm1 = _fifths(as1, FIFTHS)
                pw2, pm2 = _fifths(as2, FIFTHS)
                pw3, pm3 = _fifths(as3, FIFTHS)
            else:
                pw0, pm0 = _pows(as0, W[c + LP_GAMMA * L])
                pw1, pm1 = _pows(as1, W[c + (LP_GAMMA + 1) * L])
                pw2, pm2 = _pows(as2, W[c + (LP_GAMMA + 2) * L])
                pw3, pm3 = _pows(as3, W[c + (LP_GAMMA + 3) * L])
            sig0, br0 = _second(W, b, 0, sf0, sd0, z20, md0, pw0, pm0, SING)
            sig1, br1 = _second(W, b, 1, sf1, sd1, z21, md1, pw1, pm1, SING)
            sig2, br2 = _second(W, b, 2, sf2, sd2, z22, md2, pw2, pm2, SING)
            sig3, br3 = _second(W, b, 3, sf3, sd3, z23, md3, pw3, pm3, SING)
            bsum = W[c + LP_B1 * L] * abs(zt0) + W[c + LP_B2 * L] * abs(e0)
            bsum += W[c + (LP_B1 + 1) * L] * abs(zt1) + W[c + (LP_B2 + 1) * L] * abs(e1)
            bsum += W[c + (LP_B1 + 2) * L] * abs(zt2) + W[c + (LP_B2 + 2) * L] * abs(e2)
            bsum += W[c + (LP_B1 + 3) * L] * abs(zt3) + W[c + (LP_B2 + 3) * L] * abs(e3)
            norm2 = sig0 * sig0
            norm2 += sig1 * sig1
            norm2 += sig2 * sig2
            norm2 += sig3 * sig3
            if NREG == 0:
                nden = norm2 + W[c + LP_NEPS * L]
            else:
                nden = max(norm2, W[c + LP_NEPS * L])

            # f' along the motion (Omega held) and -g_4' u_4
            fd0 = -((c1 * y8 + y7 * c2) * W[m + Q_RX * L] - W[m + Q_GX * L] * c1 * omm)
            fd1 = -((c0 * y8 + y6 * c2) * W[m + Q_RY * L] + W[m + Q_GY * L] * c0 * omm)
            fd2 = -(c0 * y7 + y6 * c1) * W[m + Q_RZ * L]
            gdot3 = -(stheta * cphi * y7 + ctheta * sphi * y6) * W[m + Q_IM * L]
            fd3 = -gdot3 * u3
            s0 = _sign(W, b, 0, sig0, HELD, h)
            s1 = _sign(W, b, 1, sig1, HELD, h)
            s2 = _sign(W, b, 2, sig2, HELD, h)
            s3 = _sign(W, b, 3, sig3, HELD, h)
            # 1 / nden and 1 / g_4 from one division; g_1..3 are constants whose
            # reciprocals (the design model's inertias) are per-lane data
            rg = 1.0 / (nden * gn3)
            inv_norm = rg * gn3
            un = W[c + LP_USE_UN * L] * bsum * inv_norm
            du0 = (fd0 + br0 - kh0 * s0 - un * sig0) * W[c + LP_IX * L]
            du1 = (fd1 + br1 - kh1 * s1 - un * sig1) * W[c + LP_IY * L]
            du2 = (fd2 + br2 - kh2 * s2 - un * sig2) * W[c + LP_IZ * L]
            du3 = (fd3 + br3 - kh3 * s3 - un * sig3) * (rg * nden)
            dk0 = _adapt(W, b, 0, kh0, abs(sig0), LAW, ADAPT)
            dk1 = _adapt(W, b, 1, kh1, abs(sig1), LAW, ADAPT)
            dk2 = _adapt(W, b, 2, kh2, abs(sig2), LAW, ADAPT)
            dk3 = _adapt(W, b, 3, kh3, abs(sig3), LAW, ADAPT)
            dz3 = e3
            di3 = z13
            # anti-windup of the thrust (inactive with infinite bounds)
            if (u3 >= W[c + LP_TMAX * L] and du3 > 0.0) or (u3 <= W[c + LP_TMIN * L] and du3 < 0.0):
                du3 = 0.0
                dz3 = 0.0
                di3 = 0.0

            W[(R_SIG + 0) * L + b] = sig0
            W[(R_SIG + 1) * L + b] = sig1
            W[(R_SIG + 2) * L + b] = sig2
            W[(R_SIG + 3) * L + b] = sig3
            # the input the plant got at this stage, RK4-weighted into the step's sum
            # (weights 1, 2, 2, 1; the interval's average is taken in the block loop)
            _weigh(W, b, 0, u0, st)
            _weigh(W, b, 1, u1, st)
            _weigh(W, b, 2, u2, st)
            _weigh(W, b, 3, uo3, st)

            # the stage's derivative, and its share of the RK4 update
            _put(W, b, 0, y6, st, dt6)
            _put(W, b, 1, y7, st, dt6)
            _put(W, b, 2, y8, st, dt6)
            _put(W, b, 3, y9, st, dt6)
            _put(W, b, 4, y10, st, dt6)
            _put(W, b, 5, y11, st, dt6)
            _put(W, b, 6, a0, st, dt6)
            _put(W, b, 7, a1, st, dt6)
            _put(W, b, 8, a2, st, dt6)
            _put(W, b, 9, a3, st, dt6)
            _put(W, b, 10, a4, st, dt6)
            _put(W, b, 11, a5, st, dt6)
            _put(W, b, LS_ZETA, e0, st, dt6)
            _put(W, b, LS_ZETA + 1, e1, st, dt6)
            _put(W, b, LS_ZETA + 2, e2, st, dt6)
            _put(W, b, LS_ZETA + 3, dz3, st, dt6)
            _put(W, b, LS_INT, z10, st, dt6)
            _put(W, b, LS_INT + 1, z11, st, dt6)
            _put(W, b, LS_INT + 2, z12, st, dt6)
            _put(W, b, LS_INT + 3, di3, st, dt6)
            _put(W, b, LS_U, du0, st, dt6)
            _put(W, b, LS_U + 1, du1, st, dt6)
            _put(W, b, LS_U + 2, du2, st, dt6)
            _put(W, b, LS_U + 3, du3, st, dt6)
            _put(W, b, LS_K, dk0, st, dt6)
            _put(W, b, LS_K + 1, dk1, st, dt6)
            _put(W, b, LS_K + 2, dk2, st, dt6)
            _put(W, b, LS_K + 3, dk3, st, dt6)
            if SRC == 2:
                _put(W, b, LS_RED0, dr00, st, dt6)
                _put(W, b, LS_RED0 + 1, dr01, st, dt6)
                _put(W, b, LS_RED0 + 2, dr02, st, dt6)
                _put(W, b, LS_RED0 + 3, dr03, st, dt6)
                _put(W, b, LS_RED1, dr10, st, dt6)
                _put(W, b, LS_RED1 + 1, dr11, st, dt6)
                _put(W, b, LS_RED1 + 2, dr12, st, dt6)
                _put(W, b, LS_RED1 + 3, dr13, st, dt6)

    KEY = (SRC, SING, NREG, LAW, ADAPT, HELD, MASK, SAME_OMEGA, RSHARED, FIFTHS)
    stage = numba.njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)(
        function_copy(stage, cache_name(stage, KEY))
    )
    return drivers(stage, NA, HELD, RSHARED, KEY)


def cache_name(fn, key) -> str:
    """``fn``'s qualified name with the option set ``key`` (numbers) in it: each option
    set's compiled functions get cache files of their own. numba keeps one index of cache
    entries per function name, and two processes that compile different option sets of one
    name at once (the test workers, `quadsmc compile`'s two processes) can cross-link the
    index and the machine code (measured: one baseline law's kernel loaded another's)."""
    return fn.__qualname__ + "_" + "_".join(str(int(k)) for k in key)


def drivers(stage, NA, HELD, RSHARED, KEY, NS=NY):
    """The block loop and the batch driver around a lane ``stage`` (its option set's, or
    a baseline's: `quadsmc.sim.lanes.baselines`): compiled per ``KEY``, which keys
    numba's cache. ``NA``: the states that move (the update's rows); ``NS``: the states
    checked against their limits (a baseline's 12 + N_CSTATE); ``HELD``: sgn() held over
    each step; ``RSHARED``: every run has the same reference table."""

    def block(
        W,
        rtab,
        dtab,
        dshared,
        r0,
        n_runs,
        t0,
        dt,
        n0,
        n1,
        n_steps,
        save_every,
        saved,
        means,
        info,
        tmp,
        tab,
        damp,
        dofs,
        rec,
        buf,
    ):
        """RK4 steps n0 .. n1 - 1 (of ``n_steps``) for the runs r0 .. r0 + LANES - 1 of
        block array W. ``tab``: the time inputs of these steps (`_time_table`), or an
        empty array to evaluate them here (runs that differ in more than amplitudes).
        ``rec`` (N_REC * LANES, n_save), unless empty: record the signals `_record` lists
        at every saved sample instead of saving states (only the initial one) and input
        averages. ``means``: each lane's average input over each saved interval, as
        `quadsmc.sim.scalar.integrate_one` computes it (not written when recording: the record
        holds them)."""
        if KEY[0] < 0:  # never: KEY is referenced so that it keys numba's cache
            return
        _wide_vectors()
        if n0 == 0:
            for b in range(L):
                if W[R_LIVE * L + b] != 0.0:
                    _start(W, b, r0 + b, saved, info)
            for k in range(NA * L):
                W[R_K * L + k] = 0.0
                W[R_A * L + k] = 0.0  # the RK4 sums start empty (`_put`, `_weigh`)
            for k in range(4 * L):
                W[R_UB * L + k] = 0.0
        n_live = 0
        for b in range(L):
            if W[R_LIVE * L + b] == 1.0:
                n_live += 1
        if n_live == 0:
            return
        table = tab.shape[0] > 0
        recording = rec.shape[0] > 0
        h1 = 1 if HELD else 0
        h2 = 2 if HELD else 0
        half = 0.5 * dt
        for n in range(n0, n1):
            t = t0 + n * dt
            # one call site of the stage in the step loop, with a run-time stage number
            # (constants would compile one stage per value; inlined, the stage is
            # compiled here and once more for the last sample below)
            for st in range(4):
                k = 0 if st == 0 else (1 if st < 3 else 2)
                if table:
                    if st != 2:
                        _table_inputs(W, tab, n - n0, k, damp, dofs, r0)
                elif st != 2:
                    _time_inputs(
                        W,
                        t + (0.0 if k == 0 else (half if k == 1 else dt)),
                        rtab,
                        dtab,
                        r0,
                        n_runs,
                        RSHARED,
                        dshared,
                        tmp,
                    )
                c_in = 0.0 if st == 0 else (half if st < 3 else dt)
                q = _ref16(tab[n - n0, k]) if table else _ref16(tmp)
                _stage_(W, dt, c_in, st, h1 if st == 0 else h2, q)
                if st == 0 and recording and n % save_every == 0:
                    _record(W, n // save_every, buf)  # f(t_n, y_n) is the sample's
            done = n % save_every  # steps of this saved interval before this one
            if _update(W, NA, NS, dt / 6.0) > 0:
                # lanes that fail now get the average of the interval's earlier steps
                n_live = _diverged(
                    W,
                    r0,
                    n,
                    t + dt,
                    info,
                    n_live,
                    n // save_every,
                    1.0 / (6.0 * done) if done > 0 else 0.0,
                    means,
                )
                if n_live == 0:
                    if recording and done > 0:
                        _record_input(W, rec, n // save_every, 1.0 / (6.0 * done), buf)
                    if recording:
                        _flush(rec, n // save_every + 1, buf)
                    return
            _interval(W, done)
            if (n + 1) % save_every == 0:
                row = (n + 1) // save_every
                scale = 1.0 / (6.0 * save_every)
                if recording:
                    _record_input(W, rec, row - 1, scale, buf)
                else:
                    _save(W, r0, row, saved)
                    _save_means(W, r0, row - 1, scale, means)
        if n1 == n_steps and n_steps % save_every != 0:
            # the last saved sample's interval is cut short by t_final
            last = n_steps // save_every
            scale = 1.0 / (6.0 * (n_steps % save_every))
            if recording:
                _record_input(W, rec, last, scale, buf)
            else:
                _save_means(W, r0, last, scale, means)
        if recording and n1 == n_steps and n_steps % save_every == 0:
            # the last sample has no step after it: one more evaluation at t_N (its input:
            # the one applied at that instant)
            _time_inputs(W, t0 + n_steps * dt, rtab, dtab, r0, n_runs, RSHARED, dshared, tmp)
            _stage_(W, dt, 0.0, 0, h1, _ref16(tmp))
            _record(W, n_steps // save_every, buf)
        if recording and n1 == n_steps:
            _flush(rec, (n_steps // save_every) + 1, buf)
        if n1 == n_steps:
            for b in range(L):
                if W[R_LIVE * L + b] != 0.0:
                    info[r0 + b, 3] = n_steps

    def integrate(
        W, rtab, dtab, dshared, n_runs, t0, dt, n_steps, save_every, saved, means, info, rec, ttab
    ):
        """Classical RK4 over ``n_steps`` of ``dt`` for every block of W, blocks spread
        over the cores (in the ``serial`` twin, all on the calling thread); saves every
        ``save_every``-th state, in ``means`` each saved interval's average input, and
        reports each run's (status, failing state index, failing time, steps taken) in
        ``info`` as
        `quadsmc.sim.scalar.integrate_one` does. ``rec`` (blocks, N_REC * LANES, n_save), or
        `no_record` to save states: record the signals of `_record` at the samples
        instead (``saved`` then gets the initial states only).

        When every run has the same reference and disturbance tables but for the
        amplitudes, the time inputs of ``CHUNK`` steps are evaluated once for the batch
        (`_time_table`) and the blocks advance chunk by chunk (``ttab``: `time_table` of
        the whole horizon, when the caller has it; else `no_table`); otherwise each block
        evaluates its own over the whole horizon."""
        if KEY[0] < 0:
            return
        nblk = W.shape[0]
        tmp = np.zeros((nblk, N_REF))
        shared = RSHARED and dshared
        nd = dtab.shape[1]
        damp = np.zeros((nd, nblk * L))
        for row in range(nd):
            for r in range(nblk * L):
                damp[row, r] = dtab[min(r, n_runs - 1), row, DR.amplitude]
        dofs = np.zeros(nd, dtype=np.int64)
        for row in range(nd):
            ch = int(dtab[0, row, DR.channel])
            dofs[row] = ((R_RS if int(dtab[0, row, DR.kind]) == DIST_RATE_SINE else R_DT) + ch) * L
        full = shared and ttab.shape[0] == n_steps
        tab = ttab if full else np.zeros((CHUNK if shared else 0, 3, 16 + nd))
        buf = np.zeros((nblk if rec.shape[0] == nblk else 1, REC_BUF, N_REC * L))
        # one parallel region per table chunk; one for the whole horizon when the caller
        # gave the table (fewer barriers at which a block on a slower core holds the rest)
        step = n_steps if full or not shared else CHUNK
        for n0 in range(0, n_steps, step):
            n1 = min(n0 + step, n_steps)
            if shared and not full:
                _time_table(tab, rtab[0], dtab[0], t0, dt, n0, n1, tmp[0])
            tb = tab[n0:n1] if full else tab
            for blk in numba.prange(nblk):
                _block_(
                    W[blk],
                    rtab,
                    dtab,
                    dshared,
                    blk * L,
                    n_runs,
                    t0,
                    dt,
                    n0,
                    n1,
                    n_steps,
                    save_every,
                    saved,
                    means,
                    info,
                    tmp[blk],
                    tb,
                    damp,
                    dofs,
                    rec[blk] if rec.shape[0] == nblk else rec[0],
                    buf[blk] if rec.shape[0] == nblk else buf[0],
                )

    # The callees are globals of these two functions, not closure variables: numba keys its
    # cache on a function's closure variables, and a dispatcher pickles differently in
    # every process (the cache would never hit). KEY, a closure variable, keys it instead.
    # The serial twin has a block of its own: the two drivers pass it arrays typed apart
    # (layouts), and one cached function with two signatures shares one cache index, whose
    # entries two processes compiling at once can cross-link (see `cache_name`).
    name = cache_name(block, KEY)
    block_serial = numba.njit(cache=True, error_model="numpy", _nrt=False)(
        function_copy(block, name + "_serial", _stage_=stage)
    )
    block = numba.njit(cache=True, error_model="numpy", _nrt=False)(
        function_copy(block, name, _stage_=stage)
    )
    parallel = numba.njit(cache=True, parallel=True, error_model="numpy")(
        function_copy(integrate, cache_name(integrate, KEY), _block_=block)
    )
    # the same driver on the calling thread only, the GIL released: several such calls run
    # at once in threads (quadsmc.studies.montecarlo runs its chunks so), which numba's threading
    # layers do not all allow for parallel regions
    parallel.serial = numba.njit(cache=True, nogil=True, error_model="numpy")(
        function_copy(integrate, cache_name(integrate, KEY) + "_serial", _block_=block_serial)
    )
    parallel.stage = stage
    parallel.block = block
    return parallel
