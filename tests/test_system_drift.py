"""The mean action's drift in a System whose slow rates depend on the fast state.

J is an adiabatic invariant when the slow states move on their own; when their rates depend on
(q, p) and H depends on them, the correlation of dJ/dz with dz/dt makes J drift at the slow
rate, and the averaged model carries dJ/dt = <(dJ/dz at fixed q, p) dz/dt> (`action_rate_expr`):

- the harmonic oscillator with a slow stiffness heated by q^2, in closed form;
- a slow state that moves on its own: no drift, exactly;
- the pendulum with a slow gravity heated by p^2: the series against a quadrature over the
  torus of dJ/dz by central differences of `to_mean`;
- full against averaged through the generated C over 1000 fast periods, within the
  first-order bound, while J itself moves by four orders of magnitude more.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from bounds import U

import lieavg

q, p, z = sp.symbols("q p z", real=True)
eps = sp.Symbol("eps", positive=True)
J = sp.Symbol("J", real=True)


def heated_pendulum(eps_value: float = 1e-3):
    """H = p^2 / 2 + z (1 - cos q), z' = eps p^2: the gravity grows with the kinetic energy."""
    return lieavg.System(fast=(q, p), hamiltonian=p**2 / 2 + z * (1 - sp.cos(q)), slow=(z,),
                         slow_rhs=(eps * p**2,), parameters={eps: eps_value},
                         name="heated_pendulum")  # fmt: skip


@pytest.mark.parametrize("order", [1, 4])
def test_the_harmonic_oscillators_drift_in_closed_form(order):
    """H = p^2/2 + z q^2/2, z' = eps q^2: on the torus q = a sin psi, J = sqrt(z) a^2 / 2,
    dJ/dz at fixed (q, p) = (q^2 - p^2 / z) / (4 sqrt z), so <J'> = eps <(q^2 - p^2/z) q^2> /
    (4 sqrt z) = eps a^4 / (16 sqrt z) = eps J^2 / (4 z^(3/2)); <z'> = eps J / sqrt z."""
    H = p**2 / 2 + z * q**2 / 2
    S = lieavg.System(fast=(q, p), hamiltonian=H, slow=(z,), slow_rhs=(eps * q**2,),
                      parameters={eps: 1e-3}, name="stiffening")  # fmt: skip
    A = S.averaged(order)
    assert sp.simplify(A.action_rate_expr - eps * J**2 / (4 * z ** sp.Rational(3, 2))) == 0
    assert sp.simplify(A.averaged_expr(eps * q**2) - eps * J / sp.sqrt(z)) == 0
    assert A.model.rhs[1] == A.action_rate_expr


def test_a_slow_state_that_moves_on_its_own_leaves_j_invariant():
    """z' = eps z: <J'> = eps z <dJ/dz> = 0 by the adiabatic theorem, which the averaged model
    takes as given; checked here by quadrature of dJ/dz (central differences of to_mean)
    over the torus, against the size of dJ/dz itself."""
    S = lieavg.System(fast=(q, p), hamiltonian=p**2 / 2 + z * (1 - sp.cos(q)), slow=(z,),
                      slow_rhs=(eps * z,), parameters={eps: 1e-3}, name="drifting")  # fmt: skip
    A, finer = S.averaged(8), S.averaged(9)
    assert A.action_rate_expr == 0 and A.model.rhs[1] == 0
    for J_value, z_value in ((0.1, 1.0), (0.05, 2.0)):
        mean, _, fd_bound = _mean_dj_dz(A, J_value, z_value, lambda p: 1.0)
        next_order = abs(mean - _mean_dj_dz(finer, J_value, z_value, lambda p: 1.0)[0])
        assert abs(mean) <= fd_bound + next_order


# a J of to_mean is a sum of the I-map's terms: its rounding, at most this many ulps of J
MAP_ROUNDING_ULPS = 100


def _mean_dj_dz(A, J_value: float, z_value: float, weight, h: float = 1e-5):
    """(<g>, max |g - <g>|, a bound on the error of <g>) on the torus of (J, z), g = (dJ/dz at
    fixed q, p) weight(p), dJ/dz by central differences of `to_mean`. The bound: the
    difference's truncation, |<g>_h - <g>_2h| (the 2h one errs four times more, so this is
    three times the h one's), plus its rounding, MAP_ROUNDING_ULPS u |J| / h times max|weight|."""
    psi = 2 * np.pi * np.arange(256) / 256
    qq, pp = A.osculating_on_torus(J_value, psi, A.system.resolve({"z": z_value}))

    def mean_g(step):
        dJ = np.array([(A.to_mean(a, b, z=z_value + step)[0]
                        - A.to_mean(a, b, z=z_value - step)[0]) / (2 * step)
                       for a, b in zip(qq, pp, strict=True)])  # fmt: skip
        return dJ * weight(pp)

    g, g2 = mean_g(h), mean_g(2 * h)
    w = float(np.max(np.abs(weight(pp))))
    bound = abs(g.mean() - g2.mean()) + MAP_ROUNDING_ULPS * U * J_value / h * w
    return float(g.mean()), float(np.max(np.abs(g - g.mean()))), bound


def _drift_by_quadrature(A, J_value: float, z_value: float, eps_value: float):
    """(<g>, max |g - <g>|) of g = (dJ/dz at fixed q, p) eps p^2 (`_mean_dj_dz`)."""
    mean, g_max, _ = _mean_dj_dz(A, J_value, z_value, lambda p: eps_value * p**2)
    return mean, g_max


def test_the_drift_series_is_the_quadrature_of_dj_dz_times_the_rate():
    """The series <J'> against the quadrature, within the quadrature's bound plus the series'
    next-order term (order 9 minus order 8)."""
    S = heated_pendulum()
    rate, finer = (sp.lambdify((J, z), S.averaged(n).action_rate_expr.subs(eps, 1e-3))
                   for n in (8, 9))  # fmt: skip
    for J_value, z_value in ((0.12, 1.0), (0.1, 1.8)):
        mean, _, bound = _mean_dj_dz(S.averaged(8), J_value, z_value, lambda p: 1e-3 * p**2)
        next_order = abs(finer(J_value, z_value) - rate(J_value, z_value))
        assert abs(rate(J_value, z_value) - mean) <= bound + next_order


def test_full_against_averaged_j_and_z_over_1000_periods_within_the_first_order_bound():
    """J_mean(t) (the full state mapped by `to_mean`) against the averaged J(t): their
    difference is (eps / omega) times the integral of g~ over the fast angle, at most
    pi (eps / omega) max |g~| (max over the run's start and end tori), plus the integration's
    steps x tol x |J|. J itself moves by -14 %, and z by +84 %."""
    eps_value = 1e-3
    S = heated_pendulum(eps_value)
    A = S.averaged(8)
    start = {"q": 0.5, "p": 0.0, "z": 1.0}
    J0, _ = A.to_mean(0.5, 0.0, z=1.0)
    t_end = 1000 * 2 * math.pi / A.frequency(J0, z=1.0)
    ts = np.linspace(0, t_end, 201)
    tol = 1e-11
    full = S.simulate("full", initial=start, t_end=t_end, tol=tol, t_eval=ts)
    avg = S.simulate("averaged", order=8, initial=start, t_end=t_end, tol=tol, t_eval=ts)
    J_full = np.array([A.to_mean(a, b, z=c)[0] for a, b, c in full.states])
    J_avg, z_avg = avg.states[:, 1], avg.states[:, 0]
    bound = 0.0
    for J_value, z_value in ((J0, 1.0), (J_avg[-1], z_avg[-1])):
        _, g_max = _drift_by_quadrature(A, J_value, z_value, eps_value)
        bound = max(bound, math.pi * g_max / A.frequency(J_value, z=z_value))
    margin = full.steps * tol * J0
    err = float(np.max(np.abs(J_full - J_avg)))
    assert err <= bound + margin
    assert abs(J_full[-1] - J0) > 1e3 * err  # the drift the averaged model carries
    # z: its own oscillation, pi (eps / omega) max |p^2 - <p^2>|, plus the J error carried
    # into <z'> = eps <p^2>(J, z) over the run
    dmean = sp.lambdify((J, z), sp.diff(A.averaged_expr(p**2), J))
    z_bound = 0.0
    for J_value, z_value in ((J0, 1.0), (J_avg[-1], z_avg[-1])):
        psi = 2 * np.pi * np.arange(256) / 256
        _, pp = A.osculating_on_torus(J_value, psi, S.resolve({"z": z_value}))
        osc = math.pi * eps_value * np.max(np.abs(pp**2 - np.mean(pp**2)))
        carried = eps_value * t_end * abs(dmean(J_value, z_value)) * (bound + margin)
        z_bound = max(z_bound, osc / A.frequency(J_value, z=z_value) + carried)
    z_err = np.max(np.abs(full.states[:, 2] - z_avg))
    assert z_err <= z_bound + full.steps * tol * full.final_state["z"]
