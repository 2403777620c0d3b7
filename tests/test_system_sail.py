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
    assert _same(K, averaged.normal_form(order, gg=True))
    a_u, _ = model.srp_factors_g()
    A_eff = -A.averaged_expr(a_u).subs(J_SYSTEM, averaged.J)
    assert _same(A_eff, averaged.averaged_factors(order, gg=True)[0])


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
    ref = averaged.normal_form(order, gg=True, eps_order=eps_order)
    ref = ref.xreplace({s: names[s.name] for s in ref.free_symbols if s.name in names})
    assert _same(mine, ref)
