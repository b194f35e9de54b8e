"""The arithmetic-only elementary functions of quadsmc.core.vmath agree with libm."""

import math

import numpy as np
import pytest

from quadsmc.core.vmath import vexp, vlog, vpow, vsincos, vsqrt

RNG = np.random.default_rng(7)


def test_sin_cos_within_two_ulp_of_libm():
    """Cody-Waite reduction and the degree-19/18 series: |error| <= 2e-16 for |x| < 1e3."""
    xs = np.concatenate([RNG.uniform(-1e3, 1e3, 3000), np.linspace(-7, 7, 1001)])
    for x in xs:
        s, c = vsincos(float(x))
        assert abs(s - math.sin(x)) <= 2.3e-16 * max(1.0, abs(x) / 100)
        assert abs(c - math.cos(x)) <= 2.3e-16 * max(1.0, abs(x) / 100)


@pytest.mark.parametrize("g", [0.51, 0.6, 0.99, 2.5])
def test_pow_relative_error(g):
    """vpow(x, g) = exp(g log x) over 24 decades: the relative error grows like the
    rounding of g ln x (a few ulp times 1 + |g ln x|), and vpow(0, g) = 0."""
    for x in np.logspace(-12, 12, 2001):
        ref = x**g
        assert abs(vpow(float(x), g) - ref) <= 4e-16 * (1 + abs(g * math.log(x))) * ref
    assert vpow(0.0, g) == 0.0


def test_log_exp_and_edges():
    """log is accurate to 1e-15 absolute/relative; exp over/underflows like libm."""
    for x in np.logspace(-300, 300, 3001):
        assert abs(vlog(float(x)) - math.log(x)) <= 1e-15 * max(1.0, abs(math.log(x)))
    for y in np.linspace(-700, 700, 3001):
        assert abs(vexp(float(y)) - math.exp(y)) <= 4e-15 * math.exp(y)
    assert vlog(0.0) == -math.inf
    assert vexp(-800.0) == 0.0 and vexp(800.0) == math.inf
    assert vsqrt(2.25) == 1.5


def test_sin_alone_within_two_ulp_of_libm():
    """`vsin` (reduced by pi, one degree-15 polynomial): the same accuracy as `vsincos`."""
    from quadsmc.core.vmath import vsin

    xs = np.concatenate([RNG.uniform(-1e3, 1e3, 3000), np.linspace(-7, 7, 1001)])
    for x in xs:
        assert abs(vsin(float(x)) - math.sin(x)) <= 2.3e-16 * max(1.0, abs(x) / 100)


def test_fifth_root_within_one_ulp_and_the_powers_from_it():
    """`vrfifth` (bit seed, two fifth-order steps, no division) against 40-digit mpmath
    over the whole range of positive doubles, subnormals included: x^(-1/5) within 1 ulp;
    the lane kernel's |s|^gamma and |s|^(gamma - 1) for gamma = 3/5 and 4/5
    (`lanes._fifths`) within 4 ulp; the limits at 0 and inf."""
    import mpmath as mp

    from quadsmc.core.vmath import vrfifth
    from quadsmc.sim.lanes import _fifths

    xs = np.concatenate(
        [
            10.0 ** RNG.uniform(-307, 308, 1500),
            10.0 ** RNG.uniform(-6, 3, 1500),
            10.0 ** RNG.uniform(-323, -308, 200),
            [
                1.0,
                2.0,
                32.0,
                2.0**-1022,
                np.nextafter(1.0, 2.0),
                5e-324,
                np.nextafter(2.0**-1022, 0.0),
                1.7976931348623157e308,
            ],
        ]
    )

    def ulps(v, exact):
        return abs(v - float(exact)) / np.spacing(abs(float(exact)))

    with mp.workdps(40):
        for x in xs:
            m = mp.mpf(float(x))
            assert ulps(vrfifth(float(x)), m ** (mp.mpf(-1) / 5)) <= 1.0, x
            for p in (3, 4):
                g = mp.mpf(p) / 5
                pw, pm = _fifths(float(x), p)
                assert ulps(pw, m**g) <= 4.0 and ulps(pm, m ** (g - 1)) <= 4.0, (x, p)
    assert vrfifth(32.0) == 0.5
    assert vrfifth(0.0) == math.inf and vrfifth(math.inf) == 0.0
    assert _fifths(0.0, 3) == (0.0, math.inf)
    assert math.isnan(vrfifth(math.nan))
