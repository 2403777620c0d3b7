"""The averaged attitude: normal form, frequency, area factors and mean <-> osculating maps.

Everything here is derived from the model objects (``model.fast_hamiltonian_g()`` and
``model.srp_factors_g()``), normalized by :mod:`lieavg.symbolic.lie` to an order N.

Variables: the mean action ``J`` (the SymPy positive Symbol ``J`` exported here) is the
Lie-transformed Poincare action of Eq. 26 (beta = sqrt 2); the mean angle is ``psi``. The mean
action of an initial condition is its action in the normalized variables (the adiabatic
invariant), which is what enters the frequency omega(J) = dK~/dJ.

Main entry point for code emission::

    averaged_factors(order: int, gg: bool = False, delta_weight=1)
        -> tuple[sympy.Expr, sympy.Expr]        # (A_eff, A_perp)

returns SymPy expressions of the order-N area factors in the symbols ``J`` (this module's
``J``), ``alpha``, ``eta`` (from ``lieavg.symbolic.symbols``) and, with ``gg=True``, ``delta``
and ``theta``. They are polynomials of degree <= N in J (the psi-averages only contain integer
powers of the action), with coefficients in sin/cos alpha, eta, sqrt 2, and with gg in delta,
cos 2theta and sin 2theta. Sign convention (Eq. 34): the averaged SRP acceleration is

    <a> = c4 (-A_eff u + A_perp u_perp),   A_eff = -<a_u>,  A_perp = <a_perp>.

Truncation: grade = power of J + delta_weight * power of delta <= N. Without gravity
gradient A_perp = 0 identically (phi -> -phi symmetry); with it A_perp is proportional to
delta sin 2theta at leading order (a force Eq. 33 misses).
"""

from __future__ import annotations

import cmath
import math
from fractions import Fraction
from functools import cache

import numpy as np
import sympy as sp
from scipy import integrate

from . import model
from .derived_cache import disk_cached
from .lie import GG_PARAM_MAP, Normalization, coefficients_in_J, normalize
from .series import PoissonSeries
from .series_convert import SeriesCombination, to_series
from .symbols import alpha, delta, eta, theta

J = sp.Symbol("J", positive=True)
psi = sp.Symbol("psi", real=True)

SQRT2 = math.sqrt(2.0)

# Ring parameter names -> the SymPy expressions they stand for.
GG_PARAM_SYMPY: dict[str, sp.Expr] = {v: k for k, v in GG_PARAM_MAP.items()}


def _check_order(order: int) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise ValueError(f"order must be an integer >= 0, got {order!r}")
    return int(order)


@disk_cached
def normalization(
    order: int, gg: bool = False, delta_weight: str = "1", generator: str = "zero_average"
) -> Normalization:
    """Normalized fast Hamiltonian K_eps of region G to order N (cached)."""
    order = _check_order(order)
    K = model.fast_hamiltonian_g()
    if not gg:
        K = K.subs(delta, 0)
    return normalize(K, order, delta_weight=Fraction(delta_weight), generator=generator)


def _nf(order: int, gg: bool, delta_weight: object, generator: str = "zero_average"):
    return normalization(_check_order(order), bool(gg), str(Fraction(str(delta_weight))), generator)


def _param_syms(nf: Normalization) -> list[sp.Expr]:
    return [GG_PARAM_SYMPY[p] for p in nf.ring.params]


def normal_form(order: int, gg: bool = False, delta_weight: object = 1) -> sp.Expr:
    """K~^(N)(J) (with gg also in delta, theta)."""
    nf = _nf(order, gg, delta_weight)
    return sp.Add(
        *[c * J**k for k, c in coefficients_in_J(nf.normal_form, _param_syms(nf)).items()]
    )


def normal_form_coefficients(
    order: int, gg: bool = False, delta_weight: object = 1
) -> dict[int, sp.Expr]:
    """{k: b_k} with K~ = sum_k b_k J^k (exact; with gg in delta, cos 2theta, sin 2theta)."""
    nf = _nf(order, gg, delta_weight)
    return {int(k): v for k, v in coefficients_in_J(nf.normal_form, _param_syms(nf)).items()}


def frequency_coefficients(
    order: int, gg: bool = False, delta_weight: object = 1
) -> dict[int, sp.Expr]:
    """{k: w_k} with omega = dK~/dJ = sum_k w_k J^k."""
    b = normal_form_coefficients(order, gg, delta_weight)
    return {k - 1: sp.expand(k * v) for k, v in b.items() if k >= 1}


def frequency(order: int, gg: bool = False, delta_weight: object = 1) -> sp.Expr:
    """omega^(N)(J) = dK~/dJ, the angular frequency of the mean angle in the fast time t."""
    return sp.Add(*[c * J**k for k, c in frequency_coefficients(order, gg, delta_weight).items()])


def observable_series(
    expr: sp.Expr,
    order: int,
    gg: bool = False,
    delta_weight: object = 1,
    generator: str = "zero_average",
) -> SeriesCombination:
    """f(phi, Phi, params) in the mean variables, as exact series, truncated at grade N."""
    nf = _nf(order, gg, delta_weight, generator)
    expr = sp.sympify(expr)
    if not gg:
        expr = expr.subs(delta, 0)
    pm = GG_PARAM_MAP if gg else {}
    comb = to_series(expr, nf.ring, nf.order, pm)
    leftover = set().union(*[c.free_symbols for c, _ in comb.parts]) & {delta, theta}
    if leftover:
        raise ValueError(
            f"{sorted(map(str, leftover))} appear other than through delta, cos 2theta, sin 2theta"
        )
    return comb.map(lambda s: nf.to_mean(s, nf.order))


def observable_in_mean_variables(
    expr: sp.Expr,
    order: int,
    gg: bool = False,
    delta_weight: object = 1,
    generator: str = "zero_average",
) -> sp.Expr:
    """f(phi, Phi) written in (J, psi) to order N (SymPy expression)."""
    comb = observable_series(expr, order, gg, delta_weight, generator)
    return comb.to_sympy(sp.sqrt(2) * J, psi, GG_PARAM_SYMPY)


def averaged_observable(
    expr: sp.Expr, order: int, gg: bool = False, delta_weight: object = 1
) -> sp.Expr:
    """<f>^(N)(J): the psi-average of f in the mean variables (the time average over the
    attitude oscillation of mean action J), to order N."""
    comb = observable_series(expr, order, gg, delta_weight)
    nf = _nf(order, gg, delta_weight)
    psyms = _param_syms(nf)
    by_power: dict[int, list[sp.Expr]] = {}
    for c, s in comb.parts:
        for k, v in coefficients_in_J(s.average(), psyms).items():
            by_power.setdefault(int(k), []).append(c * v)
    # coefficient products are already expanded monomials: collect by power without expand()
    return sp.Add(*[sp.Add(*by_power[k]) * J**k for k in sorted(by_power)])


def _negate_coefficients(expr: sp.Expr) -> sp.Expr:
    """-expr for a sum of c_k J^k, keeping that form."""
    return sp.Add(*[(-t.coeff(J, 0) if not t.has(J) else -t) for t in sp.Add.make_args(expr)])


@disk_cached
def _area_factors(order: int, gg: bool, delta_weight: str) -> tuple[sp.Expr, sp.Expr]:
    a_u, a_perp = model.srp_factors_g()
    A_eff = _negate_coefficients(averaged_observable(a_u, order, gg, Fraction(delta_weight)))
    A_perp = averaged_observable(a_perp, order, gg, Fraction(delta_weight))
    return A_eff, A_perp


def averaged_factors(
    order: int, gg: bool = False, delta_weight: object = 1
) -> tuple[sp.Expr, sp.Expr]:
    """(A_eff^(N)(J), A_perp^(N)(J)) in J, alpha, eta (and delta, theta with gg)."""
    return _area_factors(_check_order(order), bool(gg), str(Fraction(str(delta_weight))))


area_factors = averaged_factors


@cache
def _lambdified(order: int, gg: bool, delta_weight: str):
    A_eff, A_perp = _area_factors(order, gg, delta_weight)
    om = frequency(order, gg, Fraction(delta_weight))
    args = (J, alpha, eta, delta, theta)
    return tuple(sp.lambdify(args, e, "math") for e in (A_eff, A_perp, om))


def area_factors_numeric(
    action: float,
    alpha_rad: float,
    eta_value: float,
    order: int,
    delta_value: float = 0.0,
    theta_value: float = 0.0,
    delta_weight: object = 1,
) -> tuple[float, float, float]:
    """(A_eff, A_perp, omega) at mean action J; the gravity-gradient terms are used when
    delta_value != 0."""
    gg = delta_value != 0.0
    fns = _lambdified(_check_order(order), gg, str(Fraction(str(delta_weight))))
    vals = (action, alpha_rad, eta_value, delta_value, theta_value)
    return tuple(float(f(*vals)) for f in fns)  # type: ignore[return-value]


def area_factor_paper(action: float, alpha_rad: float, eta_value: float) -> float:
    """Eq. 34 summed (a Bessel series): (2+eta) sin a J0(A) - eta sin 3a J0(3A), A = 2^(1/4)
    sqrt(J)."""
    from scipy.special import j0

    A = 2**0.25 * math.sqrt(action)
    return (2 + eta_value) * math.sin(alpha_rad) * j0(A) - eta_value * math.sin(3 * alpha_rad) * j0(
        3 * A
    )


# ---------------------------------------------------------------------------------------------
# Maps between (phi, Phi) and the mean variables (J, psi)


@disk_cached
def _maps(order: int, gg: bool, delta_weight: str, generator: str):
    nf = normalization(order, gg, delta_weight, generator)
    z = nf.ring.z()
    zmap = nf.to_mean(z, nf.order + Fraction(1, 2))  # z_old(y)
    zinv = nf.to_osculating(z, nf.order + Fraction(1, 2))  # z_new(x)
    imap = nf.to_osculating(nf.ring.action(), nf.order + 1)  # I_new(x)
    return zmap, zinv, imap


def _params(delta_value: float, theta_value: float) -> dict[str, float]:
    return {
        "delta": delta_value,
        "c2t": math.cos(2 * theta_value),
        "s2t": math.sin(2 * theta_value),
    }


def _maps_for(order, delta_value, delta_weight, generator):
    gg = delta_value != 0.0
    return _maps(_check_order(order), gg, str(Fraction(str(delta_weight))), generator)


def mean_to_osculating(
    action: float,
    angle: float,
    order: int,
    delta_value: float = 0.0,
    theta_value: float = 0.0,
    delta_weight: object = 1,
    generator: str = "zero_average",
) -> tuple[float, float]:
    """(phi, Phi) of the mean point (J, psi)."""
    if action < 0:
        raise ValueError("the action must be >= 0")
    zmap, _, _ = _maps_for(order, delta_value, delta_weight, generator)
    zo = zmap.evaluate(SQRT2 * action, angle, _params(delta_value, theta_value))
    return zo.imag, SQRT2 * zo.real


def osculating_to_mean(
    phi_value: float,
    Phi_value: float,
    order: int,
    delta_value: float = 0.0,
    theta_value: float = 0.0,
    delta_weight: object = 1,
    generator: str = "zero_average",
) -> tuple[float, float]:
    """(J, psi) of the point (phi, Phi): J is the mean action (the adiabatic invariant)."""
    _, zinv, imap = _maps_for(order, delta_value, delta_weight, generator)
    zo = complex(Phi_value / SQRT2, phi_value)
    p = _params(delta_value, theta_value)
    zn = zinv.evaluate_z(zo, p)
    In = imap.evaluate_z(zo, p).real
    return In / SQRT2, cmath.phase(zn)


def mean_action(
    phi_value: float,
    Phi_value: float,
    order: int,
    delta_value: float = 0.0,
    theta_value: float = 0.0,
    delta_weight: object = 1,
) -> float:
    """J of an initial condition (phi, Phi)."""
    return osculating_to_mean(phi_value, Phi_value, order, delta_value, theta_value, delta_weight)[
        0
    ]


def coordinate_maps(
    order: int, gg: bool = False, delta_weight: object = 1, generator: str = "zero_average"
) -> tuple[PoissonSeries, PoissonSeries, PoissonSeries]:
    """Exact series (z_old(z), z_new(z_old), I_new(z_old)), z = Phi/sqrt 2 + i phi = sqrt(I)
    e^{i psi} with I = sqrt(2) J."""
    return _maps(_check_order(order), bool(gg), str(Fraction(str(delta_weight))), generator)


# ---------------------------------------------------------------------------------------------
# The libration domain of G (frozen pendulum, delta = 0)


def pendulum_action(phi_max: float) -> float:
    """Exact action J = (1/2pi) closed integral of Phi dphi of the orbit of K_0 =
    Phi^2/2 - cos(2 phi)/2 with amplitude phi_max (< pi/2)."""
    if not 0 <= phi_max < math.pi / 2:
        raise ValueError("phi_max must be in [0, pi/2)")
    k = math.sin(phi_max)
    # sin(phi) = k sin(xi): J = (2 sqrt2 k^2 / pi) int_0^{pi/2} cos^2 xi / sqrt(1 - k^2 sin^2 xi)
    val, _ = integrate.quad(
        lambda x: math.cos(x) ** 2 / math.sqrt(1 - (k * math.sin(x)) ** 2),
        0,
        math.pi / 2,
        epsabs=0,
        epsrel=1e-13,
    )
    return 2 * SQRT2 * k * k / math.pi * val


def libration_action_limit(alpha_rad: float) -> float:
    """The largest mean action whose pendulum orbit stays in G (|phi| < alpha)."""
    return pendulum_action(min(alpha_rad, math.pi / 2 - 1e-12))
