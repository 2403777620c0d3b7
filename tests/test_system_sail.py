"""The sail's gravity-gradient normal forms by the general route against the sail's own.

Two independent derivations of one result: `lieavg.System` (a perturbation weight for delta,
the general linear map and ring variables; for eps order K, the slow states' derivatives as
ring variables with d/dtau closed on the ring) against `lieavg.symbolic.averaged` and
`symbolic.adiabatic` (the sail's gg ring of delta, cos 2 theta, sin 2 theta and the slow rates
d_k, t_k; checked against the paper, the elliptic integrals and full integrations in
test_averaged.py and test_adiabatic.py). They agree exactly, as SymPy expressions.
"""

from __future__ import annotations

import pytest
import sympy as sp

import lieavg
from lieavg.symbolic import averaged, model
from lieavg.symbolic.symbols import Phi, delta, phi, theta

J_SYSTEM = sp.Symbol("J", real=True)


def _same(a: sp.Expr, b: sp.Expr) -> bool:
    return sp.simplify(sp.expand_trig(sp.expand(a - b))) == 0


@pytest.mark.parametrize("order", [4, 8])
def test_the_frozen_gravity_gradient_normal_form_and_area_factor(order):
    """delta moves the equilibrium and the frequency (omega^2 = 2 (1 + delta cos 2 theta) at
    first order): the System gets both from the terms of degree 1 and 2 in phi, Phi that the
    perturbation brings."""
    A = lieavg.systems.sail_attitude(gravity_gradient=True).averaged(order)
    K = A.normal_form().subs(J_SYSTEM, averaged.J)
    ring = averaged.ring_normal_form_coefficients(order, gg=True)
    assert _same(K, sp.Add(*[c * averaged.J**k for k, c in ring.items()]))
    a_u, _ = model.srp_factors_g()
    A_eff = -A.averaged_expr(a_u).subs(J_SYSTEM, averaged.J)
    assert _same(A_eff, -averaged.ring_averaged_observable(a_u, order, gg=True))


@pytest.mark.parametrize(
    ("order", "gg", "eps_order"),
    [
        (0, False, 0),
        (4, False, 0),
        (8, True, 0),
        (4, True, 1),
        pytest.param(6, True, 2, marks=pytest.mark.slow),
    ],
)
def test_the_named_models_series_are_the_systems_term_for_term(order, gg, eps_order):
    """The named averaged models take their normal form, area factors and coordinate maps
    from the sail's attitude System (`symbolic.sail_system`). They equal the sail ring's as
    SymPy trees and exact series, not only in value: the emitted C of every named model is
    unchanged (`lieavg generate --check`), and so is every number of the maps. <Phibar>
    with the gravity gradient equals it in value; its terms are grouped otherwise (the ring
    route keeps a factor sqrt 2 outside)."""
    w = 1
    assert averaged.normal_form_coefficients(order, gg, w, eps_order) == (
        averaged.ring_normal_form_coefficients(order, gg, w, eps_order)
    )
    for f in model.srp_factors_g():
        mine = averaged.averaged_observable(f, order, gg, w, eps_order)
        assert mine == averaged.ring_averaged_observable(f, order, gg, w, eps_order)
    phibar = model.observables()["Phibar"]
    mine = averaged.averaged_observable(phibar, order, gg, w, eps_order)
    ref = averaged.ring_averaged_observable(phibar, order, gg, w, eps_order)
    assert sp.expand(mine - ref) == 0
    # the coordinate maps, converted from the System's variables (z_sys = 2^(1/4) z), equal
    # the ring's as exact series: every number series_numeric evaluates is the same
    maps = averaged.coordinate_maps(order, gg, w, eps_order=eps_order)
    ring = averaged.ring_maps(order, gg, str(w), "zero_average", eps_order)
    for a, b in zip(maps, ring, strict=True):
        assert a.ring == b.ring and a.shift == b.shift
        assert list(a.terms()) == list(b.terms())


def _slow_sail(eps_order: int):
    """The attitude with delta and theta slow states whose derivatives in the series time
    s = sqrt(2) t (omega0 = sqrt 2: tau = s) are the slow states D_k, T_k: d^k delta/ds^k =
    D_k, as the sail's route names them delta_s<k>."""
    eps = sp.Symbol("eps", positive=True)
    D = [sp.Symbol(f"D{k}", real=True) for k in range(1, eps_order + 1)]
    T = [sp.Symbol(f"T{k}", real=True) for k in range(1, eps_order + 1)]
    w0 = sp.sqrt(2)
    chain = [(delta, D), (theta, T)]
    slow, rates = [], []
    for z, ds in chain:
        for k, x in enumerate([z, *ds]):
            slow.append(x)
            rates.append(eps * w0 * ds[k] if k < eps_order else sp.S.Zero)
    S = lieavg.System(fast=(phi, Phi), hamiltonian=model.fast_hamiltonian_g(), slow=slow,
                      slow_rhs=rates, parameters={eps: 1.0}, perturbation=delta, small=eps,
                      name="sail_gg_slow")  # fmt: skip
    names = {f"delta_s{k}": d for k, d in enumerate(D, 1)} | {
        f"theta_s{k}": t for k, t in enumerate(T, 1)
    }
    return S, names, eps


@pytest.mark.parametrize(("order", "eps_order"), [(4, 1), (4, 2), (6, 2)])
def test_the_slowly_varying_gravity_gradient_normal_form(order, eps_order):
    S, names, eps = _slow_sail(eps_order)
    mine = S.averaged(order, eps_order=eps_order).normal_form()
    mine = mine.subs(J_SYSTEM, averaged.J).subs(eps, 1)
    ring = averaged.ring_normal_form_coefficients(order, gg=True, eps_order=eps_order)
    ref = sp.Add(*[c * averaged.J**k for k, c in ring.items()])
    ref = ref.xreplace({s: names[s.name] for s in ref.free_symbols if s.name in names})
    assert _same(mine, ref)


@pytest.mark.parametrize("eps_order", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_the_sail_with_the_gravity_gradient_as_one_system_reproduces_the_sails_runs(eps_order):
    """lieavg.systems.sail(case, gravity_gradient=True) through the general path against the
    sail's own models. The full model is the same equations, bit for bit. The averaged one
    (order 4: fast time, DOP853 at 1e-14, global error ~1e4 tol on averaged systems,
    docs/runtime.md) against the sail's averaged_n4_gg (slow time, Taylor at 1e-12: ~steps x
    tol) agrees to the sum of the two, 1e-9; its mean action is the sail's to rounding (the
    same normalization and I-map, 1e-14). At eps order 1 the System's ring has the orbit's
    slow quantities (measured: J to 4e-16, the orbit to 1e-10)."""
    from lieavg.runtime import api
    from lieavg.runtime import experiment as xp
    from lieavg.runtime.case import paper

    case = paper()
    S = lieavg.systems.sail(case, gravity_gradient=True)
    assert S.perturbation and S.small is not None
    p = case.sail
    phi0, years = 0.3 * p.alpha, 0.004
    start = dict(zip(("phi", "Phi", "x", "y", "vx", "vy", "lam"),
                     xp.full_initial_state(p, phi0, case=case), strict=True))  # fmt: skip
    t_end = years * xp.year_fast(case.constants())
    mine = S.simulate("full", initial=start, t_end=t_end, tol=1e-12)
    ref = api.simulate(case, "full", phi0=phi0, years=years, tol=1e-12, integrator="dop853")
    assert mine.final_state == ref.final_state
    assert len(mine.records["sigma"]) == ref.crossings
    mean = S.simulate("averaged", order=4, eps_order=eps_order, initial=start, t_end=t_end,
                      tol=1e-14)  # fmt: skip
    ref = api.simulate(case, "averaged", phi0=phi0, years=years, tol=1e-12, order=4, gg=True,
                       eps_order=eps_order)  # fmt: skip
    assert mean.final_state["J"] == pytest.approx(ref.J, rel=1e-14)
    for k, v in ref.final_state.items():
        assert mean.final_state[k] == pytest.approx(v, abs=1e-9)


def _generic_orbit_point(case):
    """A full state off the initial one's symmetries (there d delta/ds = 0 and Phi = 0)."""
    from lieavg.runtime import experiment as xp

    start = xp.full_initial_state(case.sail, 0.3 * case.sail.alpha, case=case)
    v = dict(zip(("phi", "Phi", "x", "y", "vx", "vy", "lam"), start, strict=True))
    v["Phi"] += 0.1
    v["lam"] += 0.7
    v["x"] *= 0.93
    v["y"] += 0.2 * v["x"]
    v["vx"] += 0.13 * v["vy"]
    return v


@pytest.mark.parametrize(
    ("order", "K"),
    [(4, 1), pytest.param(6, 2, marks=pytest.mark.slow)],  # 3 s, 12 s cold
)
def test_the_sail_with_its_orbit_as_slow_states_at_eps_order_k(order, K):
    """lieavg.systems.sail(case, gravity_gradient=True) at eps order 2: the fast motion
    depends on the orbit through 1/r^3 and cos(2 atan2(y, x) - 2 lam), whose derivatives do
    not close in the orbit state, so the System takes them as slow quantities with
    derivatives of their own (`_Core._closed_bases`). At a generic orbit point its frequency,
    averaged SRP factor and mean action agree with the sail's route (delta, theta and their
    rates from `series_numeric.slow_rates`). Both are the same exact series, evaluated in
    doubles: 1e-12 allows 1e4 roundings of the sums' terms."""
    import math

    from lieavg.runtime.case import paper
    from lieavg.symbolic import series_numeric

    case = paper()
    A = lieavg.systems.sail(case, gravity_gradient=True).averaged(order, eps_order=K)
    assert A.core.quantities  # the slow quantities' ring, not the orbit state's
    v = _generic_orbit_point(case)
    slow = {k: v[k] for k in ("x", "y", "vx", "vy", "lam")}
    P = {s.name: x for s, x in A.system.resolve(slow).items()}
    ref = {"delta": P["eps"] ** 2 * P["c2"] / math.hypot(v["x"], v["y"]) ** 3,
           "theta": math.atan2(v["y"], v["x"]) - v["lam"]} | {
               k: P[k] for k in ("alpha", "eta", "c2", "eps")}  # fmt: skip
    rates = series_numeric.slow_rates(tuple(slow.values()), P["eps"], P["c2"], P["c3"],
                                      P["nsun"], K)  # fmt: skip
    assert abs(rates[0][0]) > 1e-3  # delta moves here
    for k, (d_delta, d_theta) in enumerate(rates, 1):
        ref[f"delta_s{k}"], ref[f"theta_s{k}"] = d_delta, d_theta

    def at(expr: sp.Expr, J_value: float) -> float:
        syms = sorted(expr.free_symbols, key=lambda s: s.name)
        vals = [J_value if s.name == "J" else ref.get(s.name, slow.get(s.name)) for s in syms]
        return float(sp.lambdify(syms, expr, "math", cse=True)(*vals))

    a_u, _ = model.srp_factors_g()
    # the sail ring's route (the named models' series are the attitude System's)
    b = averaged.ring_normal_form_coefficients(order, gg=True, eps_order=K)
    w_ref = sp.Add(*[k * c * averaged.J ** (k - 1) for k, c in b.items() if k])
    A_eff_ref = -averaged.ring_averaged_observable(a_u, order, gg=True, eps_order=K)
    A_eff = -A.averaged_expr(a_u)
    for J_value in (0.05, 0.2, 0.4):
        assert A.frequency(J_value, **slow) == pytest.approx(at(w_ref, J_value), rel=1e-12)
        assert at(A_eff, J_value) == pytest.approx(at(A_eff_ref, J_value), rel=1e-12)
    J_mine, psi_mine = A.to_mean(v["phi"], v["Phi"], **slow)
    J_ref, psi_ref = averaged.osculating_to_mean(v["phi"], v["Phi"], order, ref["delta"],
                                                 ref["theta"], rates=rates)  # fmt: skip
    assert J_mine == pytest.approx(J_ref, rel=1e-12)
    J_frozen, _ = averaged.osculating_to_mean(v["phi"], v["Phi"], order, ref["delta"],
                                              ref["theta"])  # fmt: skip
    assert abs(J_ref - J_frozen) > 1e-9 * J_ref  # the rates' share is far above the tolerance
    assert psi_mine == pytest.approx(psi_ref, abs=1e-12)
