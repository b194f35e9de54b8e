"""Elementary functions written in arithmetic only, so LLVM can vectorise them across runs.

numba's pip build has no vector math library (no SVML), so ``math.sin`` or ``x ** g``
inside a loop over runs is called once per lane. These versions use range reduction,
polynomials and exponent bit manipulation; they agree with libm to a few ulp over the
ranges the simulator uses (|x| < 1e5 for sin/cos; finite positive x for log and pow),
which tests/core/test_vmath.py checks.
"""

from __future__ import annotations

import math

import numpy as np

from quadsmc.core.jit import jit

_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.4426950408889634
_SQRT2 = 1.4142135623730951
_PIO2_1 = 1.57079632673412561417e00  # pi/2 in three parts (Cody-Waite)
_PIO2_2 = 6.07710050650619224932e-11
_PIO2_3 = 2.02226624879595063154e-21
_TWO_OVER_PI = 0.6366197723675814


@jit
def vsqrt(x):
    """sqrt(x) for x >= 0. The abs() proves the argument non-negative to LLVM, which can
    then use the vector square-root instruction instead of libm's sqrt (errno)."""
    return math.sqrt(abs(x))


# Polynomial coefficients (ascending powers), Chebyshev approximations fitted in 60-digit
# arithmetic (mpmath.chebyfit; the script is in docs/performance.md), each within 2e-18 of
# its function on its interval, far below the rounding of the final sum:
#: (exp(r) - 1 - r) / r^2 on |r| <= ln2 / 2, degree 10.
_EXP = (
    0.5,
    0.1666666666666667,
    0.04166666666666667,
    0.008333333333326136,
    0.0013888888888883748,
    0.00019841269874820627,
    2.4801587325547743e-05,
    2.7557255400206422e-06,
    2.75572736431103e-07,
    2.5105217004720745e-08,
    2.0914686968086876e-09,
)
#: (atanh(s) / s - 1) / s^2 in z = s^2, |s| <= 3 - 2 sqrt(2), degree 6.
_LOG = (
    0.3333333333333335,
    0.19999999999949722,
    0.14285714313001635,
    0.11111105565129939,
    0.09091444727837474,
    0.07665855309105386,
    0.07308292712444311,
)
#: (sin(r) - r) / r^3 in z = r^2, |r| <= pi / 4, degree 5.
_SIN = (
    -0.16666666666666666,
    0.008333333333330948,
    -0.00019841269836756774,
    2.7557316101617874e-06,
    -2.505113165023518e-08,
    1.5918115263265974e-10,
)
#: (1 - cos(r)) / r^2 in z = r^2, |r| <= pi / 4, degree 6.
_COS = (
    0.5,
    -0.04166666666666664,
    0.001388888888888077,
    -2.4801587293690305e-05,
    2.755731556524682e-07,
    -2.0875886564482672e-09,
    1.1367988423294987e-11,
)

#: (sin(r) - r) / r^3 in z = r^2, |r| <= pi / 2, degree 7 (`vsin`'s one polynomial).
_SIN_HALF = (
    -0.16666666666666666,
    0.008333333333333316,
    -0.00019841269841254966,
    2.7557319219160833e-06,
    -2.505210761669045e-08,
    1.6058977292642743e-10,
    -7.643969663988074e-13,
    2.7314368769379893e-15,
)
_INV_PI = 0.3183098861837907

# Estrin's scheme: the powers x^2, x^4 are shared, the pairs are independent, so the
# dependent chain is about log2(degree) multiply-adds instead of Horner's degree (the
# lane kernel's time was the latency of these chains, not their arithmetic).


@jit
def _estrin5(x, c):
    x2 = x * x
    return ((c[0] + c[1] * x) + (c[2] + c[3] * x) * x2) + (c[4] + c[5] * x) * (x2 * x2)


@jit
def _estrin6(x, c):
    x2 = x * x
    return ((c[0] + c[1] * x) + (c[2] + c[3] * x) * x2) + ((c[4] + c[5] * x) + c[6] * x2) * (
        x2 * x2
    )


@jit
def _estrin7(x, c):
    x2 = x * x
    return ((c[0] + c[1] * x) + (c[2] + c[3] * x) * x2) + (
        (c[4] + c[5] * x) + (c[6] + c[7] * x) * x2
    ) * (x2 * x2)


@jit
def _estrin10(x, c):
    x2 = x * x
    x4 = x2 * x2
    lo = ((c[0] + c[1] * x) + (c[2] + c[3] * x) * x2) + (
        (c[4] + c[5] * x) + (c[6] + c[7] * x) * x2
    ) * x4
    return lo + ((c[8] + c[9] * x) + c[10] * x2) * (x4 * x4)


@jit
def _exp_reduced(y):
    """(exp(r), k) with y = k ln2 + r, |r| <= ln2 / 2 (Cody-Waite): exp(y) = exp(r) 2^k."""
    k = math.floor(y * _INV_LN2 + 0.5)
    r = (y - k * _LN2_HI) - k * _LN2_LO
    return 1.0 + (r + r * r * _estrin10(r, _EXP)), np.int64(k)


@jit
def vexp(y):
    """exp(y); 0 below -745, inf above 709.8."""
    p, ki = _exp_reduced(min(max(y, -745.0), 709.78))
    # 2^k in two halves so k down to -1074 (denormals) stays representable.
    k1 = ki >> 1  # floor(k / 2) without a division's branches
    k2 = ki - k1
    s1 = np.int64((k1 + 1023) << 52).view(np.float64)
    s2 = np.int64((k2 + 1023) << 52).view(np.float64)
    out = p * s1 * s2
    return 0.0 if y < -745.0 else (math.inf if y > 709.78 else out)


@jit
def vlog(x):
    """Natural logarithm of a finite x > 0 (normal numbers); -inf at 0."""
    bits = np.float64(x).view(np.int64)
    e = ((bits >> 52) & 0x7FF) - 1023
    m = np.int64((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000).view(np.float64)
    big = m > _SQRT2
    m = 0.5 * m if big else m
    ef = float(e + 1) if big else float(e)
    s = (m - 1.0) / (m + 1.0)
    z = s * s
    # log m = 2 atanh(s) = 2 s (1 + z h(z))
    s2 = 2.0 * s
    out = ef * _LN2_HI + (s2 + (s2 * z * _estrin6(z, _LOG) + ef * _LN2_LO))
    return -math.inf if x == 0.0 else out


@jit
def vpow(x, g):
    """x ** g for x >= 0 and g > 0 (the terminal power |s|^gamma)."""
    out = vexp(g * vlog(x))
    return 0.0 if x == 0.0 else out


#: Seed of `vrfifth`: the bits of a positive double, read as an integer, are a scaled and
#: shifted log2 of it, so bits(x^(-1/5)) ~ K - bits(x) / 5 (the trick of the fast inverse
#: square root); K tuned for the smallest worst relative error of the seed, 3.2 %, over
#: the normal numbers.
_RFIFTH_K = 5.528353190182006e18


@jit
def vrfifth(x):
    """x^(-1/5) for x >= 0 without division or logarithm: from the bit seed, two steps of
    z <- z (1 - r)^(-1/5), r = 1 - x z^5, the binomial series to r^4 (a fifth-order step:
    the seed's r <= 0.17 becomes 4e-5, then below 1e-20); within 1 ulp. Subnormal x is
    scaled by 2^200 first (exactly; the seed needs a normal number), inf at 0, 0 at inf.
    For the lane kernel's |s|^gamma with gamma = 3/5 or 4/5 (`quadsmc.sim.lanes`)."""
    tiny = x < 2.2250738585072014e-308
    xs = x * 1.6069380442589903e60 if tiny else x  # 2^200
    z = np.int64(_RFIFTH_K - 0.2 * float(np.float64(xs).view(np.int64))).view(np.float64)
    for _ in range(2):  # unrolled by LLVM (a constant trip count)
        z2 = z * z
        r = 1.0 - xs * (z2 * z2 * z)
        z = z + z * (r * (0.2 + r * (0.12 + r * (0.088 + r * 0.0704))))  # one rounding
    z = z * 1099511627776.0 if tiny else z  # (x 2^200)^(-1/5) = x^(-1/5) 2^-40
    return math.inf if x == 0.0 else (0.0 if x == math.inf else z)


@jit
def vsincos(x):
    """(sin x, cos x), accurate for |x| < 1e5."""
    k = math.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    sn = r + r * z * _estrin5(z, _SIN)
    cs = 1.0 - z * _estrin6(z, _COS)
    # Quadrant q = k mod 4 by bit arithmetic (a chain of comparisons becomes a switch,
    # which stops vectorisation): odd q swaps sin and cos, the sign follows q's bits.
    q = np.int64(k) & 3
    swap = (q & 1) == 1
    s_out = (cs if swap else sn) * (1.0 - float(q & 2))
    c_out = (sn if swap else cs) * (1.0 - float((q + 1) & 2))
    return s_out, c_out


@jit
def vsin(x):
    """sin x alone, accurate for |x| < 1e5: reduced by pi (not pi/2), so one polynomial
    on |r| <= pi/2 and a sign replace `vsincos`' two polynomials and quadrant swap."""
    k = math.floor(x * _INV_PI + 0.5)
    r = ((x - k * (2.0 * _PIO2_1)) - k * (2.0 * _PIO2_2)) - k * (2.0 * _PIO2_3)
    z = r * r
    return (r + r * z * _estrin7(z, _SIN_HALF)) * (1.0 - 2.0 * float(np.int64(k) & 1))
