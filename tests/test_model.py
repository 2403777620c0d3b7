"""Model objects: K_eps vs the equations of motion, and the lambdified model vs a direct
numpy evaluation of Eq. 3 summed over the lit panels, in physical units."""

import math

import numpy as np
import pytest
import sympy as sp
from bounds import agree, gamma, rounding_depth, scaled_error

from lieavg.symbolic import model
from lieavg.symbolic.codegen_common import rounding_scale
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants, symbolic_constants
from lieavg.symbolic.symbols import Phi, alpha, delta, k02_k11, k20_k11, phi, theta
from lieavg.symbolic.trig import is_zero


def test_state_and_parameter_order():
    g, pw = model.full_g(), model.full_piecewise()
    assert g.state_names == ("phi", "Phi", "x", "y", "vx", "vy", "lam")
    assert g.param_names == ("alpha", "eta", "eps", "c2", "c3", "c4", "nsun")
    assert pw.param_names == g.param_names + ("k20_k11", "k02_k11")
    assert [r.name for r in pw.regions] == ["both", "plus_only", "minus_only", "none"]


def test_fast_hamiltonian_g_reproduces_attitude_equations():
    g = model.full_g()
    dphi, dPhi = model.fast_subsystem_rhs(model.fast_hamiltonian_g())
    assert sp.simplify(dphi - g.rhs[0]) == 0
    assert is_zero(sp.expand_trig(dPhi - g.rhs[1]))


def test_gravity_gradient_term_sign_errata_4():
    K = model.fast_hamiltonian_g()
    assert sp.simplify(K.coeff(delta) + sp.cos(2 * theta - 2 * phi) / 2) == 0


@pytest.mark.parametrize("region", ["both", "plus_only", "minus_only", "none"])
def test_piecewise_hamiltonian_reproduces_each_region(region):
    pw = model.full_piecewise()
    reg = pw.region(region)
    K = model.fast_hamiltonian_piecewise()
    # pick a phi inside the region for a 45 deg sail and compare dK/dphi there
    pts = {"both": 0.3, "plus_only": -1.5, "minus_only": 1.5, "none": 3.0}
    point = {alpha: sp.pi / 4, phi: pts[region], Phi: 0.2, delta: 0, k20_k11: 0.55,
             k02_k11: 0.44}  # fmt: skip
    lhs = float((-sp.diff(K, phi)).subs(point))
    rhs = float(reg.M1.subs(point))
    # two SymPy formulas evaluated in 53-bit Floats: a few roundings of O(1) terms each
    agree(
        abs(lhs - rhs) / max(1.0, abs(rhs)),
        1e-14,
        bound=None,
        label="-dK/dphi vs M1",
        why="a few roundings of O(1) terms",
    )


def test_piecewise_potential_is_C1_at_switching_manifolds():
    V = model.attitude_potential_piecewise()
    c = constants(SailParameters.from_degrees(40, d=0.3))
    vals = {alpha: math.radians(40), k20_k11: c.k20 / c.k11, k02_k11: c.k02 / c.k11}
    Vn, dVn = V.subs(vals), sp.diff(V, phi).subs(vals)
    f, df = sp.lambdify(phi, Vn), sp.lambdify(phi, dVn)
    q, sg = sp.symbols("q sg", real=True)  # |phi|, sign(phi): rounding_scale has no rule

    def scale_of(e):
        s = sp.lambdify((phi, q, sg), rounding_scale(e.subs({sp.Abs(phi): q, sp.sign(phi): sg})))
        return lambda v: s(v, abs(v), math.copysign(1.0, v))

    sf, sdf = scale_of(Vn), scale_of(dVn)
    gf, gdf = 2 * gamma(rounding_depth(Vn)), 2 * gamma(rounding_depth(dVn))
    a = math.radians(40)
    h = 1e-9
    for edge in (a, math.pi - a, -a, -math.pi + a):
        # |V''| near the edge, each side's (twice its one-sided difference quotient)
        m2 = 2 * max(abs(df(edge - 3 * h) - df(edge - h)), abs(df(edge + 3 * h) - df(edge + h)))
        m2 /= 2 * h
        # C1: |V(e-h) - V(e+h)| <= 2h max|V'| <= 2h (max |V'(e +- h)| + h M2); V' jumps by at
        # most 2h M2 (V'' bounded on each side); + each value's rounding (2 gamma_d s)
        m1 = max(abs(df(edge - h)), abs(df(edge + h)))
        b = 2 * h * (m1 + h * m2) + gf * max(sf(edge - h), sf(edge + h))
        agree(
            f(edge - h) - f(edge + h),
            10 * b,
            bound=b,
            label="V jump at a switch",
            why="2h max|V'| (Taylor) + rounding",
        )
        b = 2 * h * m2 + gdf * max(sdf(edge - h), sdf(edge + h))
        agree(
            df(edge - h) - df(edge + h),
            10 * b,
            bound=b,
            label="V' jump at a switch",
            why="2h max|V''| (Taylor) + rounding",
        )


# ----------------------------------------------------------------------------------------------
# Direct numpy evaluation in physical units: Eq. 1, Eq. 3 over the lit panels, Eq. 4, Eq. 7.


def _rot(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


# Most roundings on one chain of `direct_rhs` past the constants: rotation 4, normal 3, cos of
# incidence 2, force 7, torque 2, gravity gradient and the scalings 2 (a count of its code)
DIRECT_DEPTH = 20


def direct_rhs(state, p: SailParameters, with_scale: bool = False):
    """Fast-time rhs computed from forces and torques, not from the model's expressions.

    ``with_scale``: also the first-order rounding scale of each component (the magnitudes of
    the terms it sums: the panels' torques and forces, the gravity terms)."""
    phi_, Phi_, x, y, vx, vy, lam = state
    c = constants(p)
    a, eta, w = p.alpha, p.eta, p.w
    varphi = phi_ + lam
    u = np.array([np.cos(lam), np.sin(lam)])
    R = _rot(varphi)
    mass = p.m_b + p.m_s
    xi_panels = -p.m_b * p.d / mass
    hinge = xi_panels + w / 2 * np.cos(a)
    force, torque = np.zeros(2), 0.0
    force_mag, torque_mag = 0.0, 0.0
    for s in (1, -1):
        n = R @ np.array([np.sin(a), s * np.cos(a)])
        centroid = R @ (np.array([hinge, 0.0]) + w / 2 * np.array([-np.cos(a), s * np.sin(a)]))
        cinc = n @ u
        if cinc > 0:
            f = -p.p_SR * p.A_s * cinc * (2 * eta * cinc * n + (1 - eta) * u)
            force += f
            torque += centroid[0] * f[1] - centroid[1] * f[0]
            fm = p.p_SR * p.A_s * cinc * (2 * eta * cinc + (1 - eta))
            force_mag += fm
            torque_mag += (abs(centroid[0]) + abs(centroid[1])) * fm
    L, T, mu = p.L, c.T_s, p.mu
    rvec = L * np.array([x, y])
    r = np.hypot(*rvec)
    torque_gg = 3 * mu / r**3 * c.D * np.sin(2 * (math.atan2(y, x) - varphi))
    eps = c.eps
    Phi_dot = eps**2 * T**2 * (torque + torque_gg) / c.C  # d/dt in fast time t = tau / eps
    acc = -mu * rvec / r**3 - 1.5 * p.J2 * mu * p.R**2 * rvec / r**5 + force / mass
    v_dot = eps * T**2 / L * acc
    rhs = np.array([Phi_, Phi_dot, eps * vx, eps * vy, v_dot[0], v_dot[1], eps * c.nsun])
    if not with_scale:
        return rhs
    acc_mag = mu / r**2 * (1 + 1.5 * p.J2 * p.R**2 / r**2) + force_mag / mass
    scale = np.abs(rhs)
    scale[1] = eps**2 * T**2 * (torque_mag + abs(torque_gg)) / c.C
    scale[4:6] = eps * T**2 / L * acc_mag
    return rhs, scale


def _random_sail(rng):
    alpha_deg = rng.uniform(5, 85)
    eta = rng.uniform(0.05, 0.95)
    p0 = SailParameters.from_degrees(alpha_deg, eta=eta)
    dmin = constants(p0).d_min_m
    d = rng.uniform(dmin + 0.2, 3.0)
    return SailParameters.from_degrees(alpha_deg, eta=eta, d=d)


def _model_params(p: SailParameters, piecewise: bool):
    c = constants(p)
    vals = [p.alpha, p.eta, c.eps, c.c2, c.c3, c.c4, c.nsun]
    if piecewise:
        vals += [c.k20 / c.k11, c.k02 / c.k11]
    return vals


@pytest.mark.parametrize("name", ["full_g", "full_piecewise"])
def test_lambdified_model_matches_direct_evaluation(name, rng):
    m = model.MODELS[name]()
    f = sp.lambdify(m.states + m.params, list(m.rhs), modules="numpy")
    scale_of = sp.lambdify(m.states + m.params, [rounding_scale(e) for e in m.rhs], "numpy")
    # both routes start from the same physical parameters: the constants' formulas round on
    # chains of depth dc, then the model's expressions (depth d) or the direct route's
    dc = max(rounding_depth(e) for e in symbolic_constants().values())
    g_model = np.array([gamma(rounding_depth(e) + dc) for e in m.rhs])
    g_direct = gamma(DIRECT_DEPTH + dc)
    worst, worst_ratio, worst_bound = 0.0, 0.0, 0.0
    sails = [_random_sail(rng) for _ in range(40)]
    for i in range(1000):
        p = sails[i % len(sails)]
        bound = p.alpha if name == "full_g" else math.pi
        r = rng.uniform(0.25, 2.0)
        th = rng.uniform(-math.pi, math.pi)
        state = np.array([
            rng.uniform(-bound, bound), rng.normal(), r * math.cos(th), r * math.sin(th),
            rng.normal(), rng.normal(), rng.uniform(-math.pi, math.pi),
        ])  # fmt: skip
        args = (*state, *_model_params(p, name == "full_piecewise"))
        got = np.array(f(*args), dtype=float)
        want, direct_scale = direct_rhs(state, p, with_scale=True)
        bound = g_model * np.abs(np.array(scale_of(*args), dtype=float)) + g_direct * direct_scale
        err = np.abs(got - want)
        ratio = scaled_error(got, want, bound)
        i = int(np.argmax(ratio))
        if ratio[i] > worst_ratio:
            worst, worst_ratio, worst_bound = err[i], ratio[i], bound[i]
    agree(worst, 2 * worst_bound, bound=worst_bound, label=name,
          why="first-order rounding of both routes from the physical parameters")  # fmt: skip
