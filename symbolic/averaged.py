"""The averaged attitude: normal form, frequency, area factors and mean <-> osculating maps.

Everything here is derived from the model objects (``model.fast_hamiltonian_g()`` and
``model.srp_factors_g()``), normalized to an order N by the general engine through the sail's
attitude System (`sail_system`); the sail's own ring route (`ring_*`, :mod:`lieavg.symbolic.lie`
with delta, cos 2theta, sin 2theta as ring parameters) is the tests' independent reference.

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

from . import adiabatic, model, sail_system
from .cache_codec import RawJSON, tree
from .derived_cache import disk_cached
from .lie import GG_PARAM_MAP, Normalization, coefficients_in_J, normalize
from .progress import report
from .series import PoissonSeries
from .series_convert import SeriesCombination, to_rational_series, to_series
from .series_numeric import (  # noqa: F401  (evaluated without SymPy; re-exported here)
    MAX_EPS_ORDER,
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
from .symbols import J, delta, slow_rate, theta

psi = sp.Symbol("psi", real=True)

# Ring parameter names -> the SymPy expressions they stand for.
GG_PARAM_SYMPY: dict[str, sp.Expr] = {v: k for k, v in GG_PARAM_MAP.items()} | {
    f"{r}{k}": slow_rate(name, k)
    for k in range(1, MAX_EPS_ORDER + 1)
    for r, name in (("d", "delta"), ("t", "theta"))
}


_check_order = check_order


@disk_cached
def normalization(
    order: int,
    gg: bool = False,
    delta_weight: str = "1",
    generator: str = "zero_average",
    eps_order: int = 0,
) -> Normalization:
    """Normalized fast Hamiltonian K_eps of region G to order N (cached); with eps_order K > 0
    the slowly varying normal form of `adiabatic` (delta, theta moving along the orbit)."""
    order = _check_order(order)
    K = model.fast_hamiltonian_g()
    if eps_order:
        _check_slow(gg, generator, eps_order)
        ring = adiabatic.slow_ring(eps_order, Fraction(delta_weight))
        H = to_rational_series(K, ring, order + 1, GG_PARAM_MAP)
        return adiabatic.normalize_slow(H, order, eps_order)
    if not gg:
        K = K.subs(delta, 0)
    return normalize(K, order, delta_weight=Fraction(delta_weight), generator=generator)


def _check_slow(gg: bool, generator: str, eps_order: int) -> None:
    adiabatic.check_eps_order(eps_order, gg)
    if eps_order and generator != "zero_average":
        raise ValueError("the slowly varying normal form uses the zero-average generator")


def _nf(
    order: int,
    gg: bool,
    delta_weight: object,
    generator: str = "zero_average",
    eps_order: int = 0,
):
    w = str(Fraction(str(delta_weight)))
    if eps_order:
        return normalization(_check_order(order), bool(gg), w, generator, eps_order)
    return normalization(_check_order(order), bool(gg), w, generator)


def _eps_truncated(f: PoissonSeries, eps_order: int) -> PoissonSeries:
    return adiabatic.truncate_eps(f, eps_order) if eps_order else f


def _param_syms(nf: Normalization) -> list[sp.Expr]:
    return [GG_PARAM_SYMPY[p] for p in nf.ring.params]


def normal_form(
    order: int, gg: bool = False, delta_weight: object = 1, eps_order: int = 0
) -> sp.Expr:
    """K~^(N)(J) (with gg also in delta, theta; with eps_order K in their slow rates)."""
    b = normal_form_coefficients(order, gg, delta_weight, eps_order)
    return sp.Add(*[c * J**k for k, c in b.items()])


def normal_form_coefficients(
    order: int, gg: bool = False, delta_weight: object = 1, eps_order: int = 0
) -> dict[int, sp.Expr]:
    """{k: b_k} with K~ = sum_k b_k J^k (exact; with gg in delta, cos 2theta, sin 2theta and,
    for eps_order K > 0, the slow rates delta_s1..delta_sK, theta_s1..theta_sK), from the
    sail's attitude System (`sail_system`)."""
    args = _factors_args(order, gg, delta_weight, eps_order)
    return sail_system.by_power_of_J(_system_normal_form(*args))


@disk_cached
def _system_normal_form(order: int, gg: bool, delta_weight: str, eps_order: int = 0) -> sp.Expr:
    A = sail_system.attitude_averaged(order, gg, Fraction(delta_weight), eps_order)
    return sail_system.in_named_symbols(A.normal_form())


def ring_normal_form_coefficients(
    order: int, gg: bool = False, delta_weight: object = 1, eps_order: int = 0
) -> dict[int, sp.Expr]:
    """`normal_form_coefficients` by the sail's own ring (lie.GG_PARAM_MAP, `adiabatic`): the
    independent route the tests check the System's against."""
    nf = _nf(order, gg, delta_weight, eps_order=eps_order)
    K = _eps_truncated(nf.normal_form, eps_order)
    return {int(k): v for k, v in coefficients_in_J(K, _param_syms(nf)).items()}


def frequency_coefficients(
    order: int, gg: bool = False, delta_weight: object = 1, eps_order: int = 0
) -> dict[int, sp.Expr]:
    """{k: w_k} with omega = dK~/dJ = sum_k w_k J^k."""
    b = normal_form_coefficients(order, gg, delta_weight, eps_order)
    return {k - 1: sp.expand(k * v) for k, v in b.items() if k >= 1}


def frequency(
    order: int, gg: bool = False, delta_weight: object = 1, eps_order: int = 0
) -> sp.Expr:
    """omega^(N)(J) = dK~/dJ, the angular frequency of the mean angle in the fast time t."""
    w = frequency_coefficients(order, gg, delta_weight, eps_order)
    return sp.Add(*[c * J**k for k, c in w.items()])


def observable_series(
    expr: sp.Expr,
    order: int,
    gg: bool = False,
    delta_weight: object = 1,
    generator: str = "zero_average",
    eps_order: int = 0,
) -> SeriesCombination:
    """f(phi, Phi, params) in the mean variables, as exact series, truncated at grade N (and
    at eps order K)."""
    nf = _nf(order, gg, delta_weight, generator, eps_order)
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
    return comb.map(lambda s: _eps_truncated(nf.to_mean(s, nf.order), eps_order))


def observable_in_mean_variables(
    expr: sp.Expr,
    order: int,
    gg: bool = False,
    delta_weight: object = 1,
    generator: str = "zero_average",
    eps_order: int = 0,
) -> sp.Expr:
    """f(phi, Phi) written in (J, psi) to order N (SymPy expression)."""
    comb = observable_series(expr, order, gg, delta_weight, generator, eps_order)
    return comb.to_sympy(sp.sqrt(2) * J, psi, GG_PARAM_SYMPY)


def observable_harmonic(
    expr: sp.Expr, k: int, order: int, gg: bool = False, eps_order: int = 0
) -> tuple[sp.Expr, sp.Expr]:
    """(A, B) of the harmonic k > 0 of f(phi, Phi) in the mean variables, A cos k psi + B sin
    k psi, to order N (and eps order K): functions of J and the slow quantities."""
    if not isinstance(k, int) or k < 1:
        raise ValueError(f"a harmonic of the mean angle is an integer k >= 1, not {k!r}")
    comb = observable_series(expr, order, gg, eps_order=eps_order).map(lambda s: s.harmonic(k))
    f = comb.to_sympy(sp.sqrt(2) * J, psi, GG_PARAM_SYMPY)
    # only cos k psi and sin k psi are left: their coefficients are f at k psi = 0, pi/2
    return f.subs(psi, 0), f.subs(psi, sp.pi / (2 * k))


def averaged_observable(
    expr: sp.Expr, order: int, gg: bool = False, delta_weight: object = 1, eps_order: int = 0
) -> sp.Expr:
    """<f>^(N)(J): the psi-average of f in the mean variables (the time average over the
    attitude oscillation of mean action J), to order N (and eps order K), from the sail's
    attitude System (`sail_system`): sum_k J^k sum_i c_i g_ik, with c_i the factors of expr
    free of phi, Phi (functions of alpha, eta) and g_ik expanded."""
    args = _factors_args(order, gg, delta_weight, eps_order)
    expr = sp.sympify(expr)
    if not gg:
        expr = expr.subs(delta, 0)
    A = sail_system.attitude_averaged(*args[:2], Fraction(args[2]), eps_order, expr)
    return sail_system.averaged_by_power_of_J(A, expr)


def ring_averaged_observable(
    expr: sp.Expr, order: int, gg: bool = False, delta_weight: object = 1, eps_order: int = 0
) -> sp.Expr:
    """`averaged_observable` by the sail's own ring: the tests' independent route."""
    comb = observable_series(expr, order, gg, delta_weight, eps_order=eps_order)
    nf = _nf(order, gg, delta_weight, eps_order=eps_order)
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
def _area_factors(
    order: int, gg: bool, delta_weight: str, eps_order: int = 0
) -> tuple[sp.Expr, sp.Expr]:
    a_u, a_perp = model.srp_factors_g()
    w = Fraction(delta_weight)
    report("area factors", 0, 2)
    A_eff = _negate_coefficients(averaged_observable(a_u, order, gg, w, eps_order))
    report("area factors", 1, 2)
    A_perp = averaged_observable(a_perp, order, gg, w, eps_order)
    report("area factors", 2, 2)
    return A_eff, A_perp


def _factors_args(order: object, gg: object, delta_weight: object, eps_order: int) -> tuple:
    """The cache key of the area factors (K = 0 keeps the frozen normal form's key)."""
    args = (_check_order(order), bool(gg), str(Fraction(str(delta_weight))))
    _check_slow(bool(gg), "zero_average", eps_order)
    return args + ((eps_order,) if eps_order else ())


def averaged_factors(
    order: int, gg: bool = False, delta_weight: object = 1, eps_order: int = 0
) -> tuple[sp.Expr, sp.Expr]:
    """(A_eff^(N)(J), A_perp^(N)(J)) in J, alpha, eta (and delta, theta with gg; and the slow
    rates delta_s1..delta_sK, theta_s1..theta_sK with eps_order K)."""
    return _area_factors(*_factors_args(order, gg, delta_weight, eps_order))


area_factors = averaged_factors


@disk_cached
def factor_trees(order: int, gg: bool, delta_weight: str, eps_order: int = 0):
    """(A_eff, A_perp, omega) as encoded trees in J, alpha, eta, delta, theta and the slow
    rates (series_numeric)."""
    A_eff, A_perp = _area_factors(*_factors_args(order, gg, delta_weight, eps_order))
    om = frequency(order, gg, Fraction(delta_weight), eps_order)
    return RawJSON([tree(e) for e in (A_eff, A_perp, om)])


@disk_cached
def mean_phibar_tree(order: int):
    """<Phibar>^(N)(J) as an encoded tree in J (series_numeric.mean_phibar_function)."""
    return RawJSON(tree(averaged_observable(model.observables()["Phibar"], order)))


# ---------------------------------------------------------------------------------------------
# Maps between (phi, Phi) and the mean variables (J, psi)


@disk_cached
def _maps(order: int, gg: bool, delta_weight: str, generator: str, eps_order: int = 0):
    if generator == "zero_average":  # the attitude System's, in the sail's variables
        report("coordinate maps", 0, 1)
        maps = sail_system.maps_in_sail_ring(order, gg, Fraction(delta_weight), eps_order)
        report("coordinate maps", 1, 1)
        return maps
    return ring_maps(order, gg, delta_weight, generator, eps_order)


def ring_maps(order: int, gg: bool, delta_weight: str, generator: str, eps_order: int = 0):
    """`coordinate_maps` by the sail's own ring: the tests' independent route, and the
    normalization of a generator other than the zero-average one."""
    nf = _nf(order, gg, delta_weight, generator, eps_order)
    z = nf.ring.z()
    half = Fraction(1, 2)
    report("coordinate maps", 0, 3)
    zmap = _eps_truncated(nf.to_mean(z, nf.order + half), eps_order)  # z_old(y)
    report("coordinate maps", 1, 3)
    zinv = _eps_truncated(nf.to_osculating(z, nf.order + half), eps_order)  # z_new(x)
    report("coordinate maps", 2, 3)
    imap = _eps_truncated(nf.to_osculating(nf.ring.action(), nf.order + 1), eps_order)  # I_new(x)
    report("coordinate maps", 3, 3)
    return zmap, zinv, imap


def coordinate_maps(
    order: int,
    gg: bool = False,
    delta_weight: object = 1,
    generator: str = "zero_average",
    eps_order: int = 0,
) -> tuple[PoissonSeries, PoissonSeries, PoissonSeries]:
    """Exact series (z_old(z), z_new(z_old), I_new(z_old)), z = Phi/sqrt 2 + i phi = sqrt(I)
    e^{i psi} with I = sqrt(2) J."""
    _check_slow(bool(gg), generator, eps_order)
    args = (_check_order(order), bool(gg), str(Fraction(str(delta_weight))), generator)
    return _maps(*args, *((eps_order,) if eps_order else ()))


@disk_cached
def mean_action_expr(order: int, gg: bool = True) -> sp.Expr:
    """J(phi, Phi; x, y, lam): the series engine's mean-action map as a Cartesian expression.

    The map I_new = sum c_ab z^a zb^b (with z = Phi / sqrt 2 + i phi, I = sqrt 2 J) comes from
    `coordinate_maps`; here it is only written out in (phi, Phi) and the slow
    parameters delta, cos 2theta, sin 2theta are replaced by functions of the state.
    """
    from .model import slow_substitution
    from .symbols import Phi, phi

    _, _, imap = coordinate_maps(order, gg=gg)
    if imap.shift:
        raise ValueError("mean-action map has a Laurent factor; no polynomial form")
    params = [GG_PARAM_SYMPY.get(p, sp.Symbol(p)) for p in imap.ring.params]
    z = Phi / sp.sqrt(2) + sp.I * phi
    zb = Phi / sp.sqrt(2) - sp.I * phi
    total = sp.S.Zero
    for e, re, im in imap.terms():
        coef = sp.Rational(re.numerator, re.denominator) + sp.I * sp.Rational(
            im.numerator, im.denominator
        )
        mon = z ** e[0] * zb ** e[1] * sp.Mul(*[q**k for q, k in zip(params, e[2:], strict=True)])
        total += coef * mon
    real, imag = sp.expand(total).as_real_imag()
    if sp.simplify(imag) != 0:
        raise ValueError("mean-action map is not real")
    return sp.expand(real / sp.sqrt(2)).subs(slow_substitution())
