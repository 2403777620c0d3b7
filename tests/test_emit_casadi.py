"""The SymPy -> CasADi translator, the model Functions, and the averaged-model builder."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from bounds import U, agree, agree_rel, rounding_K
from test_constants_tables import SAFETY

from lieavg.symbolic import averaged
from lieavg.symbolic.averaged_model import (
    AVERAGED_PARAMS,
    J,
    averaged_model,
    averaged_to_full,
    full_to_averaged,
)
from lieavg.symbolic.emit_casadi import (
    CasadiTranslator,
    casadi_functions,
    kepler_elements,
    serialized,
)
from lieavg.symbolic.model import full_g, full_piecewise, slow_substitution
from lieavg.symbolic.symbols import AVERAGED_STATES, c3, c4, lam, vx, vy, x, y

X0 = [0.2, 0.1, 1.1, 0.3, 0.1, 0.9, 0.4]
P0 = [0.8, 0.8, 0.036, 1.8, 1.6e-4, 3.7e-6, 8.9e-4]


def test_translator_covers_functions_exactly() -> None:
    a, b = sp.symbols("a b", real=True)
    sa, sb = ca.SX.sym("a"), ca.SX.sym("b")
    tr = CasadiTranslator({a: sa, b: sb})
    exprs = [
        sp.sin(a) * sp.cos(b) + sp.tan(a / 3),
        sp.atan2(b, a) + sp.sqrt(a**2 + b**2) + (a**2 + 1) ** sp.Rational(-5, 2),
        sp.exp(a) * sp.log(b + 5) - sp.Abs(a - b) + a**-3,
        sp.Piecewise((a, a > b), (b**2, sp.And(a <= b, b > 0)), (sp.sqrt(2), True)),
        sp.Min(a, b) + sp.Max(a, 2 * b) + sp.pi,
    ]
    f = ca.Function("f", [sa, sb], [tr(e) for e in exprs])
    got, want = [], []
    for av, bv in [(0.3, -0.7), (-1.2, 0.4), (-0.5, -0.9)]:
        got += [float(v) for v in f(av, bv)]
        want += [float(e.subs({a: av, b: bv})) for e in exprs]  # SymPy: correctly rounded
    # a handful of roundings and libm calls per value, no cancellation at these points
    agree_rel(
        got,
        want,
        1e-14,
        bound=None,
        label="CasADi vs SymPy, test functions",
        why="a few roundings, no cancellation",
    )


def test_translator_refuses_unknown_nodes() -> None:
    a = sp.Symbol("a")
    tr = CasadiTranslator({a: ca.SX.sym("a")})
    with pytest.raises(ValueError, match="no CasADi translation"):
        tr(sp.besselj(0, a))
    with pytest.raises(ValueError, match="no CasADi counterpart"):
        tr(sp.Symbol("b") + a)


def test_piecewise_function_outputs_region_and_switching() -> None:
    f = casadi_functions(full_piecewise())["full_piecewise_rhs"]
    p = P0 + [0.55, 0.44]
    assert f.name_out() == ["dxdt", "region", "switching"]
    for phi_value, region in [(0.1, 0), (1.5, 2), (-1.5, 1), (3.0, 3)]:
        state = [phi_value] + X0[1:]
        dxdt, reg, sw = f(0, state, p)
        args = np.array([P0[0] - phi_value, P0[0] + phi_value])
        s_ref = np.sin(args)
        # the argument's rounding through sin (u |arg cos arg|) + libm within 1 ulp, each side
        b = float(np.max(U * np.abs(args * np.cos(args) / s_ref))) + 4 * U
        agree_rel(
            np.array(sw.full()).ravel(),
            s_ref,
            SAFETY * b,
            bound=b,
            label="switching sin(alpha -+ phi)",
            why="argument rounding + 2 libm ulps",
        )
        assert int(reg) == region
        assert float(dxdt[0]) == X0[1]


def test_kepler_elements_of_a_known_orbit() -> None:
    # pericentre at r = 1 on the +y axis, speed for e = 0.2: v^2 = 1.2
    el = kepler_elements(sp.S(0), sp.S(1), -sp.sqrt(sp.Rational(6, 5)), sp.S(0))
    assert sp.simplify(el["a"] - sp.Rational(5, 4)) == 0
    assert sp.simplify(el["e"] - sp.Rational(1, 5)) == 0
    assert sp.simplify(el["gamma"] - sp.pi / 2) == 0


def test_observable_J_is_the_series_mean_action() -> None:
    obs = casadi_functions(full_g())["full_g_obs"]
    assert obs.name_out() == ["a", "e", "gamma", "Phibar", "J"]
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(5):
        state = list(X0)
        state[0], state[1] = rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)
        got = float(obs(0, state, P0)[4])
        r = math.hypot(state[2], state[3])
        dl = P0[2] ** 2 * P0[3] / r**3
        th = math.atan2(state[3], state[2]) - state[6]
        want = averaged.mean_action(state[0], state[1], 4, dl, th)
        worst = max(worst, abs(got - want) / max(1.0, abs(want)))
    # the same order-4 series evaluated by CasADi and by the Poisson-series evaluator
    agree(worst, 1e-14, bound=None, label="J obs vs mean_action", why="two evaluation orders")


def test_casadi_serialisation_is_deterministic() -> None:
    a = serialized(casadi_functions(full_g()))
    b = serialized(casadi_functions(full_g()))
    assert a == b and set(a) == {"full_g_rhs.casadi", "full_g_jac.casadi", "full_g_obs.casadi"}


@pytest.mark.parametrize("order", [1, 2, 4])
def test_averaged_model_is_eq38_with_series_factors(order: int) -> None:
    m = averaged_model(order)
    assert m.name == f"averaged_n{order}"
    assert m.states == AVERAGED_STATES and m.params == AVERAGED_PARAMS
    A_eff, A_perp = averaged.averaged_factors(order)
    r = sp.sqrt(x**2 + y**2)
    want_vx = -x / r**3 - c3 * x / r**5 + c4 * (-A_eff * sp.cos(lam) - A_perp * sp.sin(lam))
    want_vy = -y / r**3 - c3 * y / r**5 + c4 * (-A_eff * sp.sin(lam) + A_perp * sp.cos(lam))
    assert m.rhs[0] == vx and m.rhs[1] == vy
    assert sp.expand(m.rhs[2] - want_vx) == 0 and sp.expand(m.rhs[3] - want_vy) == 0
    assert J in m.rhs[2].free_symbols
    assert sp.expand(m.observables["frequency"] - averaged.frequency(order)) == 0
    obs = casadi_functions(m)[f"averaged_n{order}_obs"]
    assert obs.name_out() == ["a", "e", "gamma", "J", "Phibar", "frequency"]
    vals = [float(v) for v in obs(0, X0[2:], P0 + [0.03])]
    assert vals[3] == 0.03
    from lieavg.symbolic.model import observables

    mean_phibar = averaged.averaged_observable(observables()["Phibar"], order)
    for k, expr, what in (
        (5, averaged.frequency(order), "frequency"),
        (4, mean_phibar, "<Phibar>"),
    ):
        # CasADi's rounding of the series as written (u K / |v|); SymPy's value: correctly rounded
        v, kr = rounding_K(expr, {J: 0.03})
        b = U * kr / abs(v) + U
        agree_rel(
            vals[k],
            float(expr.subs(J, 0.03)),
            10 * b,
            bound=b,
            label=f"{what} obs vs SymPy",
            why="series rounding (u K) + u",
        )
    # the mean of the osculating action is close to J: its O(J^2) terms are small at J = 0.03
    agree(vals[4] - 0.03, 1e-4, bound=None, label="<Phibar> - J", why="O(J^2) correction")


def test_averaged_gg_uses_the_state() -> None:
    m = averaged_model(2, gg=True)
    assert m.name == "averaged_n2_gg"
    free = set().union(*(e.free_symbols for e in m.rhs))
    assert not free & set(slow_substitution())
    assert free <= set(AVERAGED_STATES) | set(AVERAGED_PARAMS)
    # same numbers as the factors evaluated at delta, theta of the state
    A_eff, A_perp = averaged.averaged_factors(2, gg=True)
    st = dict(zip(AVERAGED_STATES, X0[2:], strict=True))
    pv = dict(zip(AVERAGED_PARAMS, P0 + [0.03], strict=True))
    sub = {k: v.subs(st).subs(pv) for k, v in slow_substitution().items()}
    a_x = -(A_eff * sp.cos(lam) + A_perp * sp.sin(lam)).subs(sub).subs(pv).subs(st)
    r = math.hypot(X0[2], X0[3])
    kepler = -X0[2] / r**3 - P0[4] * X0[2] / r**5
    # SymPy's Float arithmetic (53 bits) and the float formula: each a few dozen roundings of
    # terms without cancellation (the Kepler term dominates)
    agree_rel(
        float(m.rhs[2].subs(st).subs(pv)),
        kepler + P0[5] * float(a_x),
        1e-14,
        bound=None,
        label="gg rhs vs Kepler + c4 a_x",
        why="a few dozen roundings, no cancellation",
    )


def test_averaged_model_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="order"):
        averaged_model(0)
    with pytest.raises(ValueError, match="unexpected symbols"):
        averaged_model(1, factors=lambda n, gg: (sp.Symbol("q") * J, sp.S.Zero))


@pytest.mark.parametrize("gg", [False, True])
def test_initial_state_maps_round_trip(gg: bool) -> None:
    xa, pa, psi = full_to_averaged(X0, P0, 4, gg=gg)
    assert xa == tuple(X0[2:]) and pa[:-1] == tuple(P0)
    r = math.hypot(X0[2], X0[3])
    dl = P0[2] ** 2 * P0[3] / r**3 if gg else 0.0
    th = math.atan2(X0[3], X0[2]) - X0[6] if gg else 0.0
    assert pa[-1] == averaged.mean_action(X0[0], X0[1], 4, dl, th)
    back, p_back = averaged_to_full(xa, pa, psi, 4, gg=gg)
    assert p_back == tuple(P0) and back[2:] == tuple(X0[2:])

    # the series maps are inverse to their truncation order: the round trip's error is the
    # truncation's, bounded by the next orders' changes summed as a geometric tail
    def trip(n):
        xa, pa, psi = full_to_averaged(X0, P0, n, gg=gg)
        return np.array(averaged_to_full(xa, pa, psi, n, gg=gg)[0][:2])

    t4, t5, t6 = trip(4), trip(5), trip(6)
    d4, d5 = np.max(np.abs(t4 - t5)), np.max(np.abs(t5 - t6))
    # the tail after t5 is at most d5 / (1 - q) for orders shrinking by q: twice the ratio seen
    # (~0.03, slowly growing with the order)
    q = 2 * d5 / d4
    assert q < 0.5
    b = d4 + d5 / (1 - q) + 4 * U  # + the rounding of the O(1) values
    err = np.abs(np.array(back[:2]) - np.array(X0[:2]))
    agree(
        err,
        10 * b,
        bound=b,
        label="(phi, Phi) round trip, order 4",
        why="next orders' geometric tail",
    )


def test_the_kepler_elements_follow_the_declared_orbit_states():
    """The CasADi observables add the osculating elements where the model declares its orbit
    states (the sail's models), not where some states happen to be named x, y, vx, vy."""
    import dataclasses

    from lieavg.symbolic.emit_casadi import observable_exprs
    from lieavg.symbolic.model import full_g

    m = full_g()
    assert {"a", "e", "gamma"} <= set(observable_exprs(m))
    bare = dataclasses.replace(m, orbit_states=())
    assert not {"a", "e", "gamma"} & set(observable_exprs(bare))
    with pytest.raises(ValueError, match="orbit_states"):
        dataclasses.replace(m, orbit_states=("x", "y"))
