"""Elementary functions written in arithmetic only, so LLVM can vectorise them across runs.

numba's pip build has no vector math library (no SVML), so ``math.sin`` or ``x ** g``
inside a loop over runs is called once per lane. These versions use range reduction,
polynomials and exponent bit manipulation; they agree with libm to a few ulp over the
ranges the simulator uses (|x| < 1e5 for sin/cos; finite positive x for log and pow),
which tests/test_vmath.py checks.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit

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


@jit
def vexp(y):
    """exp(y); 0 below -745, inf above 709.8."""
    yc = min(max(y, -745.0), 709.78)
    k = math.floor(yc * _INV_LN2 + 0.5)
    r = (yc - k * _LN2_HI) - k * _LN2_LO
    # Taylor series to r^13 on |r| <= ln2/2: truncation below 1e-17.
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r + 1.0
    # 2^k in two halves so k down to -1074 (denormals) stays representable.
    ki = np.int64(k)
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
    # 2 atanh(s) = 2 (s + s^3/3 + ...), |s| <= 0.1716: terms to s^21.
    p = 1.0 / 21.0
    p = p * z + 1.0 / 19.0
    p = p * z + 1.0 / 17.0
    p = p * z + 1.0 / 15.0
    p = p * z + 1.0 / 13.0
    p = p * z + 1.0 / 11.0
    p = p * z + 1.0 / 9.0
    p = p * z + 1.0 / 7.0
    p = p * z + 1.0 / 5.0
    p = p * z + 1.0 / 3.0
    p = p * z + 1.0
    out = ef * _LN2_HI + (2.0 * s * p + ef * _LN2_LO)
    return -math.inf if x == 0.0 else out


@jit
def vpow(x, g):
    """x ** g for x >= 0 and g > 0 (the terminal power |s|^gamma)."""
    out = vexp(g * vlog(x))
    return 0.0 if x == 0.0 else out


@jit
def vsincos(x):
    """(sin x, cos x), accurate for |x| < 1e5."""
    k = math.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    # Taylor series on |r| <= pi/4: sin to r^19, cos to r^18.
    sp = -1.0 / 121645100408832000.0
    sp = sp * z + 1.0 / 355687428096000.0
    sp = sp * z - 1.0 / 1307674368000.0
    sp = sp * z + 1.0 / 6227020800.0
    sp = sp * z - 1.0 / 39916800.0
    sp = sp * z + 1.0 / 362880.0
    sp = sp * z - 1.0 / 5040.0
    sp = sp * z + 1.0 / 120.0
    sp = sp * z - 1.0 / 6.0
    sn = r + r * z * sp
    cp = 1.0 / 6402373705728000.0
    cp = cp * z - 1.0 / 20922789888000.0
    cp = cp * z + 1.0 / 87178291200.0
    cp = cp * z - 1.0 / 479001600.0
    cp = cp * z + 1.0 / 3628800.0
    cp = cp * z - 1.0 / 40320.0
    cp = cp * z + 1.0 / 720.0
    cp = cp * z - 1.0 / 24.0
    cp = cp * z + 0.5
    cs = 1.0 - z * cp
    # Quadrant q = k mod 4 by bit arithmetic (a chain of comparisons becomes a switch,
    # which stops vectorisation): odd q swaps sin and cos, the sign follows q's bits.
    q = np.int64(k) & 3
    swap = (q & 1) == 1
    s_out = (cs if swap else sn) * (1.0 - float(q & 2))
    c_out = (sn if swap else cs) * (1.0 - float((q + 1) & 2))
    return s_out, c_out


@jit
def vsin(x):
    return vsincos(x)[0]
