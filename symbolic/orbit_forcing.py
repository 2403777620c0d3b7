"""The orbit as a periodic forcing of the attitude: Kepler elements of the averaged state and
the Hansen coefficients of the gravity-gradient torque.

The torque sees delta e^{2 i theta} = eps^2 c2 / r^3 e^{2 i (f + varpi - lam)}. At the orbit's
osculating elements (a, e, varpi, M) it is exactly

    delta e^{2 i theta} = D0 e^{2 i (varpi - lam)} sum_j X_j(e) e^{i j M},   D0 = eps^2 c2 / a^3,

with X_j = X^{-3,2}_j the Hansen coefficients of (a/r)^3 e^{2 i f}, real by the symmetry
M -> -M. In the eccentric anomaly E (dM = (r/a) dE, so (a/r)^3 dM = (a/r)^2 dE),

    X_j(e) = 1/(2 pi) int_0^{2 pi} (a/r)^2 e^{2 i f} e^{-i j (E - e sin E)} dE,

a periodic analytic integrand, so the trapezoid rule on n equally spaced nodes converges
geometrically: its error is at most 2 B e^{-n xi} / (1 - e^{-n xi}) for a strip |Im E| < xi in
which the integrand is bounded by B (`quadrature_error_bound`; the only singularity is
1 - e cos E = 0 at cosh(Im E) = 1/e). ``HANSEN_NODES`` nodes give the coefficients to rounding
for the sail's orbits (tests/test_orbit_forcing.py checks the bound and the values against an
independent quadrature in M with Kepler's equation solved by Newton). They are the first order
in delta of the resonant forcing (`resonant_forcing`), and its tests' reference there.

The elements come from the averaged model's state (x, y, vx, vy) in slow time, where the
Kepler problem has mu = 1. All of it is algebraic in the state except two atan2 (E and varpi),
so the emitters take it as any other rhs.
"""

from __future__ import annotations

import math

import sympy as sp

# trapezoid nodes over one period of E (even: the nodes pair as E, -E)
HANSEN_NODES = 48


def kepler_elements(x: sp.Expr, y: sp.Expr, vx: sp.Expr, vy: sp.Expr) -> dict[str, sp.Expr]:
    """a, e, the mean anomaly M and the longitude of pericentre varpi of the planar state
    (mu = 1), for a bound orbit with e > 0."""
    r = sp.sqrt(x**2 + y**2)
    v2 = vx**2 + vy**2
    a = 1 / (2 / r - v2)
    rv = x * vx + y * vy
    e_cos_E = 1 - r / a
    e_sin_E = rv / sp.sqrt(a)
    E = sp.atan2(e_sin_E, e_cos_E)
    # the eccentricity vector (v^2 - 1/r) r - (r.v) v points at the pericentre
    ex = (v2 - 1 / r) * x - rv * vx
    ey = (v2 - 1 / r) * y - rv * vy
    return {"a": a, "e": sp.sqrt(ex**2 + ey**2), "e_sin_E": e_sin_E, "E": E,
            "M": E - e_sin_E, "varpi": sp.atan2(ey, ex)}  # fmt: skip


def hansen_numeric(j: int, e: float, nodes: int = HANSEN_NODES) -> float:
    """X^{-3,2}_j(e) = 1/n sum_i (a/r)^2 e^{2 i f} e^{-i j (E_i - e sin E_i)} over the n nodes
    E_i of one period: the trapezoid rule of the module docstring (the first order in delta of
    the resonant forcing, and its tests' reference)."""
    import cmath

    if nodes < 4 or nodes % 2:
        raise ValueError(f"the Hansen quadrature needs an even number >= 4 of nodes, not {nodes}")
    s = cmath.sqrt(1 - e * e)
    total = 0j
    for i in range(nodes):
        E = 2 * cmath.pi * i / nodes
        z = (cmath.cos(E) - e + 1j * s * cmath.sin(E)) ** 2 / (1 - e * cmath.cos(E)) ** 4
        total += z * cmath.exp(-1j * (E - e * cmath.sin(E))) ** j
    return (total / nodes).real


def quadrature_error_bound(j: int, e: float, nodes: int = HANSEN_NODES) -> float:
    """The trapezoid rule's error bound 2 B e^{-n xi} / (1 - e^{-n xi}) for X_j(e) on n nodes,
    in the strip |Im E| < xi with xi half-way to the singularity cosh(xi_0) = 1/e. On
    E = u + i xi: |1 - e cos E| >= 1 - e cosh xi, |cos E - e| + |sin E| <= 2 cosh xi + e, and
    |e^{-i j (E - e sin E)}| <= e^{|j| (xi + e sinh xi)}."""
    if not 0 < e < 1:
        raise ValueError(f"eccentricity {e} outside (0, 1)")
    xi = math.acosh(1 / e) / 2
    low = 1 - e * math.cosh(xi)
    B = (2 * math.cosh(xi) + e) ** 2 / low**4 * math.exp(abs(j) * (xi + e * math.sinh(xi)))
    q = math.exp(-nodes * xi)
    return 2 * B * q / (1 - q)
