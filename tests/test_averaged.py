"""Averaged observables, area factors (Eq. 34 and its errors), maps, and the gravity gradient
checked against direct numerical averaging over periodic orbits of the frozen system."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from lieavg.symbolic import averaged as av
from lieavg.symbolic import model
from lieavg.symbolic.symbols import Phi, alpha, delta, eta, phi, theta

J = av.J
A45 = math.radians(45)
ETA = 0.8


def eq34_coefficient(j: int) -> sp.Expr:
    """Eq. 34 as printed: coefficient of Phibar^j."""
    return (
        (-1) ** j * 2 ** (-sp.Rational(3 * j, 2)) / sp.factorial(j) ** 2
        * ((2 + eta) * sp.sin(alpha) - eta * sp.sin(3 * alpha) * 3 ** (2 * j))
    )  # fmt: skip


def _num(expr: sp.Expr, a: float = 0.61, e: float = 0.77) -> float:
    return float(expr.subs({alpha: a, eta: e}))


def test_order1_area_factor_matches_eq34_to_first_power_and_not_beyond():
    A1, P1 = av.averaged_factors(1)
    assert P1 == 0
    for j in (0, 1):
        assert abs(_num(A1.coeff(J, j) - eq34_coefficient(j))) < 1e-14
    A2, _ = av.averaged_factors(2)
    for j in (0, 1):  # higher orders leave the low coefficients alone
        assert abs(_num(A2.coeff(J, j) - eq34_coefficient(j))) < 1e-14
    # Eq. 34 is wrong from the second power of the action on
    for a in (0.3, 0.61, 1.2):
        assert abs(_num(A2.coeff(J, 2) - eq34_coefficient(2), a)) > 1e-3


def test_area_factor_at_zero_action():
    A, _ = av.averaged_factors(3)
    a0 = A.subs(J, 0)
    ref = 2 * sp.sin(alpha) * (1 - eta + 2 * eta * sp.sin(alpha) ** 2)
    assert sp.simplify(a0 - ref) == 0
    assert sp.simplify(a0.subs(alpha, sp.pi / 2) - 2 * (1 + eta)) == 0


def test_paper_closed_form_is_the_printed_series():
    for Jv in (0.0, 0.05, 0.2):
        s = sum(float(eq34_coefficient(j).subs({alpha: A45, eta: ETA})) * Jv**j for j in range(30))
        assert abs(av.area_factor_paper(Jv, A45, ETA) - s) < 1e-14


def test_averaged_factors_signature_and_symbols():
    A, P = av.averaged_factors(3, gg=True)
    assert A.free_symbols <= {J, alpha, eta, delta, theta}
    assert P.free_symbols <= {J, alpha, eta, delta, theta}
    assert sp.Poly(A.subs({delta: 0}), J).degree() == 3
    # A_perp is odd in sin 2theta and vanishes without gravity gradient
    assert P.subs(delta, 0) == 0
    lead = sp.expand(P).coeff(delta, 1).coeff(J, 0)
    ref = sp.expand(-2 * eta * sp.sin(alpha) ** 3 + 4 * eta * sp.sin(alpha) * sp.cos(alpha) ** 2)
    assert sp.simplify(lead - ref * sp.sin(2 * theta)) == 0


def test_averaged_observable_of_any_expression():
    # <phi^2> = I/2 to first order: phi^2 = I sin^2 psi; with Phi also: <Phi^2/2 + phi^2> = I
    assert sp.simplify(av.averaged_observable(phi**2, 1) - sp.sqrt(2) * J / 2) == 0
    act = av.averaged_observable(phi**2 + Phi**2 / 2, 6)
    # the osculating Poincare action is not the mean action beyond first order
    assert act.coeff(J, 1) == sp.sqrt(2) and act.coeff(J, 3) != 0
    # a symbolic parameter stays in the coefficients
    c = sp.Symbol("c")
    e = av.averaged_observable(c * sp.cos(phi) + Phi * phi, 3)
    assert sp.simplify(e - c * av.averaged_observable(sp.cos(phi), 3)) == 0


def test_observable_in_mean_variables_at_a_point():
    f = sp.cos(3 * phi) + Phi**3 * phi
    Jv, pv = 0.05, 0.7
    expr = av.observable_in_mean_variables(f, 10)
    val = float(expr.subs({J: Jv, av.psi: pv}))
    ph, Ph = av.mean_to_osculating(Jv, pv, 10)
    ref = math.cos(3 * ph) + Ph**3 * ph
    assert abs(val - ref) < 1e-12


@pytest.mark.parametrize("generator", ["zero_average", "mean_angle"])
def test_maps_roundtrip(generator):
    for Jv, pv in ((0.01, 0.3), (0.1, 2.0), (0.2, -1.2)):
        ph, Ph = av.mean_to_osculating(Jv, pv, 14, generator=generator)
        J2, p2 = av.osculating_to_mean(ph, Ph, 14, generator=generator)
        assert abs(J2 - Jv) < 1e-9 * Jv
        assert abs(math.remainder(p2 - pv, 2 * math.pi)) < 1e-8
    # with gravity gradient
    ph, Ph = av.mean_to_osculating(0.1, 0.4, 12, 1e-2, 0.7)
    J2, p2 = av.osculating_to_mean(ph, Ph, 12, 1e-2, 0.7)
    assert abs(J2 - 0.1) < 1e-9 and abs(p2 - 0.4) < 1e-8


def test_mean_action_of_an_initial_condition_is_the_exact_action():
    for pm in (0.2, 0.5):
        Jx = av.pendulum_action(pm)
        assert abs(av.mean_action(pm, 0.0, 20) / Jx - 1) < 1e-12
        # and it differs from the osculating Poincare action (2 phi^2 + Phi^2)/(2 sqrt 2)
        assert abs(pm**2 / math.sqrt(2) / Jx - 1) > 1e-3


def test_bad_inputs():
    with pytest.raises(ValueError, match="order"):
        av.averaged_factors(-1)
    with pytest.raises(ValueError, match="order"):
        av.averaged_factors(2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="action"):
        av.mean_to_osculating(-0.1, 0.0, 3)
    with pytest.raises(ValueError, match="phi_max"):
        av.pendulum_action(2.0)


# --- gravity gradient against numerical averaging of the frozen 1-DOF system ------------------

_AU, _AP = model.srp_factors_g()
_fu = sp.lambdify(phi, _AU.subs({alpha: A45, eta: ETA}), "math")
_fp = sp.lambdify(phi, _AP.subs({alpha: A45, eta: ETA}), "math")


def _frozen_averages(Phi0: float, d: float, th: float) -> tuple[float, float, float]:
    """omega, A_eff = -<a_u>, A_perp = <a_perp> over one period of phi'' = -dK/dphi."""

    def rhs(t, y):
        return [y[1], -math.sin(2 * y[0]) - d * math.sin(2 * y[0] - 2 * th), _fu(y[0]), _fp(y[0])]

    def up(t, y):
        return y[0]

    up.direction = 1
    s = solve_ivp(
        rhs, [0, 6], [0.0, Phi0, 0.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-15, events=up
    )
    i = np.nonzero(s.t_events[0] > 1e-3)[0][0]
    T, y = s.t_events[0][i], s.y_events[0][i]
    return 2 * math.pi / T, -y[2] / T, y[3] / T


@pytest.mark.parametrize("th", [0.0, 0.4, 1.0, 2.2])
def test_gravity_gradient_against_numerical_averaging(th):
    d, N, Phi0 = 1e-3, 12, 0.4
    om_n, Ae_n, Ap_n = _frozen_averages(Phi0, d, th)
    Jm = av.mean_action(0.0, Phi0, N, d, th)
    Ae, Ap, om = av.area_factors_numeric(Jm, A45, ETA, N, d, th)
    # the delta effects being checked: omega ~ 1e-3 * cos 2theta, A_perp ~ 1e-3 * sin 2theta
    Jm0 = av.mean_action(0.0, Phi0, N)
    Ae0, Ap0, om0 = av.area_factors_numeric(Jm0, A45, ETA, N)
    assert Ap0 == 0.0
    if abs(math.sin(2 * th)) > 0.1:
        assert abs(Ap_n) > 1e-4
    assert abs(om_n - om0) > 1e-4
    # agreement far below the delta^2 = 1e-6 level
    tol = 1e-3 * d**2
    assert abs(om - om_n) < tol
    assert abs(Ae - Ae_n) < tol
    assert abs(Ap - Ap_n) < tol
    # with delta weight 7 at order 12 only the delta^1 terms survive: the error is then of
    # the order of delta^2, which shows the delta^2 terms are right
    Ae1, Ap1, om1 = av.area_factors_numeric(Jm, A45, ETA, N, d, th, delta_weight=7)
    assert abs(Ap1 - Ap_n) < 10 * d**2 and abs(om1 - om_n) < 10 * d**2


def test_transverse_force_missing_from_eq33():
    # Eq. 33 has no u_perp component; with gravity gradient
    # A_perp = delta sin 2theta g(J) + O(delta^2)
    _, P = av.averaged_factors(4, gg=True)
    lin = sp.expand(P).coeff(delta, 1)
    g = sp.simplify(lin / sp.sin(2 * theta))
    assert not g.has(theta) and g != 0
    val = float(P.subs({J: 1e-4, alpha: A45, eta: ETA, delta: 1e-3, theta: 0.5}))
    lead = (
        1e-3
        * math.sin(1.0)
        * ETA
        * (-2 * math.sin(A45) ** 3 + 4 * math.sin(A45) * math.cos(A45) ** 2)
    )
    assert abs(val / lead - 1) < 1e-2
