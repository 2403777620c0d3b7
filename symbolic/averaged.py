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

from fractions import Fraction

import sympy as sp

from . import model
from .cache_codec import RawJSON, tree
from .derived_cache import disk_cached
from .lie import GG_PARAM_MAP, Normalization, coefficients_in_J, normalize
from .series import PoissonSeries
from .series_convert import SeriesCombination, to_series
from .series_numeric import (  # noqa: F401  (evaluated without SymPy; re-exported here)
    SQRT2,
    area_factor_paper,
    area_factors_numeric,
    check_order,
    libration_action_limit,
    mean_action,
    mean_to_osculating,
    osculating_to_mean,
    pendulum_action,
)
from .symbols import J, delta, theta

psi = sp.Symbol("psi", real=True)

# Ring parameter names -> the SymPy expressions they stand for.
GG_PARAM_SYMPY: dict[str, sp.Expr] = {v: k for k, v in GG_PARAM_MAP.items()}


_check_order = check_order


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


@disk_cached
def factor_trees(order: int, gg: bool, delta_weight: str):
    """(A_eff, A_perp, omega) as encoded trees in J, alpha, eta, delta, theta (series_numeric)."""
    A_eff, A_perp = _area_factors(order, gg, delta_weight)
    om = frequency(order, gg, Fraction(delta_weight))
    return RawJSON([tree(e) for e in (A_eff, A_perp, om)])


@disk_cached
def mean_phibar_tree(order: int):
    """<Phibar>^(N)(J) as an encoded tree in J (series_numeric.mean_phibar_function)."""
    return RawJSON(tree(averaged_observable(model.observables()["Phibar"], order)))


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


def coordinate_maps(
    order: int, gg: bool = False, delta_weight: object = 1, generator: str = "zero_average"
) -> tuple[PoissonSeries, PoissonSeries, PoissonSeries]:
    """Exact series (z_old(z), z_new(z_old), I_new(z_old)), z = Phi/sqrt 2 + i phi = sqrt(I)
    e^{i psi} with I = sqrt(2) J."""
    return _maps(_check_order(order), bool(gg), str(Fraction(str(delta_weight))), generator)
