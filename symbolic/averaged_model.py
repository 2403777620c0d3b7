"""The averaged system of order N as an `OdeModel` (Eq. 38 generalised), in slow time tau.

    x' = vx, y' = vy,
    vx' = -x/r^3 - c3 x/r^5 + c4 (-A_eff cos lam - A_perp sin lam),
    vy' = -y/r^3 - c3 y/r^5 + c4 (-A_eff sin lam + A_perp cos lam),
    lam' = nsun,

with the averaged area factors A_eff^(N)(J) (along -u) and A_perp^(N)(J) (along u_perp) from
the series engine (`averaged.averaged_factors`). With gg=True they also depend on
delta = eps^2 c2 / r^3 and theta = atan2(y, x) - lam, replaced here by those functions of the
averaged state. The adiabatic invariant J is a constant parameter. With eps_order K > 0
(`adiabatic`: the normal form with delta and theta moving along the orbit) the factors also
depend on the slow rates d^k delta/ds^k, d^k theta/ds^k, k <= K, replaced by their functions of
the averaged state (`model.slow_rate_substitution`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import sympy as sp

from .model import (
    ORBIT_STATES,
    OdeModel,
    radius,
    slow_definitions,
    slow_rate_substitution,
    slow_substitution,
)
from .series_numeric import check_eps_order
from .symbols import (
    AVERAGED_STATES,
    FULL_G_PARAMS,
    J,
    alpha,
    c2,
    c2t,
    c3,
    c4,
    eps,
    eta,
    lam,
    nsun,
    s2t,
    tau,
    theta,
    vx,
    vy,
    x,
    y,
)

AVERAGED_PARAMS = (alpha, eta, eps, c2, c3, c4, nsun, J)

# the averaged factors as named intermediates of the eps-order models
A_EFF = sp.Symbol("A_eff", real=True)
A_PERP = sp.Symbol("A_perp", real=True)

FactorSource = Callable[[int, bool], tuple[sp.Expr, sp.Expr]]


def model_name(order: int, gg: bool = False, eps_order: int = 0) -> str:
    return f"averaged_n{order}" + ("_gg" if gg else "") + (f"_k{eps_order}" if eps_order else "")


def averaged_model(
    order: int,
    gg: bool = False,
    *,
    eps_order: int = 0,
    factors: FactorSource | None = None,
    frequency: sp.Expr | None = None,
) -> OdeModel:
    """The averaged model of order ``order`` (and eps order K with gg); ``factors`` overrides
    the series engine."""
    from . import averaged  # the series engine's averaged area factors and frequency

    if not isinstance(order, int) or order < 1:
        raise ValueError(f"averaging order must be an integer >= 1, got {order!r}")
    check_eps_order(eps_order, gg and factors is None)  # it corrects the series' own gg terms
    if factors is not None:
        A_eff, A_perp = factors(order, gg)
    else:
        A_eff, A_perp = averaged.averaged_factors(order, gg=gg, eps_order=eps_order)
        if frequency is None:
            frequency = averaged.frequency(order, gg=gg, eps_order=eps_order)
    sub = slow_substitution() | slow_rate_substitution(eps_order)
    allowed = {J, alpha, eta} | (set(sub) if gg else set())
    extra = {s for e in (A_eff, A_perp) for s in e.free_symbols} - allowed
    if extra:
        raise ValueError(f"averaged factors depend on unexpected symbols {sorted(map(str, extra))}")
    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()
    if eps_order:  # the slow quantities and the factors as named intermediates
        slow_defs = slow_definitions(eps_order)
        slow = tuple(s for s, _ in slow_defs)
        factors_in_slow = [by_slow_monomial(in_slow_symbols(e), slow) for e in (A_eff, A_perp)]
        definitions = (*slow_defs, *zip((A_EFF, A_PERP), factors_in_slow, strict=True))
        A_eff, A_perp = A_EFF, A_PERP
    elif gg:
        A_eff, A_perp = A_eff.subs(sub), A_perp.subs(sub)
    r = radius()
    rhs = (
        vx,
        vy,
        -x / r**3 - c3 * x / r**5 + c4 * (-A_eff * sp.cos(lam) - A_perp * sp.sin(lam)),
        -y / r**3 - c3 * y / r**5 + c4 * (-A_eff * sp.sin(lam) + A_perp * sp.cos(lam)),
        nsun,
    )
    observables: dict[str, sp.Expr] = {"J": J}
    if factors is None:  # <Phibar>^(N)(J): the fast-angle average of the Poincare action
        from .model import observables as full_observables

        phibar = full_observables()["Phibar"]
        mean_phibar = averaged.averaged_observable(phibar, order, gg, eps_order=eps_order)
        observables["Phibar"] = slow_form(mean_phibar, gg, eps_order)
    if frequency is not None:
        observables["frequency"] = slow_form(frequency, gg, eps_order)
    return OdeModel(
        name=model_name(order, gg, eps_order),
        description=(
            f"averaged orbit model of order {order}"
            + (" with gravity-gradient terms" if gg else "")
            + (f" and their slow-rate corrections to eps order {eps_order}" if eps_order else "")
            + ", slow time"
        ),
        time=tau,
        states=AVERAGED_STATES,
        params=AVERAGED_PARAMS,
        rhs=rhs,
        observables=observables,
        definitions=definitions,
        header_note=(
            "Slow time tau. The order-N area factors A_eff(J), A_perp(J) of the Lie series "
            "are parameter-only and live in the cache k[]."
        ),
        orbit_states=ORBIT_STATES,
    )


def in_slow_symbols(expr: sp.Expr) -> sp.Expr:
    """A series' averaged quantity with cos 2 theta, sin 2 theta as the symbols c2t, s2t (the
    only form in which theta enters them)."""
    out = expr.xreplace({sp.cos(2 * theta): c2t, sp.sin(2 * theta): s2t})
    if theta in out.free_symbols:
        raise ValueError("theta enters an averaged quantity other than as cos 2theta, sin 2theta")
    return out


def slow_form(expr: sp.Expr, gg: bool, eps_order: int) -> sp.Expr:
    """An averaged observable in the model's terms: in the slow symbols (`slow_definitions`)
    with eps_order K > 0, in the state with gg alone."""
    if eps_order:
        return in_slow_symbols(expr)
    sub = slow_substitution()
    return expr.subs(sub) if gg else expr


def by_slow_monomial(expr: sp.Expr, slow: tuple[sp.Symbol, ...]) -> sp.Expr:
    """expr = sum_m C_m M_m, with M_m the distinct monomials in the ``slow`` symbols and C_m
    free of them (functions of J and the sail's parameters, computed once per run)."""
    groups: dict[sp.Expr, list[sp.Expr]] = {}
    for term in expanded_terms(expr):
        coeff, monomial = term.as_independent(*slow, as_Add=False)
        groups.setdefault(monomial, []).append(coeff)
    return sp.Add(*[sp.Add(*cs) * m for m, cs in groups.items()])


def expanded_terms(expr: sp.Expr):
    """The terms of sp.expand(expr), for a sum of products whose only sums are factors (as
    c J^k (sum of monomials)): each product distributed over its sums, one term at a time,
    instead of expanding the whole (terms that coincide are summed where they are collected).
    Any other form (a power of a sum) goes through sp.expand."""
    for term in sp.Add.make_args(expr):
        factors = sp.Mul.make_args(term)
        sums = [f for f in factors if f.is_Add]
        if any(f.is_Pow and f.base.is_Add for f in factors):
            yield from sp.Add.make_args(sp.expand(term))
        elif not sums:
            yield term
        else:
            rest = sp.Mul(*[f for f in factors if f is not sums[0]])
            for t in expanded_terms(sums[0]):
                yield from expanded_terms(rest * t)


# ---------------------------------------------------------------------------------------------
# Initial states: full <-> averaged (the attitude part is the series engine's map)


def slow_parameters(
    x_full: Sequence[float], eps_value: float, c2_value: float
) -> tuple[float, float]:
    """(delta, theta) = (eps^2 c2 / r^3, atan2(y, x) - lam) of a full state."""
    _, _, xx, yy, _, _, ll = x_full
    r = math.hypot(xx, yy)
    return eps_value**2 * c2_value / r**3, math.atan2(yy, xx) - ll


def orbit_rates(orbit: Sequence[float], p_g: Sequence[float], eps_order: int):
    """The slow rates of delta and theta at the orbit state (x, y, vx, vy, lam), to eps order
    K, from the full_g parameters (alpha, eta, eps, c2, c3, c4, nsun)."""
    from .series_numeric import slow_rates

    return slow_rates(tuple(orbit), p_g[2], p_g[3], p_g[4], p_g[6], eps_order)


def full_to_averaged(
    x_full: Sequence[float],
    p_full: Sequence[float],
    order: int,
    gg: bool = False,
    eps_order: int = 0,
) -> tuple[tuple[float, ...], tuple[float, ...], float]:
    """(averaged state, averaged params, mean angle psi) of a full state in region G.

    x_full = (phi, Phi, x, y, vx, vy, lam) in fast time, p_full in `FULL_G_PARAMS` order (a
    piecewise parameter vector may carry the two extra ratios, ignored). J is the series
    engine's mean action (`averaged.osculating_to_mean`), the adiabatic invariant; with gg it
    uses delta and theta of this state, and with eps_order K their slow rates. The mean orbit
    state is the osculating one (at this order the averaging transformation acts on the attitude
    pair only); the averaged model's time is tau = eps t and its velocities are already
    slow-time velocities.
    """
    from . import averaged

    if len(x_full) != 7:
        raise ValueError(f"a full state has 7 components, got {len(x_full)}")
    check_eps_order(eps_order, gg)
    p_g = tuple(float(v) for v in p_full[: len(FULL_G_PARAMS)])
    eps_value, c2_value = p_g[2], p_g[3]
    dl, th = slow_parameters(x_full, eps_value, c2_value) if gg else (0.0, 0.0)
    rates = orbit_rates(x_full[2:], p_g, eps_order)
    J_value, psi_value = averaged.osculating_to_mean(
        float(x_full[0]), float(x_full[1]), order, dl, th, rates=rates
    )
    return tuple(float(v) for v in x_full[2:]), p_g + (J_value,), psi_value


def averaged_to_full(
    x_avg: Sequence[float],
    p_avg: Sequence[float],
    psi_value: float,
    order: int,
    gg: bool = False,
    eps_order: int = 0,
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(full state, full_g params) of the averaged state, its J (last of p_avg) and mean angle psi.

    The inverse of `full_to_averaged`: (phi, Phi) = `averaged.mean_to_osculating(J, psi)`.
    """
    from . import averaged

    if len(x_avg) != 5 or len(p_avg) != len(AVERAGED_PARAMS):
        raise ValueError("averaged state has 5 components and parameters 8")
    check_eps_order(eps_order, gg)
    p_g = tuple(float(v) for v in p_avg[:-1])
    J_value = float(p_avg[-1])
    orbit = tuple(float(v) for v in x_avg)
    probe = (0.0, 0.0) + orbit
    dl, th = slow_parameters(probe, p_g[2], p_g[3]) if gg else (0.0, 0.0)
    rates = orbit_rates(orbit, p_g, eps_order)
    phi_value, Phi_value = averaged.mean_to_osculating(
        J_value, psi_value, order, dl, th, rates=rates
    )
    return (phi_value, Phi_value) + orbit, p_g
