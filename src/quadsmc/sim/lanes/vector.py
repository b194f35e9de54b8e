"""The pieces of the lane loop's body (inlined, straight-line, vectorised by LLVM): the
numba-inlined log and fifth root, the LLVM function attributes (`_wide_vectors`,
`_inline_into_callers`), the residual rotor speed, the two sliding layers, the adaptation
and the held signs."""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.extending import intrinsic

from quadsmc.controllers.base import sgn
from quadsmc.core.jit import FASTMATH, jit
from quadsmc.core.vmath import _exp_reduced, vlog, vpow, vrfifth
from quadsmc.sim.lanes.rows import (
    LP_AFLOOR,
    LP_ALEAK,
    LP_ALPHA,
    LP_ATHR,
    LP_BETA,
    LP_ETA,
    LP_GAMMA,
    LP_R1C,
    LP_R2C,
    LP_SEPS,
    LP_THR,
    LP_V,
    R_C,
    R_REF,
    R_SB,
    L,
)

#: numba-level inlining for log and the fifth root, which LLVM leaves calls in the lane
#: loop (a call stops its vectorisation); everything else is small enough for LLVM's own
#: inliner.
_inline = numba.njit(
    cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False, inline="always"
)


_ilog = _inline(vlog.py_func)


_irfifth = _inline(vrfifth.py_func)


@_inline
def _pows(x, g):
    """(x^g, x^(g - 1)) for x >= 0, by log and exp: the second replaces the division
    x^g / x of dphi (eq. 40)."""
    q = _exp_mid((g - 1.0) * _ilog(x))
    return (0.0 if x == 0.0 else q * x), q


@_inline
def _fifths(x, p):
    """`_pows` for g = p / 5 (p = 3 or 4: the terminal exponents 0.6 and 0.8 in fifths),
    from z = x^(-1/5) (`quadsmc.core.vmath.vrfifth`): x^(g - 1) = z^(5 - p), no logarithm,
    exponential or division; about half the time of `_pows`, within 4 ulp. At x = 0:
    (0, inf)."""
    z = _irfifth(x)
    q = z * z if p == 3 else z
    return (0.0 if x == 0.0 else q * x), q


@_inline
def _exp_mid(y):
    """`quadsmc.core.vmath.vexp` for |y| <= 708, where 2^k is one normal number (y is
    clamped there): the same values without the two-step scaling that denormal results
    need. (g - 1) log|s| stays within +-372 for g in [0.5, 1.5] and every finite s."""
    p, k = _exp_reduced(min(max(y, -708.0), 708.0))
    return p * np.int64((k + 1023) << 52).view(np.float64)


def _function_attribute(attr, doc):
    """An intrinsic that adds the LLVM function attribute ``attr`` to the function that
    calls it (numba offers no per-function switch for either use below)."""

    def add(typingctx):
        def codegen(context, builder, sig, args):
            try:  # llvmlite checks names against a list without string attributes
                set.add(builder.function.attributes, attr)
            except Exception:  # noqa: BLE001 (a later llvmlite: slower, still correct)
                pass
            return context.get_dummy_value()

        return numba.types.none(), codegen

    add.__name__ = add.__qualname__ = "_" + "".join(c if c.isalnum() else "_" for c in attr)
    add.__doc__ = doc
    return intrinsic(add)


_wide_vectors = _function_attribute(
    '"prefer-vector-width"="512"',
    """Ask LLVM for 512-bit vectors in the function that calls this (where the CPU has
    them). LLVM's x86 default is 256 bits even on AVX-512 CPUs, and numba's process-wide
    switch (``NUMBA_CPU_FEATURES``) would change every compiled function and the cache key.
    Without AVX-512 the attribute changes nothing.""",
)


_inline_into_callers = _function_attribute(
    "alwaysinline",
    """Have LLVM inline the function that calls this into its callers (the stage into the
    block's step loop). Too large for LLVM's own threshold, a stage stayed a call, whose
    prologue re-broadcast some 60 polynomial and layout constants to the stack at every
    call (four per step and block); inlined, they are set once per block. Measured 12-15 %
    off a step (docs/performance.md, fifth round).""",
)


# ---- the vector body's pieces (inlined by LLVM) -----------------------------------------
@jit
def _signed_speed(f, inv_k):
    w = math.sqrt(abs(f) * inv_k)
    return w if f >= 0.0 else -w


@jit
def _residual(u0, u1, u2, u3, inv_c, inv_arm, inv_k):
    """Omega of eq. (18) from the generalised input (plant.residual_rotor_speed)."""
    a = 0.5 * (u3 + u2 * inv_c)
    bb = 0.5 * (u3 - u2 * inv_c)
    f1 = 0.5 * (a - u0 * inv_arm)
    f2 = 0.5 * (bb + u1 * inv_arm)
    f3 = 0.5 * (a + u0 * inv_arm)
    f4 = 0.5 * (bb - u1 * inv_arm)
    return (
        _signed_speed(f2, inv_k)
        + _signed_speed(f4, inv_k)
        - _signed_speed(f1, inv_k)
        - _signed_speed(f3, inv_k)
    )


@jit
def _surface(W, b, i, y_i, dy_i, zeta, integ, acc, rshared, ref):
    """Channel i's backstepping errors and first sliding layer (asotbsmc.derivative):
    (e, z1, z2, mu'', s, s'). With ``rshared`` (a compile-time constant) the reference is
    the block's, passed as values ``ref`` (a load from a fixed place of W in the lane loop
    stops its vectorisation), else each lane's rows."""
    c = R_C * L + b
    if rshared:
        r0, r1, r2, r3 = ref
    else:
        rr = (R_REF + 4 * i) * L + b
        r0, r1, r2, r3 = W[rr], W[rr + L], W[rr + 2 * L], W[rr + 3 * L]
    alpha = W[c + (LP_ALPHA + i) * L]
    eta = W[c + (LP_ETA + i) * L]
    e = y_i - r0
    edot = dy_i - r1
    eddot = acc - r2
    mu = -zeta + r1 - alpha * e
    mudot = -e + r2 - alpha * edot
    muddot = -edot + r3 - alpha * eddot
    z1 = dy_i - mu
    z2 = acc - mudot
    return e, z1, z2, muddot, z1 + eta * integ, z2 + eta * z1


@jit
def _second(W, b, i, s, sdot, z2, muddot, pw, pm1, sing):
    """Channel i's second layer sigma and the bracket of eq. (40) without -f' - g'u and
    the switching terms, given pw = |s|^gamma and pm1 = |s|^(gamma - 1)."""
    c = R_C * L + b
    eta = W[c + (LP_ETA + i) * L]
    beta = W[c + (LP_BETA + i) * L]
    gam = W[c + (LP_GAMMA + i) * L]
    eps_s = W[c + LP_SEPS * L]
    abs_s = abs(s)
    if sing == 0 and abs_s < eps_s:
        r1c = W[c + (LP_R1C + i) * L]
        r2c = W[c + (LP_R2C + i) * L]
        phi = r1c * s + r2c * s * abs_s
        dphi = r1c + 2.0 * r2c * abs_s
    elif abs_s > 0.0:
        phi = math.copysign(pw, s)
        if sing == 1 and abs_s < eps_s:
            dphi = W[c + (LP_THR + i) * L]
        else:
            dphi = gam * pm1
    else:
        phi = 0.0
        dphi = W[c + (LP_THR + i) * L] if sing == 1 else 0.0
    sigma = sdot + beta * phi
    if sing == 2 and abs_s == 0.0 and sdot != 0.0 and sigma != 0.0:
        dphi = gam * vpow(abs(sigma), gam - 1.0)
    return sigma, muddot - eta * z2 - beta * dphi * sdot


@jit
def _adapt(W, b, i, khat, asig, law, adapt):
    """k_hat' (asotbsmc._adaptation)."""
    c = R_C * L + b
    v = W[c + (LP_V + i) * L]
    if adapt == 0:
        return 0.0
    if law == 0:
        return v * asig
    if law == 1:
        dk = v * asig * sgn(asig - W[c + LP_ATHR * L])
        return 0.0 if khat <= W[c + LP_AFLOOR * L] and dk < 0.0 else dk
    if law == 2:
        return v * asig if asig > W[c + LP_ATHR * L] else 0.0
    return v * asig - W[c + LP_ALEAK * L] * (khat - W[c + LP_AFLOOR * L])


@jit
def _sign(W, b, k, v, held, h):
    """sgn(v), or the sign held over the RK4 step (h = 1 stores it, h = 2 reads it)."""
    if not held:
        return sgn(v)
    o = (R_SB + k) * L + b
    s = W[o] if h == 2 else sgn(v)
    W[o] = s
    return s
