"""lieavg.System: a user's own fast-slow system, against exact results.

- the plain pendulum's frequency against the complete elliptic integral;
- a Hamiltonian that is not p^2/2 + V(q) (a q-dependent inertia and a q p cross term), about an
  equilibrium away from the origin, with an observable that depends on p: frequency and
  averages at order 20 against quadratures over the exact orbit (tests/orbit_quadrature.py);
- the full and the averaged model through the generated C over 1000 fast periods, within the
  first-order averaging bound;
- bad systems refused with one line, nothing written.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from orbit_quadrature import orbit_through
from scipy.special import ellipk

import lieavg
from lieavg.symbolic.model import Crossing
from lieavg.symbolic.system import SystemDefinitionError

q, p = sp.symbols("q p", real=True)
kappa = sp.Symbol("kappa", positive=True)
Q0, P0 = sp.Rational(2, 5), sp.Rational(-7, 10)


def off_origin():
    """H = y^2 / (2 (1 + kappa x^2)) + 5/4 (1 - cos x) + x y / 2 + x^3 / 5, x = q - 2/5,
    y = p + 7/10: omega0 = 1 with a cross term, an inertia that depends on q, no symmetry."""
    x, y = q - Q0, p - P0
    H = y**2 / (2 * (1 + kappa * x**2)) + sp.Rational(5, 4) * (1 - sp.cos(x)) + x * y / 2 + x**3 / 5
    return lieavg.System(fast=(q, p), hamiltonian=H, equilibrium={q: Q0, p: P0},
                         parameters={kappa: 1 / 3}, name="off_origin"), H  # fmt: skip


def test_the_pendulum_frequency_is_the_elliptic_integrals():
    S = lieavg.systems.pendulum(m=2.0, g=9.81, l=0.5)
    A = S.averaged(20)
    m, g, l = sp.symbols("m g l", positive=True)
    J = sp.Symbol("J", real=True)
    K = sp.series(A.normal_form(), J, 0, 3).removeO()
    assert sp.simplify(K - (sp.sqrt(g / l) * J - J**2 / (16 * m * l**2))) == 0
    w0 = math.sqrt(9.81 / 0.5)
    for amplitude in (0.3, 0.7, 1.0):
        Jm, _ = A.to_mean(amplitude, 0.0)
        exact = math.pi * w0 / (2 * ellipk(math.sin(amplitude / 2) ** 2))
        # order 20 at J / J_separatrix <= 0.3: the truncation is below 1e-12 (measured 2e-16)
        assert A.frequency(Jm) == pytest.approx(exact, rel=1e-10)


@pytest.mark.slow  # the order-20 derivation, the suite's longest test (28 s); order 10 below
def test_order_20_frequency_and_averages_match_quadratures_over_the_orbit():
    S, H = off_origin()
    A = S.averaged(20)
    f = p**3 + sp.cos(q) * p
    for s in (0.05, 0.15, 0.3):
        ref = orbit_through(H, q, p, (float(Q0) + s, float(P0)), float(P0), [f],
                            {kappa: sp.Rational(1, 3)})  # fmt: skip
        J = ref["J"]
        # the reference is DOP853 at rtol 3e-14: 1e-10 leaves the order-20 truncation and it
        assert A.frequency(J) == pytest.approx(ref["omega"], rel=1e-10)
        assert A.average(f, J) == pytest.approx(ref["averages"][0], rel=1e-10)
        Jm, psi = A.to_mean(float(Q0) + s, float(P0))
        assert Jm == pytest.approx(J, rel=1e-10)
        assert A.to_osculating(Jm, psi) == pytest.approx((float(Q0) + s, float(P0)), abs=1e-10)


def test_the_series_average_is_the_quadrature_average():
    """averaged_expr (what the averaged model's rhs is made of) against average: both are the
    order-N theory, the quadrature also keeping the terms of f o map above grade N, so they
    differ by at most the next order's term (order N+1 minus order N) plus rounding."""
    S, _ = off_origin()
    J = sp.Symbol("J", real=True)
    f = p**2 * sp.sin(q) + q
    at = {kappa: sp.Rational(1, 3)}
    series, finer = (S.averaged(n).averaged_expr(f) for n in (10, 11))
    for Jv in (0.002, 0.01):
        v = float(series.subs({J: Jv, **at}))
        next_term = abs(float(finer.subs({J: Jv, **at})) - v)
        quad = S.averaged(10).average(f, Jv)
        assert abs(v - quad) <= next_term + 1e-13 * abs(v)


def test_full_against_averaged_through_the_generated_c_within_the_first_order_bound():
    """E' = eps p^2 / I0 with H independent of E: J and omega are constant, and
    E(t) - E_avg(t) = (eps / omega) int g~ dpsi, so |E - E_avg| <= (eps / omega) pi max|g~|
    (g~ the oscillating part of p^2 / I0 on the torus); the integration adds at most
    steps x tol x |E|."""
    S = lieavg.systems.variable_inertia(eps=1e-3)
    A = S.averaged(8)
    start = {"q": 0.3, "p": 0.0, "E": 0.0}
    J, _ = A.to_mean(0.3, 0.0)
    omega = A.frequency(J)
    t_end = 1000.37 * 2 * math.pi / omega
    ts = np.linspace(0, t_end, 2001)
    tol = 1e-11
    full = S.simulate("full", initial=start, t_end=t_end, tol=tol, t_eval=ts)
    avg = S.simulate("averaged", order=8, initial=start, t_end=t_end, tol=tol, t_eval=ts)
    assert avg.initial_state["J"] == pytest.approx(J, rel=1e-14)
    iE = full.state_names.index("E")
    E_full, E_avg = full.states[:, iE], avg.states[:, avg.state_names.index("E")]
    psi = 2 * np.pi * np.arange(512) / 512
    qq, pp = A.osculating_on_torus(J, psi)
    g = pp**2 / 1.0
    bound = 1e-3 / omega * math.pi * np.max(np.abs(g - g.mean()))
    margin = full.steps * tol * np.max(np.abs(E_full))
    diff = np.max(np.abs(E_full - E_avg))
    assert diff <= bound + margin
    assert E_full[-1] > 1e3 * bound  # the drift the averaged model predicts is the signal
    assert full.final_state["E"] == pytest.approx(avg.final_state["E"], abs=bound + margin)
    assert avg.steps < full.steps / 100


def test_casadi_functions_agree_with_the_sympy_rhs():
    S = lieavg.systems.variable_inertia()
    fns = S.casadi()
    x = [0.2, -0.1, 0.5]
    pars = [1.0, 0.5, 1.0, 1e-3]
    got = np.array(fns["rhs"](0.0, x, pars)).ravel()
    m = S.full_model()
    sub = dict(zip(m.states, x, strict=True)) | dict(zip(m.params, pars, strict=True))
    want = np.array([float(e.subs(sub)) for e in m.rhs])
    assert got == pytest.approx(want, rel=1e-14, abs=1e-300)
    avg = S.averaged(4).casadi()
    assert set(avg) >= {"rhs", "jac"}


def test_the_c_bundle_and_casadi_export(tmp_path):
    S = lieavg.systems.variable_inertia()
    files = S.export("c", tmp_path / "bundle")
    assert "lieavg_variable_inertia_full_dop853.c" in files
    files = S.export("casadi", tmp_path / "ca", model="averaged", order=4)
    assert "variable_inertia_averaged_n4_rhs.casadi" in files
    files = S.export("c", tmp_path / "avg", model="averaged", order=4)
    assert "lieavg_variable_inertia_averaged_n4_dop853.c" in files
    S2, _ = off_origin()
    S2.export("c", tmp_path / "off")  # starts at its equilibrium (2/5, -7/10)
    assert "0.4, /* q */" in (tmp_path / "off" / "main.c").read_text()


E = sp.Symbol("E", real=True)


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"hamiltonian": p**2 / 2 + (q - 1) ** 2 / 2}, "is not an equilibrium"),
        ({"hamiltonian": p**2 / 2 - q**2 / 2}, "not elliptic"),
        ({"hamiltonian": p**2 / 2 + q**4}, "not elliptic"),
        ({"hamiltonian": -(p**2) / 2 - q**2 / 2}, "negative definite"),
        ({"hamiltonian": p**2 / 2 + sp.Abs(q) ** 3}, "not analytic"),
        ({"hamiltonian": p**2 / 2 + q**2 / 2 + sp.sqrt(q) ** 5}, "not analytic"),
        (
            {"hamiltonian": p**2 / 2 + q**2 / 2, "slow": (E,), "slow_rhs": (sp.Symbol("w"),)},
            "w, which is not",
        ),
        (
            {"hamiltonian": p**2 / 2 + q**2 / 2, "slow": (q,), "slow_rhs": (0,)},
            "both fast and slow",
        ),
        (
            {"hamiltonian": p**2 / 2 + q**2 / 2, "parameters": {sp.Symbol("k"): 1.0}},
            "taken by the generated C",
        ),
        ({"hamiltonian": p**2 / 2 + q**2 / 2, "parameters": {sp.Symbol("J"): 1.0}}, "reserved"),
        ({"hamiltonian": p**2 / 2 + sp.Symbol("q") ** 2 / 2}, "with other assumptions"),
        ({"hamiltonian": p**2 / 2 + q**2 / 2, "crossings": (Crossing("up", "w", 1),)}, "events: "),
    ],
)
def test_bad_systems_are_refused_with_one_line(kw, message):
    with pytest.raises(SystemDefinitionError) as err:
        lieavg.System(fast=(q, p), **kw)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("order", [0, -1, 41, 2.0, True])
def test_an_order_out_of_range_is_refused(order):
    S = lieavg.systems.pendulum()
    with pytest.raises(SystemDefinitionError, match="order must be an integer in 1..40"):
        S.averaged(order)


def test_a_refused_export_writes_nothing(tmp_path):
    S = lieavg.systems.pendulum()
    out = tmp_path / "never"
    with pytest.raises(SystemDefinitionError, match=r"must end in \.fmu"):
        S.export("fmu", out)
    with pytest.raises(SystemDefinitionError, match="averaging order"):
        S.export("c", out, model="averaged")
    with pytest.raises(SystemDefinitionError, match="format must be one of"):
        S.export("pdf", out)
    assert not out.exists()


def test_a_bad_run_is_refused_before_compiling():
    S = lieavg.systems.variable_inertia()
    start = {"q": 0.1, "p": 0.0, "E": 0.0}
    with pytest.raises(SystemDefinitionError, match="initial names x"):
        S.simulate(initial=start | {"x": 1.0}, t_end=1.0)
    with pytest.raises(SystemDefinitionError, match="initial lacks E"):
        S.simulate(initial={"q": 0.1, "p": 0.0}, t_end=1.0)
    with pytest.raises(SystemDefinitionError, match="t_end"):
        S.simulate(initial=start, t_end=-1.0)
    with pytest.raises(SystemDefinitionError, match="not a parameter"):
        S.simulate(initial=start, t_end=1.0, parameters={"mass": 2.0})
    with pytest.raises(SystemDefinitionError, match="needs at least one declared event"):
        S.simulate(initial=start, t_end=1.0, integrator="taylor")


def test_a_declared_crossing_is_recorded_by_both_integrators():
    from lieavg.symbolic.model import Crossing

    H = p**2 / 2 + (1 - sp.cos(q))
    S = lieavg.System(fast=(q, p), hamiltonian=H, crossings=(Crossing("up", "q", 1),),
                      name="pend_events")  # fmt: skip
    w = S.averaged(12).frequency(S.averaged(12).to_mean(0.5, 0.0)[0])
    T = 2 * math.pi / w
    for integrator in ("dop853", "taylor"):
        r = S.simulate(initial={"q": 0.5, "p": 0.0}, t_end=10.5 * T, integrator=integrator,
                       tol=1e-12)  # fmt: skip
        t_up = r.records["up"][:, 0]
        assert len(t_up) == 10
        # upward crossings of q = 0 one period apart: the period to the integrator's tolerance
        assert np.diff(t_up) == pytest.approx(T, rel=1e-9)


@pytest.mark.parametrize("order", [4, 8])
def test_the_general_path_gives_the_sails_normal_form_and_area_factor(order):
    """Two routes to one result: the sail's attitude as a System (the general linear map, ring
    variables, trapezoid-free series averages) against `symbolic.averaged`, the sail's own
    route (checked against the paper and the elliptic integrals in test_averaged.py)."""
    from lieavg.symbolic import averaged, model

    J_sail = averaged.J
    A = lieavg.systems.sail_attitude().averaged(order)
    J_sys = sp.Symbol("J", real=True)
    K = A.normal_form().subs(J_sys, J_sail)
    assert sp.expand(K - averaged.normal_form(order)) == 0
    a_u, _ = model.srp_factors_g()
    A_eff = -A.averaged_expr(a_u).subs(J_sys, J_sail)
    assert sp.simplify(sp.expand(A_eff - averaged.averaged_factors(order)[0])) == 0


def test_the_sail_as_a_system_reproduces_the_sails_full_and_averaged_runs():
    """lieavg.systems.sail (no gravity gradient) through the general path against the sail's
    own models: the full run is the same equations, so bit for bit the same; the averaged run
    (fast time, DOP853 at 1e-14: global error ~1e4 tol on the averaged systems, docs/runtime.md)
    against the sail's averaged model (slow time, Taylor at 1e-12: ~steps x tol) agrees to
    the sum of the two, 1e-9."""
    from lieavg.runtime import api
    from lieavg.runtime import experiment as xp
    from lieavg.runtime.case import paper

    case = paper()
    S = lieavg.systems.sail(case)
    p, c = case.sail, case.constants()
    phi0, years = 0.3 * p.alpha, 0.004
    start = dict(zip(("phi", "Phi", "x", "y", "vx", "vy", "lam"),
                     xp.full_initial_state(p, phi0, case=case), strict=True))  # fmt: skip
    t_end = years * xp.year_fast(c)
    mine = S.simulate("full", initial=start, t_end=t_end, tol=1e-12)
    ref = api.simulate(case, "full", phi0=phi0, years=years, tol=1e-12, gravity_gradient=False,
                       integrator="dop853")  # fmt: skip
    assert mine.final_state == ref.final_state
    assert len(mine.records["sigma"]) == ref.crossings
    mean = S.simulate("averaged", order=8, initial=start, t_end=t_end, tol=1e-14)
    ref = api.simulate(case, "averaged", phi0=phi0, years=years, tol=1e-12, order=8,
                       gravity_gradient=False)  # fmt: skip
    assert mean.final_state["J"] == pytest.approx(ref.J, rel=1e-14)
    for k, v in ref.final_state.items():
        assert mean.final_state[k] == pytest.approx(v, abs=1e-9)


def test_two_independent_roots_take_the_rational_route():
    """omega0 = sqrt(71)/10 and lam = sqrt(10) 71^(3/4)/71: two numbers the ring cannot relate,
    so they become 30-digit rationals (a 1e-30 change of each coefficient); the frequency and
    an average still match the orbit quadratures to 1e-10 at order 12."""
    x, y = q - 1, p - sp.Rational(1, 2)
    H = y**2 * (1 + 0.2 * sp.sin(x)) / 2 + 0.8 * x**2 / 2 + 0.1 * x**3 + 0.3 * y * x
    S = lieavg.System(fast=(q, p), hamiltonian=H, equilibrium={q: 1, p: sp.Rational(1, 2)},
                      name="two_roots")  # fmt: skip
    A = S.averaged(12)
    assert A.rationalized and not A.substituted
    f = p**2 * sp.cos(q)
    for s in (0.05, 0.2):
        ref = orbit_through(H, q, p, (1 + s, 0.5), 0.5, [f])
        assert A.frequency(ref["J"]) == pytest.approx(ref["omega"], rel=1e-10)
        assert A.average(f, ref["J"]) == pytest.approx(ref["averages"][0], rel=1e-10)
