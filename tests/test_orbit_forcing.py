"""The orbit's forcing of the attitude (`symbolic.orbit_forcing`): Hansen coefficients by the
quadrature in E against an independent quadrature in the mean anomaly with Kepler's equation
solved by Newton; the Kepler elements of a state."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import quad

from lieavg.runtime.experiment import osculating_elements
from lieavg.symbolic.orbit_forcing import (
    HANSEN_NODES,
    hansen_numeric,
    kepler_elements,
    quadrature_error_bound,
)

EPS = 2.0**-52


def hansen_in_M(j: int, e: float) -> tuple[float, float]:
    """X_j = 1/(2 pi) int (a/r)^3 cos(2 f - j M) dM by adaptive quadrature in M, E(M) by
    Newton to rounding: (value, the quadrature's error estimate)."""

    def integrand(M: float) -> float:
        E = M + e * math.sin(M)
        for _ in range(30):
            E -= (E - e * math.sin(E) - M) / (1 - e * math.cos(E))
        f = math.atan2(math.sqrt(1 - e * e) * math.sin(E), math.cos(E) - e)
        return math.cos(2 * f - j * M) / (1 - e * math.cos(E)) ** 3

    value, err = quad(integrand, 0, 2 * math.pi, epsabs=1e-13, epsrel=0.0, limit=200)
    return value / (2 * math.pi), err / (2 * math.pi)


def integrand_max(e: float) -> float:
    """max over E of |(a/r)^2 e^{2 i f}| = 1/(1 - e)^2: the scale of the quadrature's rounding."""
    return 1 / (1 - e) ** 2


@pytest.mark.parametrize("e", [0.05, 0.5])
@pytest.mark.parametrize("j", [-11, 2, 11])
def test_quadrature_in_E_is_the_hansen_coefficient(j: int, e: float) -> None:
    got, (ref, ref_err) = hansen_numeric(j, e), hansen_in_M(j, e)
    # the trapezoid's truncation (its bound), the rounding of n/2 + 1 terms of size <= B, and
    # the reference's own error estimate and rounding
    tol = quadrature_error_bound(j, e) + (HANSEN_NODES + 2) * EPS * integrand_max(e)
    tol += ref_err + 100 * EPS / (1 - e) ** 3
    assert abs(got - ref) <= tol, (j, e, got, ref, tol)


def test_the_quadrature_bound_holds_and_falls_geometrically() -> None:
    e, j = 0.3, 11
    ref = hansen_numeric(j, e, 256)
    for n in (16, 24, 32):
        assert abs(hansen_numeric(j, e, n) - ref) <= quadrature_error_bound(j, e, n) + 1e-15
    assert quadrature_error_bound(j, e, 48) < 1e-6 * quadrature_error_bound(j, e, 24)
    with pytest.raises(ValueError):
        quadrature_error_bound(j, 1.2)
    with pytest.raises(ValueError):
        hansen_numeric(j, 0.2, nodes=7)


def test_kepler_elements_of_a_state() -> None:
    a, e, M, varpi = 0.45, 0.25, 1.1, 0.7
    E = M
    for _ in range(50):
        E -= (E - e * math.sin(E) - M) / (1 - e * math.cos(E))
    r = a * (1 - e * math.cos(E))
    f = math.atan2(math.sqrt(1 - e * e) * math.sin(E), math.cos(E) - e)
    p = a * (1 - e * e)
    L = f + varpi
    rdot, rfdot = e * math.sin(f) / math.sqrt(p), math.sqrt(p) / r
    state = (r * math.cos(L), r * math.sin(L), rdot * math.cos(L) - rfdot * math.sin(L),
             rdot * math.sin(L) + rfdot * math.cos(L))  # fmt: skip
    syms = sp.symbols("x y vx vy", real=True)
    el = {k: float(v.subs(dict(zip(syms, state, strict=True)))) for k, v in
          kepler_elements(*syms).items()}  # fmt: skip
    tol = 1e-13
    assert abs(el["a"] - a) < tol and abs(el["e"] - e) < tol
    assert abs(el["M"] - M) < tol and abs(el["varpi"] - varpi) < tol
    # the runtime's osculating elements: a and e the same
    ref = osculating_elements(np.array([state]))[0]
    assert abs(ref[0] - a) < tol and abs(ref[1] - e) < tol
