"""Convergence of the order-N averaged quantities to the exact pendulum (eps = 0 in G).

Independent reference: phi'' = -sin 2phi has period 4 K(k)/sqrt 2 with k = sin(phi_max); with
sin(phi) = k sn(u) = k sin(xi), time averages and the action are smooth integrals over xi,
done by mpmath quadrature at 30 digits.
"""

from __future__ import annotations

import math
from functools import cache

import mpmath as mp
import pytest
from bounds import U, agree, gamma, rounding_K
from scipy.special import ellipk
from test_constants_tables import SAFETY

from lieavg.symbolic import averaged as av
from lieavg.symbolic.symbols import alpha, eta

A45 = math.radians(45)
ETA = 0.8
AMPLITUDES = (0.1, 0.3, 0.5, 0.7)


@cache
def exact(phi_max: float) -> tuple[float, float, float]:
    """(J, omega, A_eff) of the pendulum orbit of amplitude phi_max (alpha = 45 deg)."""
    with mp.workdps(30):
        k = mp.sin(phi_max)
        m = k * k
        K = mp.ellipk(m)
        omega = 2 * mp.pi / (4 * K / mp.sqrt(2))
        w = lambda xi: 1 / mp.sqrt(1 - m * mp.sin(xi) ** 2)  # noqa: E731
        # J = (1/2pi) closed integral Phi dphi = (T/2pi) <Phi^2>_t, Phi^2 = 2 k^2 cos^2 xi
        Jx = 2 * mp.sqrt(2) * m / mp.pi * mp.quad(lambda x: mp.cos(x) ** 2 * w(x), [0, mp.pi / 2])

        def avg(f):
            return mp.quad(lambda x: f(mp.asin(k * mp.sin(x))) * w(x), [0, mp.pi / 2]) / K

        a = mp.mpf(A45)
        A = (2 + ETA) * mp.sin(a) * avg(mp.cos) - ETA * mp.sin(3 * a) * avg(lambda p: mp.cos(3 * p))
        return float(Jx), float(omega), float(A)


def errors(phi_max: float, N: int) -> tuple[float, float]:
    Jx, om, A = exact(phi_max)
    Ae, _, w = av.area_factors_numeric(Jx, A45, ETA, N)
    return abs(w / om - 1), abs(Ae / A - 1)


def series_bounds(J: float, N: int) -> tuple[float, float]:
    """Relative bounds on |omega^(N) / omega - 1| and |A_eff^(N) / A_eff - 1| at action J: the
    next term (order N + 1 minus order N), the rounding of the series as written (`rounding_K`)
    and of the reference (30 digits rounded to double, J rounded: 2 u), and of the ratio (u)."""
    sub = {av.J: J, alpha: A45, eta: ETA}
    out = []
    for f in (lambda n: av.frequency(n), lambda n: av.averaged_factors(n)[0]):
        v, k = rounding_K(f(N), sub)
        nxt = abs(float((f(N + 1) - f(N)).subs(sub)))
        out.append((nxt + U * k) / abs(v) + 3 * U)
    return out[0], out[1]


def test_reference_period_agrees_with_scipy():
    # cephes ellpk's stated peak relative error 2.5e-16; m = sin^2 rounded 3 u, with
    # |d ln K / d ln m| < 1 for m < 1/2; 2 pi / (4 K / sqrt 2): 5 roundings, the ratio - 1 one
    b = 2.5e-16 + 3 * U + gamma(6) + U  # the last: the mpmath reference rounded to double
    worst = 0.0
    for pm in AMPLITUDES:
        T = 4 * ellipk(math.sin(pm) ** 2) / math.sqrt(2)
        worst = max(worst, abs(2 * math.pi / T / exact(pm)[1] - 1))
    agree(
        worst,
        SAFETY * b,
        bound=b,
        label="omega from scipy ellipk vs mpmath",
        why="ellpk's stated error + rounding",
    )


@pytest.mark.parametrize("phi_max", AMPLITUDES)
def test_errors_fall_with_order(phi_max):
    orders = (1, 2, 4, 8, 12, 20)
    errs = [errors(phi_max, N) for N in orders]
    floor = 1e-15
    for (w1, a1), (w2, a2) in zip(errs, errs[1:], strict=False):
        assert w2 < w1 or w1 < floor
        assert a2 < a1 or a1 < floor


def test_order20_at_half_radian_is_exact_to_rounding():
    w, a = errors(0.5, 20)
    bw, ba = series_bounds(exact(0.5)[0], 20)
    agree(w, SAFETY * bw, bound=bw, label="omega^(20)", why="next term + series rounding")
    agree(a, SAFETY * ba, bound=ba, label="A_eff^(20)", why="next term + series rounding")


def test_order4_beats_eq34_by_100x():
    Jx, _, A = exact(0.3)
    series = abs(av.area_factors_numeric(Jx, A45, ETA, 4)[0] - A)
    paper = abs(av.area_factor_paper(Jx, A45, ETA) - A)
    assert series * 100 <= paper


def test_mean_action_of_the_turning_point():
    # J of the initial condition (phi_max, 0) is the mean action that enters omega^(N)(J)
    Jx, om, _ = exact(0.5)
    Jm = av.mean_action(0.5, 0.0, 20)
    # the map's truncation: its next order; its rounding: gamma_2N (a series of N terms,
    # magnitudes summing to about J at this amplitude; the reference: u)
    nxt = abs(av.mean_action(0.5, 0.0, 21) / Jm - 1)
    bj = nxt + gamma(40) + U
    agree(
        Jm / Jx - 1,
        SAFETY * bj,
        bound=bj,
        label="J of (0.5, 0)",
        why="next order + gamma_2N rounding",
    )
    bw = series_bounds(Jm, 20)[0] + bj  # |d ln omega / d ln J| < 1 here
    agree(
        av.area_factors_numeric(Jm, A45, ETA, 20)[2] / om - 1,
        SAFETY * bw,
        bound=bw,
        label="omega^(20)(J of (0.5, 0))",
        why="next term + series rounding + J's",
    )


@pytest.mark.slow  # order 40: the lower orders above stay in the default suite
def test_order40_near_the_edge_of_G():
    w, a = errors(0.7, 40)
    bw, ba = series_bounds(exact(0.7)[0], 40)
    agree(w, SAFETY * bw, bound=bw, label="omega^(40)", why="next term + series rounding")
    agree(a, SAFETY * ba, bound=ba, label="A_eff^(40)", why="next term + series rounding")
