"""The normal form with slowly varying gravity gradient (`symbolic.adiabatic`), checked by
independent routes: the frozen normal form at K = 0, the exact forced response of the
linearised attitude, direct integration of a prescribed slowly varying delta(t), theta(t), and
the slow rates against hand-derived formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from lieavg.symbolic import adiabatic, averaged, model, series_numeric
from lieavg.symbolic.averaged_model import averaged_model, model_name
from lieavg.symbolic.lie import GG_PARAM_MAP, normalize
from lieavg.symbolic.registry import model_key
from lieavg.symbolic.series_convert import to_rational_series
from lieavg.symbolic.symbols import Phi, delta, phi, slow_rate, theta

SQRT2 = math.sqrt(2.0)


def test_k0_is_the_frozen_normal_form():
    """normalize_slow at K = 0 (its own loop) gives lie.normalize's generators and normal form."""
    K_expr = model.fast_hamiltonian_g()
    ring = adiabatic.slow_ring(0)
    H = to_rational_series(K_expr, ring, 7, GG_PARAM_MAP)
    slow = adiabatic.normalize_slow(H, 6, 0)
    frozen = normalize(K_expr, 6)
    assert slow.normal_form == frozen.normal_form
    assert [n for n, _ in slow.generators] == [n for n, _ in frozen.generators]
    assert all(a == b for (_, a), (_, b) in zip(slow.generators, frozen.generators, strict=True))


def test_k0_models_and_names_are_unchanged():
    """K = 0 keeps the frozen models and names; and the K = 2 factors, derived by the slowly
    varying normalization with its extra parameters, reduce to the frozen ones when the orbit
    stands still (every slow rate 0)."""
    frozen = averaged.averaged_factors(4, gg=True)
    assert averaged.averaged_factors(4, gg=True, eps_order=0) == frozen
    still = {slow_rate(n, k): 0 for n in ("delta", "theta") for k in (1, 2)}
    for slow, f in zip(averaged.averaged_factors(4, gg=True, eps_order=2), frozen, strict=True):
        assert sp.expand(slow.subs(still) - f) == 0
    assert model_name(8, True, 0) == "averaged_n8_gg"
    assert model_name(8, True, 2) == "averaged_n8_gg_k2"
    assert model_key("averaged", 8, True, 0) == model_key("averaged", 8, True)
    m0, m = averaged_model(2, gg=True), averaged_model(2, gg=True, eps_order=0)
    assert m.name == m0.name and m.rhs == m0.rhs


def test_named_intermediates_close_to_the_factors_in_the_state():
    """The K = 2 model keeps delta, cos 2theta, sin 2theta, the slow rates and A_eff, A_perp as
    definitions. Closed, its rhs is the series' factors with delta, theta and the rates put in
    as functions of the state directly (an independent substitution), at random states, to
    rounding; K = 0 has none."""
    m = averaged_model(2, gg=True, eps_order=2)
    assert [s.name for s, _ in m.definitions] == [
        "delta",
        "c2t",
        "s2t",
        "delta_s1",
        "delta_s2",
        "theta_s1",
        "theta_s2",
        "A_eff",
        "A_perp",
    ]
    assert not averaged_model(2, gg=True).definitions
    sub = model.slow_substitution() | model.slow_rate_substitution(2)
    A_eff, A_perp = (e.subs(sub) for e in averaged.averaged_factors(2, gg=True, eps_order=2))
    r = model.radius()
    direct = (
        -m.states[0] / r**3
        - m.params[4] * m.states[0] / r**5
        + m.params[5] * (-A_eff * sp.cos(m.states[4]) - A_perp * sp.sin(m.states[4]))
    )
    args = m.states + m.params
    got = sp.lambdify(args, m.closed(m.rhs[2]), "math")
    want = sp.lambdify(args, direct, "math")
    rng = np.random.default_rng(7)
    for _ in range(20):
        st = [*rng.uniform(-2, 2, 2), *rng.uniform(-1, 1, 2), rng.uniform(0, 6)]
        pa = [0.8, 0.8, 0.04, 1.8, 1.6e-4, 0.3, 9e-4, 0.1]  # c4 large: the factors show
        assert got(*st, *pa) == pytest.approx(want(*st, *pa), rel=1e-12, abs=1e-14)


def test_definitions_are_checked_and_closed_in_order():
    """A definition may use the states, the parameters and earlier definitions only; closed()
    replaces them all, the later first."""
    from dataclasses import replace

    m = averaged_model(1)
    a, b = sp.symbols("a b", real=True)
    x0, y0 = m.states[:2]
    ok = replace(m, definitions=((a, x0 * y0), (b, a + m.params[0])), rhs=(b,) + m.rhs[1:])
    assert ok.closed(ok.rhs[0]) == x0 * y0 + m.params[0]
    with pytest.raises(ValueError, match="earlier definition"):
        replace(m, definitions=((b, a), (a, x0)))
    with pytest.raises(ValueError, match="distinct"):
        replace(m, definitions=((x0, y0),))


def test_eps_order_needs_the_gravity_gradient_terms():
    with pytest.raises(ValueError, match="gg"):
        averaged.averaged_factors(2, gg=False, eps_order=1)
    with pytest.raises(ValueError, match="needs gg"):
        model_key("averaged", 2, False, 1)
    with pytest.raises(ValueError, match="eps order"):
        model_key("averaged", 2, True, series_numeric.MAX_EPS_ORDER + 1)


def test_odd_eps_orders_leave_the_averages_alone():
    """Time reversal (t -> -t, Phi -> -Phi, every first rate -> minus itself) leaves the psi-
    averages of phi-only observables even in the rates: K = 1 adds nothing to A_eff, A_perp."""
    assert averaged.averaged_factors(4, gg=True, eps_order=1) == averaged.averaged_factors(
        4, gg=True
    )
    A2 = averaged.averaged_factors(4, gg=True, eps_order=2)[0]
    assert {s.name for s in A2.free_symbols} >= {"delta_s2", "theta_s1"}


def _forced_map(K, d0, w):
    """(phi, Phi) of the mean point J = 0 at theta = pi/8, delta = d0 (constant), theta rate w
    (per s): the attitude's forced response, to eps order K; the part odd in delta."""
    rates = tuple((0.0, w if k == 1 else 0.0) for k in range(1, K + 1))
    th = math.pi / 8
    plus = series_numeric.mean_to_osculating(0.0, 0.0, 6, d0, th, rates=rates)
    minus = series_numeric.mean_to_osculating(0.0, 0.0, 6, -d0, th, rates=rates)
    return tuple((p - m) / 2 for p, m in zip(plus, minus, strict=True))


@pytest.mark.parametrize("w", [0.05, 0.1])
def test_linearised_forced_response_matches_the_closed_form(w):
    """phi'' + 2 phi = delta sin 2theta with theta = w s (s = sqrt(2) t): phi_p = (delta/2)
    sin 2theta / (1 - 4 w^2), Phi_p = sqrt(2) delta w cos 2theta / (1 - 4 w^2). The order-K map
    is this expanded to w^K; the first neglected term bounds its error (the part odd in delta
    is exact to delta^3 ~ 1e-12 of it)."""
    d0, s2t, c2t = 1e-4, math.sin(math.pi / 4), math.cos(math.pi / 4)
    exact = (d0 / 2 * s2t / (1 - 4 * w * w), SQRT2 * d0 * w * c2t / (1 - 4 * w * w))
    # neglected at K: phi from w^2 on (K < 2) or w^4 (K = 2); Phi from w^1 (K = 0) or w^3
    neglected = {
        0: (d0 / 2 * s2t * 4 * w * w, SQRT2 * d0 * w * c2t),
        1: (d0 / 2 * s2t * 4 * w * w, SQRT2 * d0 * w * c2t * 4 * w * w),
        2: (d0 / 2 * s2t * 16 * w**4, SQRT2 * d0 * w * c2t * 4 * w * w),
    }
    for K in (0, 1, 2):
        got = _forced_map(K, d0, w)
        for g, e, n in zip(got, exact, neglected[K], strict=True):
            err = abs(g - e)
            # the neglected tail is geometric in 4 w^2: the first term / (1 - 4 w^2) exactly,
            # with an allowance for the part cubic in delta and for rounding
            assert err <= 1.05 * n / (1 - 4 * w * w) + 1e-12 * abs(e), (K, g, e, err, n)
            assert err >= 0.9 * n, (K, err, n)  # and it is that term: the order is the claimed one


def _mean_action_spread(K, eps, order=5, d0=0.02, phi0=0.2):
    """max - min of the order-(N, K) mean action along phi'' = -dK/dphi with delta = d0 (1 +
    0.4 cos eps t), theta = 0.7 eps t + 0.3, over four slow periods."""
    K_expr = model.fast_hamiltonian_g()
    rhs = sp.lambdify((phi, Phi, delta, theta), [sp.diff(K_expr, Phi), -sp.diff(K_expr, phi)])

    def slow(t):  # delta, theta and their t-derivatives 0..3
        c, s = math.cos(eps * t), math.sin(eps * t)
        dl = [d0 * (1 + 0.4 * c), -0.4 * d0 * eps * s, -0.4 * d0 * eps**2 * c,
              0.4 * d0 * eps**3 * s]  # fmt: skip
        return dl, [0.7 * eps * t + 0.3, 0.7 * eps, 0.0, 0.0]

    T = 8 * math.pi / eps
    ts = np.linspace(0, T, 3001)
    sol = solve_ivp(lambda t, y: rhs(y[0], y[1], *[v[0] for v in slow(t)]), (0, T),
                    [phi0, 0.0], t_eval=ts, rtol=1e-12, atol=1e-14, method="DOP853")  # fmt: skip
    sl = [slow(t) for t in ts]
    dl = np.array([d[0] for d, _ in sl])
    th = np.array([q[0] for _, q in sl])
    rates = np.array([[(d[k] / SQRT2**k, q[k] / SQRT2**k) for k in range(1, K + 1)]
                      for d, q in sl]).reshape(len(ts), K, 2)  # fmt: skip
    J = series_numeric.mean_actions(sol.y[0], sol.y[1], order, dl, th, rates if K else None)
    return J.max() - J.min()


@pytest.mark.parametrize("K", [0, 1, 2])
def test_mean_action_is_conserved_to_the_claimed_eps_order(K):
    """Halving eps divides the mean action's spread by 2^(K+1): the (N, K) normal form removes
    the angle to eps order K. Tolerance: the next order changes the ratio by O(eps) ~ 5%."""
    a, b = _mean_action_spread(K, 0.1), _mean_action_spread(K, 0.05)
    assert 0.85 * 2 ** (K + 1) <= a / b <= 1.15 * 2 ** (K + 1), (a, b, a / b)


def test_slow_rates_match_hand_derived_formulas():
    """d/ds = eps/sqrt2 d/dtau along gravity and J2 (the force is central: x ay - y ax = 0)."""
    eps, c2, c3, nsun = 0.036, 1.81, 1.65e-4, 8.9e-4
    for x, y, vx, vy, lam in [(0.9, 0.3, -0.2, 1.0, 0.1), (0.3375, 0.0, 0.0, 1.9245, 0.0),
                              (-0.4, -0.5, 0.9, -0.7, 2.0)]:  # fmt: skip
        r2 = x * x + y * y
        r = math.sqrt(r2)
        rv, h, v2 = x * vx + y * vy, x * vy - y * vx, vx * vx + vy * vy
        g = -(1 / r**3 + c3 / r**5)
        ra = g * r2
        dl = eps**2 * c2 / r**3
        d1 = -3 * dl * rv / r2
        d2 = -3 * dl * ((v2 + ra) / r2 - 5 * rv * rv / r2**2)
        t1 = h / r2 - nsun
        t2 = -2 * h * rv / r2**2
        k = eps / SQRT2
        want = ((k * d1, k * t1), (k * k * d2, k * k * t2))
        got = series_numeric.slow_rates((x, y, vx, vy, lam), eps, c2, c3, nsun, 2)
        np.testing.assert_allclose(np.array(got), np.array(want), rtol=1e-12, atol=1e-300)


def test_vectorised_evaluation_agrees_with_the_pointwise_one():
    _, _, imap = averaged.coordinate_maps(4, gg=True, eps_order=2)
    rng = np.random.default_rng(7)
    z = rng.normal(size=5) * 0.2 + 1j * rng.normal(size=5) * 0.2
    p = {k: rng.normal(size=5) * 0.01 for k in imap.ring.params}
    many = series_numeric.evaluate_many(imap, z, p)
    for i in range(5):
        one = imap.evaluate_z(z[i], {k: v[i] for k, v in p.items()})
        assert abs(many[i] - one) <= 1e-14 * max(1.0, abs(one))


# DOP853 builds one library per model where Taylor builds two lane widths; the rows'
# relations hold whichever integrator runs them, and the slow run checks the default one
@pytest.mark.parametrize("integrator", ["dop853", pytest.param("auto", marks=pytest.mark.slow)])
def test_the_study_rows_per_eps_order(integrator):
    """compare --gg --eps-order 2: rows for K = 0, 1, 2 at each order. From Phi = 0 the K = 1
    map adds nothing (time reversal: its terms are odd in Phi) and K = 1 leaves the averages
    alone, so its row equals K = 0's to the bit; K = 2 changes the model."""
    import lieavg

    r = lieavg.compare(None, orders=[1], ics=2, years=0.003, gg=True, eps_order=2,
                       integrator=integrator)  # fmt: skip
    rows = {row["eps_order"]: row for row in r.orders}
    assert sorted(rows) == [0, 1, 2] and r.eps_order == 2
    for key in ("max_da", "max_de", "max_dgamma"):
        assert rows[1][key] == rows[0][key]
        assert rows[2][key] != rows[0][key]
    assert {"j", "max_de"} <= set(rows[2]["per_ic"][0])
    assert "max_de_nonresonant" in rows[2]
    ic = r.initial_conditions[0]
    assert ic["attitude_cycles_per_orbit"] > 1 and "resonance" in ic


def test_mean_action_drift_falls_with_the_eps_order():
    """J_mean_drift of one full run (j = 205, 0.05 year, 186 orbits): the (4, K) mean action
    scatters less at K = 2 than at K = 0 (docs/results.md has the whole year)."""
    import lieavg

    drift = {}
    for K in (0, 2):
        run = lieavg.simulate(None, "full", j=205, years=0.05, order=4, eps_order=K)
        drift[K] = run.J_mean_drift
        assert run.eps_order == K and math.isfinite(run.J_mean_trend)
    assert drift[2] < drift[0] / 2, drift


def test_time_derivative_adds_the_terms_that_components_share():
    """Images that do not shift every key alike (D u = Z1 lowers the grade of the weighted u,
    D v = -s Z1 keeps it): the derivative is regrouped by grade, and two source components
    that give the same monomial add. D(I (u s + u^2 v)) = I (Z1 s + 3 u v Z1 - u^2 s Z1)."""
    from lieavg.symbolic.adiabatic import time_derivative
    from lieavg.symbolic.series import SeriesRing

    R = SeriesRing(["u", "v", "s", "Z1"], {"u": 1}, {"Z1": 1}, 1)
    u, v, s, Z1 = (R.ctx.gens()[2 + k] for k in range(4))
    images = [(2, Z1), (3, -s * Z1), (4, v * Z1)]
    f = R.from_dict({(1, 1, 1, 0, 1, 0): 1, (1, 1, 2, 1, 0, 0): 1})
    D = time_derivative(f, 1, images, (0, 0, 0, 1))
    got = {e: r for e, r, _ in D.terms()}
    assert got == {(1, 1, 0, 0, 1, 1): 1, (1, 1, 1, 1, 0, 1): 3, (1, 1, 2, 0, 1, 1): -1}


def test_the_factors_by_slow_monomial_are_those_of_the_whole_expansion():
    """`by_slow_monomial` distributes term by term (`expanded_terms`); its result is the one
    of sp.expand on the whole factor, grouped the same way, as a SymPy tree (the eps-order
    models' emitted C depends on it)."""
    from lieavg.symbolic.averaged_model import by_slow_monomial, in_slow_symbols

    slow = tuple(s for s, _ in model.slow_definitions(2))
    for f in averaged.averaged_factors(6, gg=True, eps_order=2):
        f = in_slow_symbols(f)
        groups: dict = {}
        for term in sp.Add.make_args(sp.expand(f)):
            coeff, monomial = term.as_independent(*slow, as_Add=False)
            groups.setdefault(monomial, []).append(coeff)
        ref = sp.Add(*[sp.Add(*cs) * m for m, cs in groups.items()])
        assert by_slow_monomial(f, slow) == ref
    x, y = sp.symbols("x y")
    assert by_slow_monomial(2 * (x + 1) ** 2 * y + x * (y + 3), (y,)) == (
        sp.expand(2 * (x + 1) ** 2 + x) * y + 3 * x
    )
