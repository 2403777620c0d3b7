"""Averaged observables, area factors (Eq. 34 and its errors), maps, and the gravity gradient
checked against direct numerical averaging over periodic orbits of the frozen system."""

from __future__ import annotations

import functools
import math

import mpmath as mp
import numpy as np
import pytest
import sympy as sp
from bounds import U, agree, gamma, rounding_K
from scipy.integrate import solve_ivp
from scipy.special import j0, j1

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
        assert sp.simplify(A1.coeff(J, j) - eq34_coefficient(j)) == 0
    A2, _ = av.averaged_factors(2)
    for j in (0, 1):  # higher orders leave the low coefficients alone
        assert sp.simplify(A2.coeff(J, j) - eq34_coefficient(j)) == 0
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
    # reference: the printed series summed in 40-digit arithmetic at the same doubles (alpha,
    # eta, J as the closed form sees them); 40 terms leave a remainder below 1e-40
    exact = {alpha: sp.Rational(A45), eta: sp.Rational(ETA)}
    coeffs = [mp.mpf(str(sp.N(eq34_coefficient(j).subs(exact), 45))) for j in range(40)]
    with mp.workdps(40):
        for Jv in (0.0, 0.05, 0.2):
            ref = float(sum(c * mp.mpf(Jv) ** j for j, c in enumerate(coeffs)))
            # first-order rounding of (2+eta) sin(a) j0(A) - eta sin(3a) j0(3A), A = 2^(1/4)
            # sqrt(J): each product of three factors 2 + 3 roundings (sin, j0 within 4 ulp,
            # the sum 2 + eta), A's 3 and 3a's 1 through the derivatives, the difference 1
            A = 2**0.25 * math.sqrt(Jv)
            c1, c3 = (2 + ETA) * math.sin(A45), ETA * math.sin(3 * A45)
            t1, t3 = c1 * j0(A), c3 * j0(3 * A)
            k = 9 * (abs(t1) + abs(t3)) + abs(t1 - t3)
            k += 3 * A * (abs(c1 * j1(A)) + 3 * abs(c3 * j1(3 * A)))  # j0' = -j1
            k += 3 * A45 * 3 * ETA * abs(math.cos(3 * A45) * j0(3 * A))
            agree(av.area_factor_paper(Jv, A45, ETA) - ref, 2 * U * k, bound=U * k,
                  why="first-order rounding of the closed form (sin, j0 within 4 ulp)",
                  label=f"J={Jv}")  # fmt: skip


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
    # both are f at the order-10 maps, truncated differently: the truncation estimate is the
    # change to order 12; the rounding, each side's first-order bound evaluated as written
    # (the numeric map as the symbolic maps composed into f)
    val12 = float(av.observable_in_mean_variables(f, 12).subs({J: Jv, av.psi: pv}))
    ph12, Ph12 = av.mean_to_osculating(Jv, pv, 12)
    trunc = abs(val12 - val) + abs(math.cos(3 * ph12) + Ph12**3 * ph12 - ref)
    at = {J: Jv, av.psi: pv}
    maps = {s: av.observable_in_mean_variables(s, 10) for s in (phi, Phi)}
    k = rounding_K(expr, at)[1] + rounding_K(f.subs(maps, simultaneous=True), at)[1]
    agree(val - ref, 4 * (trunc + U * k), bound=trunc + U * k,
          why="truncation (order 10 to 12) + first-order rounding of both sides")  # fmt: skip


def _roundtrip_error(Jv, pv, order, *gg, generator="zero_average"):
    """(relative action error, angle error) of mean -> osculating -> mean at one order."""
    ph, Ph = av.mean_to_osculating(Jv, pv, order, *gg, generator=generator)
    J2, p2 = av.osculating_to_mean(ph, Ph, order, *gg, generator=generator)
    return abs(J2 / Jv - 1), abs(math.remainder(p2 - pv, 2 * math.pi))


def _check_roundtrip(Jv, pv, order, *gg, generator="zero_average"):
    # the truncation error falls with the order (J < 1/4, a convergent series): the error two
    # orders lower bounds it; rounding: both maps' series, ~2 order roundings per term on a
    # magnitude sum ~ the value's, summed twice
    err = _roundtrip_error(Jv, pv, order, *gg, generator=generator)
    lower = _roundtrip_error(Jv, pv, order - 2, *gg, generator=generator)
    floor = 2 * gamma(4 * order)
    for name, e, e_lower, scale in (("J", err[0], lower[0], 1.0), ("psi", err[1], lower[1], pv)):
        bound = e_lower + floor * max(1.0, abs(scale))
        agree(e, 10 * bound, bound=bound, label=f"{name} J={Jv} order {order}",
              why="roundtrip two orders lower (truncation) + rounding of the two maps")  # fmt: skip


@pytest.mark.parametrize("generator", ["zero_average", "mean_angle"])
def test_maps_roundtrip(generator):
    for Jv, pv in ((0.01, 0.3), (0.1, 2.0), (0.2, -1.2)):
        _check_roundtrip(Jv, pv, 14, generator=generator)
    # with gravity gradient
    _check_roundtrip(0.1, 0.4, 12, 1e-2, 0.7, generator=generator)


# pendulum_action's relative rounding: its series (m <= 1/2: at most 60 positive terms, each
# from the last by 5 roundings) or its arithmetic-geometric mean (m > 1/2: E and K to ~10 u,
# E - (1 - m) K cancelling at most a factor 8)
PENDULUM_ACTION_BOUND = gamma(360)
PENDULUM_ACTION_WHY = "series: 60 terms x 5-rounding recurrence; AGM: 10 u, cancellation <= 8"


@pytest.mark.parametrize("m", [1e-12, 0.1, 0.49, 0.5, 0.51, 0.9, 1 - 1e-9])
def test_pendulum_action_is_the_closed_form(m):
    pm = math.asin(math.sqrt(m))
    with mp.workdps(40):
        mm = mp.sin(mp.mpf(pm)) ** 2  # the m of the double pm
        Jref = float(2 * mp.sqrt(2) / mp.pi * (mp.ellipe(mm) - (1 - mm) * mp.ellipk(mm)))
    agree(av.pendulum_action(pm) / Jref - 1, 2 * PENDULUM_ACTION_BOUND,
          bound=PENDULUM_ACTION_BOUND, label=f"m={m}", why=PENDULUM_ACTION_WHY)  # fmt: skip


def test_mean_action_of_an_initial_condition_is_the_exact_action():
    for pm in (0.2, 0.5):
        Jx = av.pendulum_action(pm)
        with mp.workdps(30):  # the exact action in closed form: (2 sqrt2/pi)(E(m) - (1-m)K(m))
            m = mp.sin(mp.mpf(pm)) ** 2
            Jref = float(2 * mp.sqrt(2) / mp.pi * (mp.ellipe(m) - (1 - m) * mp.ellipk(m)))
        agree(Jx / Jref - 1, 2 * PENDULUM_ACTION_BOUND, bound=PENDULUM_ACTION_BOUND,
              label=f"pendulum action phi_max={pm}", why=PENDULUM_ACTION_WHY)  # fmt: skip
        # truncation: the change from order 18; rounding: the map's series, 2N roundings per
        # term on magnitudes summing to ~J, twice
        ma, ma18 = av.mean_action(pm, 0.0, 20), av.mean_action(pm, 0.0, 18)
        bound = abs(ma / ma18 - 1) + 2 * gamma(40)
        agree(ma / Jref - 1, 10 * bound, bound=bound, label=f"phi_max={pm}",
              why="truncation (order 18 to 20) + rounding of the map")  # fmt: skip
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


@functools.cache
def _factor_functions():
    """a_u(phi), a_perp(phi) at alpha = 45 deg as floats: built when first asked, not at
    collection (each test worker collects every module)."""
    return tuple(sp.lambdify(phi, f.subs({alpha: A45, eta: ETA}), "math")
                 for f in model.srp_factors_g())  # fmt: skip


def _frozen_averages(Phi0: float, d: float, th: float, rtol: float = 1e-13) -> np.ndarray:
    """omega, A_eff = -<a_u>, A_perp = <a_perp> over one period of phi'' = -dK/dphi."""

    fu, fp = _factor_functions()

    def rhs(t, y):
        return [y[1], -math.sin(2 * y[0]) - d * math.sin(2 * y[0] - 2 * th), fu(y[0]), fp(y[0])]

    def up(t, y):
        return y[0]

    up.direction = 1
    s = solve_ivp(
        rhs, [0, 6], [0.0, Phi0, 0.0, 0.0], method="DOP853", rtol=rtol, atol=rtol / 100, events=up
    )
    i = np.nonzero(s.t_events[0] > 1e-3)[0][0]
    T, y = s.t_events[0][i], s.y_events[0][i]
    return np.array([2 * math.pi / T, -y[2] / T, y[3] / T])


@pytest.mark.parametrize("th", [0.0, 0.4, 1.0, 2.2])
def test_gravity_gradient_against_numerical_averaging(th):
    d, N, Phi0 = 1e-3, 12, 0.4
    ref = _frozen_averages(Phi0, d, th)
    om_n, Ae_n, Ap_n = ref
    Jm = av.mean_action(0.0, Phi0, N, d, th)
    Ae, Ap, om = av.area_factors_numeric(Jm, A45, ETA, N, d, th)
    # the delta effects being checked: omega ~ 1e-3 * cos 2theta, A_perp ~ 1e-3 * sin 2theta
    Jm0 = av.mean_action(0.0, Phi0, N)
    Ae0, Ap0, om0 = av.area_factors_numeric(Jm0, A45, ETA, N)
    assert Ap0 == 0.0
    if abs(math.sin(2 * th)) > 0.1:
        assert abs(Ap_n) > 1e-4
    assert abs(om_n - om0) > 1e-4
    # agreement far below the delta^2 = 1e-6 level. Bound: the reference's error (its change
    # from a run at rtol 1e-11, an overestimate for an 8th-order method), the series' truncation
    # (its change from order 10), a rounding floor of a few ulp of the averages
    coarse = _frozen_averages(Phi0, d, th, rtol=1e-11)
    Jl = av.mean_action(0.0, Phi0, N - 2, d, th)
    Ael, Apl, oml = av.area_factors_numeric(Jl, A45, ETA, N - 2, d, th)
    series = np.array([om, Ae, Ap])
    bound = np.abs(coarse - ref) + np.abs(series - [oml, Ael, Apl]) + 8 * U * np.abs(ref)
    for name, i in (("omega", 0), ("A_eff", 1), ("A_perp", 2)):
        agree(series[i] - ref[i], 10 * bound[i], bound=bound[i], label=name,
              why="reference rtol 1e-13 vs 1e-11 + series order 10 vs 12 + rounding")  # fmt: skip
    # with delta weight 7 at order 12 only the delta^1 terms survive: the error is then of
    # the order of delta^2, which shows the delta^2 terms are right
    Ae1, Ap1, om1 = av.area_factors_numeric(Jm, A45, ETA, N, d, th, delta_weight=7)
    for name, e in (("A_perp", Ap1 - Ap_n), ("omega", om1 - om_n)):
        agree(e, 10 * d**2, bound=None, label=f"{name} without delta^2",
              why="the dropped delta^2 terms: O(delta^2) with O(1) coefficients")  # fmt: skip


def test_transverse_force_missing_from_eq33():
    # Eq. 33 has no u_perp component; with gravity gradient
    # A_perp = delta sin 2theta g(J) + O(delta^2)
    _, P = av.averaged_factors(4, gg=True)
    lin = sp.expand(P).coeff(delta, 1)
    g = sp.simplify(lin / sp.sin(2 * theta))
    assert not g.has(theta) and g != 0
    at = {J: 1e-4, alpha: A45, eta: ETA, delta: 1e-3, theta: 0.5}
    val = float(P.subs(at))
    lead = (
        1e-3
        * math.sin(1.0)
        * ETA
        * (-2 * math.sin(A45) ** 3 + 4 * math.sin(A45) * math.cos(A45) ** 2)
    )
    # the hand-written lead against the series: they differ by the series' other powers
    # J^a delta^b, bounded by the sum of their magnitudes
    poly = sp.Poly(sp.expand(P), J, delta)
    rest = sum(
        abs(float(c.subs(at))) * at[J] ** a * at[delta] ** b
        for (a, b), c in poly.terms()
        if (a, b) != (0, 1)
    )
    bound = rest / abs(lead) + 8 * U
    agree(val / lead - 1, 2 * bound, bound=bound,
          why="sum of the magnitudes of the series' terms beyond the lead")  # fmt: skip
