"""The first-principles derivation against the paper's printed formulas (ERRATA 1-3, 8)."""

import pytest
import sympy as sp

from lieavg.symbolic import model
from lieavg.symbolic.derivation import inertia_D, panel, srp_factor, torque_coefficients
from lieavg.symbolic.scaling import d_min
from lieavg.symbolic.symbols import alpha, d, eta, k02_k11, k20_k11, lam, m_b, m_s, phi, varphi, w
from lieavg.symbolic.trig import is_zero

sa, ca = sp.sin(alpha), sp.cos(alpha)

# Eq. 6 as printed.
K11 = sa * (
    2 * d * m_b * (2 * eta * sp.cos(2 * alpha) + eta + 1)
    + w * (m_b + m_s) * (ca - eta * sp.cos(3 * alpha))
)
K20 = sa**2 * (4 * d * eta * m_b * ca + w * (m_b + m_s) * (1 - eta * sp.cos(2 * alpha)))
K02 = ca * (2 * d * m_b * (eta * sp.cos(2 * alpha) + 1)
            + eta * w * (m_b + m_s) * sa * sp.sin(2 * alpha))  # fmt: skip


@pytest.fixture(scope="module")
def tc():
    return torque_coefficients()


def test_k11_k20_k02_equal_eq6_symbolically(tc):
    assert is_zero(tc.k11 - K11)
    assert is_zero(tc.k20 - K20)
    assert is_zero(tc.k02 - K02)
    # and the test can fail: a swapped pair is not equal
    assert not is_zero(tc.k20 - K02)


def test_both_lit_torque_is_minus_sin_2phi_for_every_d(tc):
    assert tc.M1_both == -sp.sin(2 * phi)


def _ratios(expr):
    return expr.subs({k20_k11: K20 / K11, k02_k11: K02 / K11})


def test_M1_continuous_at_alpha_and_pi_minus_alpha(tc):
    # derived single-panel M1 (ERRATA item 2 sign) meets the both-lit one at phi = alpha
    jump_alpha = _ratios(tc.M1_minus_only.subs(phi, alpha)) - tc.M1_both.subs(phi, alpha)
    assert is_zero(sp.together(jump_alpha * K11))
    # and the unlit region (M1 = 0) at phi = pi - alpha
    jump_pi = _ratios(tc.M1_minus_only.subs(phi, sp.pi - alpha))
    assert is_zero(sp.together(jump_pi * K11))
    # the mirror region
    jump_neg = _ratios(tc.M1_plus_only.subs(phi, -alpha)) - tc.M1_both.subs(phi, -alpha)
    assert is_zero(sp.together(jump_neg * K11))


def test_printed_sign_of_eq5b_is_discontinuous(tc):
    """Eq. 5b as printed: M0^- = -1/2 sin 2psi + k20/k11 cos^2 psi + k02/k11 sin^2 psi."""
    printed = -sp.sin(2 * phi) / 2 + k20_k11 * sp.cos(phi) ** 2 + k02_k11 * sp.sin(phi) ** 2
    jump = _ratios(printed.subs(phi, alpha)) - tc.M1_both.subs(phi, alpha)
    value = jump.subs({alpha: sp.pi / 4, eta: sp.Rational(4, 5), d: 0, w: 1, m_b: 100, m_s: 3})
    assert abs(float(value)) > 0.1


def test_srp_factor_in_G_equals_errata_item_1_not_eq29():
    a_u, a_perp = model.srp_factors_g()
    errata_u = -((2 + eta) * sa * sp.cos(phi) - eta * sp.sin(3 * alpha) * sp.cos(3 * phi))
    errata_perp = eta * (sp.sin(3 * alpha) * sp.sin(3 * phi) - sa * sp.sin(phi))
    assert is_zero(a_u - errata_u)
    assert is_zero(a_perp - errata_perp)
    # printed Eq. 29, in inertial components (hat phi = phi, lambda = lam)
    ax, ay = model.srp_acceleration_xy(a_u, a_perp)
    eq29_x = (
        -(2 + eta) * sa * sp.cos(lam) * sp.cos(phi)
        - eta * sa * sp.sin(lam) * sp.sin(phi)
        + eta * sp.sin(3 * alpha) * sp.cos(lam - 3 * phi)
    )
    eq29_y = -sa * ((1 + eta) * sp.sin(lam - phi) * sp.sin(lam + phi)
                    - eta * (1 + 2 * sp.cos(2 * alpha)) * sp.sin(lam - 3 * phi))  # fmt: skip
    point = {alpha: 0.7, eta: 0.8, phi: 0.3, lam: 1.1}
    assert abs(float((ax - eq29_x).subs(point))) > 1e-2
    assert abs(float((ay - eq29_y).subs(point))) > 1e-2
    # the "compact form" before Eq. 33 (u part) is right
    compact = -((2 + eta) * sa * sp.cos(phi) - eta * sp.sin(3 * alpha) * sp.cos(3 * phi))
    assert is_zero(a_u - compact)


@pytest.mark.parametrize("sign", [1, -1])
def test_eq9_per_panel_agrees_with_eq3(sign):
    """Eq. 9: a^+- = sin(a -+ (varphi - lam)) (...), in inertial components."""
    a_u, a_perp = srp_factor((sign,))
    ax, ay = model.srp_acceleration_xy(a_u, a_perp)
    s = sign
    eq9_x = sp.sin(alpha + s * lam - s * varphi) * (
        eta * sp.cos(2 * alpha + s * lam - s * 2 * varphi) - sp.cos(lam)
    )
    eq9_y = sp.sin(alpha + s * lam - s * varphi) * (
        -s * eta * sp.sin(2 * alpha + s * lam - s * 2 * varphi) - sp.sin(lam)
    )
    sub = {varphi: phi + lam}
    assert is_zero(ax - eq9_x.subs(sub))
    assert is_zero(ay - eq9_y.subs(sub))
    # the other panel's formula does not fit (so the check can fail)
    assert not is_zero(ax - eq9_x.subs(sub).subs(lam, lam + 1))


def test_eq8_swaps_the_panels():
    """Eq. 8 attaches a^+ to X_[-alpha, pi-alpha], where only P- is lit alone (ERRATA 3)."""
    s_plus, s_minus = model.switching_functions()
    # at phi in (alpha, pi - alpha): P+ unlit (n+.u < 0), P- lit
    pt = {alpha: sp.pi / 4, phi: sp.pi / 2}
    assert s_plus.subs(pt) < 0 < s_minus.subs(pt)


def test_lit_conditions_match_section_2_2_2():
    # P+ lit on (-pi + alpha, alpha), P- on (-alpha, pi - alpha)
    s_plus, s_minus = model.switching_functions()
    assert is_zero(s_plus - sp.sin(alpha - phi))
    assert is_zero(s_minus - sp.sin(alpha + phi))
    assert panel(1).normal.T.tolist() == [[sa, ca]]


def test_d_min_equals_eq31_and_stability_is_k11_positive(tc):
    K = (eta * sp.cos(3 * alpha) - ca) / (2 * eta * sp.cos(2 * alpha) + eta + 1)
    assert is_zero(sp.together(d_min() - w * (m_b + m_s) / (2 * m_b) * K))
    # k11 is increasing in d, so k11 > 0 exactly when d > d_min
    slope = sp.diff(tc.k11, d)
    for a in (0.2, 0.7, 1.3):
        for e in (0.1, 0.8, 0.99):
            assert float(slope.subs({alpha: a, eta: e, m_b: 100})) > 0


def test_D_is_eq2():
    expected = (
        sp.Rational(1, 6) * m_s * w**2 * ca**2 + d**2 * m_b**2 * (m_b + 2 * m_s) / (m_b + m_s) ** 2
    )
    assert sp.simplify(inertia_D() - expected) == 0
