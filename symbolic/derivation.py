"""First-principles derivation of the sail's SRP force and torque (Eq. 1-3, geometry of §2.1).

Geometry (body frame xi, nu; see ERRATA item 2): the two panels P+ and P- meet at a hinge on
the xi axis, sunward of the panels; each panel of width w leaves the hinge backwards, P+ along
(-cos a, +sin a) and P- along (-cos a, -sin a), with front normals n+- = (sin a, +-cos a)
perpendicular to them. The bus sits on the xi axis a distance d sunward of the panels' centre of
mass, and the origin is the centre of mass of the whole craft. The centre of pressure of each
panel is its centroid. The Sun direction in the body frame is u = (cos phi, -sin phi) with
phi = varphi - lam, and u_perp = (sin phi, cos phi).

Everything here is exact SymPy in the physical symbols; no printed formula is used as a source.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from .cache_codec import cacheable
from .derived_cache import disk_cached
from .symbols import alpha, d, eta, m_b, m_s, p_SR, phi, w
from .trig import fourier_coefficients

PANELS = (+1, -1)
A_s = sp.Symbol("A_s", positive=True)  # one panel's area, w h


def _vec(a: sp.Expr, b: sp.Expr) -> sp.Matrix:
    return sp.Matrix([a, b])


def _cross_z(r: sp.Matrix, f: sp.Matrix) -> sp.Expr:
    return r[0] * f[1] - r[1] * f[0]


@dataclass(frozen=True)
class PanelTerms:
    """Per-panel quantities in the body frame, valid where the panel is lit."""

    sign: int
    normal: sp.Matrix
    centroid: sp.Matrix
    cos_incidence: sp.Expr  # n . u: lit where positive
    force: sp.Matrix  # Eq. 3, body frame
    force_u: sp.Expr  # component along u (Sun direction)
    force_perp: sp.Expr  # component along u_perp
    torque: sp.Expr  # z-torque about the centre of mass


def sun_direction() -> tuple[sp.Matrix, sp.Matrix]:
    """Unit vectors u (Earth-Sun) and u_perp in the body frame."""
    return _vec(sp.cos(phi), -sp.sin(phi)), _vec(sp.sin(phi), sp.cos(phi))


def panel_centre_of_mass_xi() -> sp.Expr:
    """xi of the panels' centre of mass, with the craft's centre of mass at the origin."""
    return -m_b * d / (m_b + m_s)


def hinge_xi() -> sp.Expr:
    return panel_centre_of_mass_xi() + w / 2 * sp.cos(alpha)


@cache
def panel(sign: int) -> PanelTerms:
    """Derive Eq. 3 force and its torque for panel P+ (sign=+1) or P- (sign=-1)."""
    if sign not in PANELS:
        raise ValueError("panel sign must be +1 or -1")
    u, u_perp = sun_direction()
    normal = _vec(sp.sin(alpha), sign * sp.cos(alpha))
    direction = _vec(-sp.cos(alpha), sign * sp.sin(alpha))  # from the hinge along the panel
    centroid = _vec(hinge_xi(), 0) + w / 2 * direction
    c = sp.expand_trig((normal.T * u)[0])
    force = -p_SR * A_s * c * (2 * eta * c * normal + (1 - eta) * u)
    force = force.applyfunc(sp.expand)
    return PanelTerms(
        sign=sign,
        normal=normal,
        centroid=centroid,
        cos_incidence=sp.simplify(c),
        force=force,
        force_u=sp.expand((force.T * u)[0]),
        force_perp=sp.expand((force.T * u_perp)[0]),
        torque=sp.expand(_cross_z(centroid, force)),
    )


def srp_factor(lit: tuple[int, ...]) -> tuple[sp.Expr, sp.Expr]:
    """Adimensional SRP factor (a_u, a_perp) = F / (p_SR A_s) summed over the lit panels."""
    a_u = sum((panel(s).force_u for s in lit), sp.S.Zero) / (p_SR * A_s)
    a_p = sum((panel(s).force_perp for s in lit), sp.S.Zero) / (p_SR * A_s)
    return sp.expand(a_u), sp.expand(a_p)


def srp_torque(lit: tuple[int, ...]) -> sp.Expr:
    return sp.expand(sum((panel(s).torque for s in lit), sp.S.Zero))


@cacheable
@dataclass(frozen=True)
class TorqueCoefficients:
    """k11, k20, k02 obtained from the derived torque, and the normalised torque per region."""

    k11: sp.Expr
    k20: sp.Expr
    k02: sp.Expr
    M1_both: sp.Expr  # both panels lit, |phi| < alpha
    M1_minus_only: sp.Expr  # only P- lit, phi in (alpha, pi - alpha); in terms of k20/k11, k02/k11
    M1_plus_only: sp.Expr  # only P+ lit, phi in (-pi + alpha, -alpha)


def torque_scale() -> sp.Expr:
    """The factor of Eq. 4: torque = A_s p_SR k11 / (2 (m_b + m_s)) * M1(phi)."""
    return A_s * p_SR / (2 * (m_b + m_s))


@disk_cached
def torque_coefficients() -> TorqueCoefficients:
    """Read k11, k20, k02 off the derived torque by harmonic analysis in phi.

    Both lit: torque / scale = -k11 sin 2phi (this defines k11). One panel lit: torque / scale =
    -k11/2 sin 2phi - k20 cos^2 phi - k02 sin^2 phi, i.e. harmonics 0 and 2 only; solving the
    cos 2phi and constant coefficients for k20 and k02.
    """
    from .symbols import k02_k11, k20_k11

    scale = torque_scale()
    both = fourier_coefficients(srp_torque((1, -1)) / scale, phi)
    if set(both) != {("s", 2)}:
        raise AssertionError(f"both-lit torque is not proportional to sin 2phi: {both}")
    k11 = sp.simplify(-both[("s", 2)])
    one = fourier_coefficients(srp_torque((-1,)) / scale, phi)
    if not set(one) <= {("c", 0), ("c", 2), ("s", 2)}:
        raise AssertionError(f"single-panel torque has unexpected harmonics: {one}")
    a0, a2 = one.get(("c", 0), sp.S.Zero), one.get(("c", 2), sp.S.Zero)
    # -k20 (1 + cos 2phi)/2 - k02 (1 - cos 2phi)/2 = a0 + a2 cos 2phi
    k20 = sp.simplify(-a0 - a2)
    k02 = sp.simplify(-a0 + a2)
    s2 = sp.simplify(one.get(("s", 2), sp.S.Zero) / k11)
    m1_minus = s2 * sp.sin(2 * phi) - k20_k11 * sp.cos(phi) ** 2 - k02_k11 * sp.sin(phi) ** 2
    # P+ alone is the mirror image: M1(phi) = -M1(-phi).
    m1_plus = -m1_minus.subs(phi, -phi)
    return TorqueCoefficients(
        k11=k11,
        k20=k20,
        k02=k02,
        M1_both=-sp.sin(2 * phi),
        M1_minus_only=m1_minus,
        M1_plus_only=sp.expand(m1_plus),
    )


def inertia_D() -> sp.Expr:
    """D(alpha, d) of Eq. 2, as printed: it is what reproduces the paper's tables (ERRATA 8)."""
    return (
        sp.Rational(1, 6) * m_s * w**2 * sp.cos(alpha) ** 2
        + d**2 * m_b**2 * (m_b + 2 * m_s) / (m_b + m_s) ** 2
    )
