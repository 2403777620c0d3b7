"""Poisson series engine: algebraic identities (hypothesis) and cross-checks against SymPy."""

from __future__ import annotations

from fractions import Fraction

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from lieavg.symbolic.series import PoissonSeries, SeriesRing
from lieavg.symbolic.series_convert import taylor, to_phi_Phi, to_rational_series, to_series
from lieavg.symbolic.symbols import Phi, phi

RING = SeriesRing(["d"], {"d": 1})
I_s, psi_s = sp.symbols("I psi", positive=True)
d_s = sp.Symbol("d")

small_rat = st.builds(Fraction, st.integers(-6, 6), st.integers(1, 5))
coef = st.tuples(small_rat, small_rat)


def series_strategy(min_ab: int = 0, max_ab: int = 5, max_terms: int = 5):
    exps = st.tuples(st.integers(0, max_ab), st.integers(0, max_ab), st.integers(0, 2)).filter(
        lambda e: e[0] + e[1] >= min_ab
    )
    return st.dictionaries(exps, coef, max_size=max_terms).map(RING.from_dict)


series = series_strategy()
# generators must raise the grade: every term of grade > 1 (a + b >= 3, or a delta factor)
generators = series_strategy(min_ab=3, max_ab=5, max_terms=3)
G = Fraction(9, 2)


def _exactly_zero(e: sp.Expr) -> bool:
    """e == 0 as an identity in I, psi (and d): sines and cosines rewritten as exponentials."""
    return sp.expand(e.rewrite(sp.exp)) == 0


def num(s: PoissonSeries, I=0.37, ps=0.91, d=0.3) -> complex:
    return s.evaluate(I, ps, {"d": d})


@settings(max_examples=40, deadline=None)
@given(series, series)
def test_antisymmetry(f, g):
    assert f.bracket(g) == -g.bracket(f)


@settings(max_examples=25, deadline=None)
@given(series, series, series)
def test_jacobi(f, g, h):
    total = f.bracket(g.bracket(h)) + g.bracket(h.bracket(f)) + h.bracket(f.bracket(g))
    assert total.is_zero()


@settings(max_examples=25, deadline=None)
@given(series, series, series)
def test_leibniz(f, g, h):
    assert (f * g).bracket(h) == f.bracket(h) * g + f * g.bracket(h)


@settings(max_examples=25, deadline=None)
@given(series, generators)
def test_exp_inverse_is_identity_to_truncation(f, W):
    there = f.exp_lie(W, G)
    back = there.exp_lie(W, G, sign=-1)
    assert back == f.truncate(G)
    assert f.exp_lie(W, G, sign=-1).exp_lie(W, G) == f.truncate(G)


@settings(max_examples=25, deadline=None)
@given(series, generators)
def test_exp_is_a_homomorphism(f, W):
    # exp(L_W)(f^2) = (exp(L_W) f)^2 up to the truncation grade
    lhs = f.mul(f).exp_lie(W, G)
    ef = f.exp_lie(W, G)
    assert lhs == ef.mul(ef, G)


@settings(max_examples=30, deadline=None)
@given(series, series)
def test_bracket_matches_sympy_derivatives(f, g):
    # f = u + i v with u = (f + conj f)/2, v = (f - conj f)/(2i) real: compare the (psi, I)
    # bracket computed by SymPy differentiation with the engine's, at one point
    def as_sympy(s):
        u = (s + s.conjugate()).scale(Fraction(1, 2))
        v = (s - s.conjugate()).scale((0, Fraction(-1, 2)))
        return u.to_sympy(I_s, psi_s, {"d": d_s}) + sp.I * v.to_sympy(I_s, psi_s, {"d": d_s})

    F, Gx = as_sympy(f), as_sympy(g)
    pb = sp.diff(F, psi_s) * sp.diff(Gx, I_s) - sp.diff(F, I_s) * sp.diff(Gx, psi_s)
    # exact: both sides as trigonometric polynomials in exp(i psi)
    assert _exactly_zero(as_sympy(f.bracket(g)) - pb)


@settings(max_examples=30, deadline=None)
@given(series, series)
def test_grade_is_additive_under_bracket(f, g):
    b = f.bracket(g)
    for gr in b.grades:
        assert any(gr == g1 + g2 - 1 for g1 in f.grades for g2 in g.grades)


def test_truncated_bracket_equals_truncation_of_bracket():
    f = RING.from_dict({(3, 1, 0): 1, (2, 0, 1): (0, 2), (4, 4, 0): Fraction(1, 3)})
    g = RING.from_dict({(2, 3, 0): Fraction(-1, 2), (1, 0, 2): 5})
    for mg in (Fraction(1), Fraction(5, 2), Fraction(4), Fraction(7)):
        assert f.bracket(g, mg) == f.bracket(g).truncate(mg)


def test_real_terms_roundtrip_and_calculus():
    f = RING.from_real_terms(
        {
            (Fraction(3, 2), 1, "sin", (1,)): 2,
            (2, 2, "cos", (0,)): Fraction(1, 3),
            (1, 0, "cos", (0,)): -1,
        }
    )
    expr = 2 * I_s ** sp.Rational(3, 2) * d_s * sp.sin(psi_s) + I_s**2 * sp.cos(2 * psi_s) / 3 - I_s
    assert sp.simplify(f.to_sympy(I_s, psi_s, {"d": d_s}) - expr) == 0
    assert sp.simplify(f.d_psi().to_sympy(I_s, psi_s, {"d": d_s}) - sp.diff(expr, psi_s)) == 0
    dI = f.d_action().normalized().to_sympy(I_s, psi_s, {"d": d_s})
    assert sp.simplify(dI - sp.diff(expr, I_s)) == 0
    assert f.average().to_sympy(I_s, psi_s) == -I_s
    assert f.is_real() and not f.times_i().is_real()


def test_laurent_bracket_matches_sympy():
    # I^(1/2) cos 3psi is not a polynomial in z, zb: it carries a factor 1/I
    h = RING.from_real_terms({(Fraction(1, 2), 3, "cos", (0,)): 1})
    assert h.shift == 1
    f = RING.from_real_terms({(Fraction(3, 2), 1, "sin", (1,)): 2, (2, 2, "cos", (0,)): 1})
    hs, fs = h.to_sympy(I_s, psi_s, {"d": d_s}), f.to_sympy(I_s, psi_s, {"d": d_s})
    ex = sp.diff(hs, psi_s) * sp.diff(fs, I_s) - sp.diff(hs, I_s) * sp.diff(fs, psi_s)
    for b, s in ((h.bracket(f), 1), (f.bracket(h), -1)):
        assert _exactly_zero(b.to_sympy(I_s, psi_s, {"d": d_s}) - s * ex)


def test_bad_inputs_are_rejected():
    with pytest.raises(ValueError, match="parameter name"):
        SeriesRing(["z"])
    with pytest.raises(ValueError, match="unknown parameters"):
        SeriesRing(["d"], {"q": 1})
    with pytest.raises(ValueError, match="Birkhoff monomial"):
        RING.from_real_terms({(1, 1, "cos", (0,)): 1})
    with pytest.raises(ValueError, match="grade"):
        RING.z().exp_lie(RING.action(), 3)
    with pytest.raises(ValueError, match="different rings"):
        RING.z() + SeriesRing().z()


# --- conversions ------------------------------------------------------------------------------


def test_taylor_matches_sympy_series():
    expr = sp.cos(phi) ** 3 * sp.sin(2 * phi + sp.Symbol("a")) + Phi**2 * sp.exp(phi) / (2 + phi)
    t = taylor(expr, 6)
    poly = sum(c * phi**i * Phi**j for (i, j), c in t.items())
    s = sp.Symbol("s")
    ref = sp.series(expr.subs({phi: s * phi, Phi: s * Phi}), s, 0, 7).removeO().subs(s, 1)
    assert sp.simplify(sp.expand(poly - ref)) == 0


def test_taylor_rejects_non_analytic():
    with pytest.raises(ValueError, match="not analytic"):
        taylor(sp.sqrt(phi), 4)
    with pytest.raises(ValueError, match="cannot expand"):
        taylor(sp.atan(phi), 4)


def test_poincare_variables_eq26():
    # beta = sqrt 2: 2 J beta = Phi^2 + 2 phi^2, i.e. I = sqrt(2) J = phi^2 + Phi^2/2
    R = SeriesRing()
    act = to_rational_series(phi**2 + Phi**2 / 2, R, 1)
    assert act == R.action()
    J_s = sp.Symbol("J", positive=True)
    ph = to_series(phi, R, 1).to_sympy(sp.sqrt(2) * J_s, psi_s)
    Ph = to_series(Phi, R, 1).to_sympy(sp.sqrt(2) * J_s, psi_s)
    beta = sp.sqrt(2)
    assert sp.simplify(ph - sp.sqrt(2 * J_s / beta) * sp.sin(psi_s)) == 0
    assert sp.simplify(Ph - sp.sqrt(2 * J_s * beta) * sp.cos(psi_s)) == 0


def test_roundtrip_phi_Phi():
    R = SeriesRing()
    expr = phi**4 / 3 - 2 * phi**2 * Phi**2 + Phi**4 / 8 + phi * Phi**2
    s = to_rational_series(expr, R, 2)
    assert sp.expand(to_phi_Phi(s) - expr) == 0


def test_irrational_coefficients_are_kept_exact():
    R = SeriesRing()
    a = sp.Symbol("a")
    comb = to_series(sp.sin(a) * Phi + phi**2, R, 2)
    atoms = {c for c, _ in comb.parts}
    assert sp.sqrt(2) * sp.sin(a) in atoms and sp.Integer(1) in atoms
    # phi = sqrt(I) sin psi, Phi = sqrt(2 I) cos psi
    val = sum(c * s.to_sympy(I_s, psi_s) for c, s in comb.parts)
    ref = sp.sin(a) * sp.sqrt(2 * I_s) * sp.cos(psi_s) + I_s * sp.sin(psi_s) ** 2
    assert _exactly_zero(val - ref)


def test_eq28a_expansion_of_K0():
    # K_0 = sqrt(2) Phibar + sum_{j>=2} (-1)^(j+1) 2^(5j/2-1)/(2j)! Phibar^j sin^(2j) phibar
    from lieavg.symbolic import model
    from lieavg.symbolic.symbols import delta

    K0 = model.fast_hamiltonian_g().subs(delta, 0)
    s = to_rational_series(K0, SeriesRing(), 6)
    J_s = sp.Symbol("J", positive=True)
    mine = s.to_sympy(sp.sqrt(2) * J_s, psi_s)
    eq28a = -sp.Rational(1, 2) + sp.sqrt(2) * J_s + sum(
        (-1) ** (j + 1) * 2 ** (sp.Rational(5 * j, 2) - 1) / sp.factorial(2 * j)
        * J_s**j * sp.sin(psi_s) ** (2 * j)
        for j in range(2, 7)
    )  # fmt: skip
    assert _exactly_zero(mine - eq28a)


# --- a ring that keeps eps orders only up to K ---------------------------------------------------
# d carries grade 1 and eps order 0, e grade 0 and eps order 1, f grade 1/2 and eps order 2
PLAIN = SeriesRing(["d", "e", "f"], {"d": 1, "f": Fraction(1, 2)})
EPS_K = 2
EPS_RING = SeriesRing(["d", "e", "f"], {"d": 1, "f": Fraction(1, 2)}, {"e": 1, "f": 2}, EPS_K)


def _eps_pair(max_ab: int, min_ab: int = 0, max_terms: int = 6):
    exps = st.tuples(st.integers(0, max_ab), st.integers(0, max_ab), st.integers(0, 1),
                     st.integers(0, 3), st.integers(0, 1)).filter(
        lambda e: e[0] + e[1] >= min_ab)  # fmt: skip
    return st.dictionaries(exps, coef, max_size=max_terms)


def _kept(terms: dict) -> dict:
    return {e: c for e, c in terms.items() if e[3] + 2 * e[4] <= EPS_K}


def _same(plain: PoissonSeries, eps: PoissonSeries) -> bool:
    """The eps ring's series is the plain one's without the terms above eps order K."""
    want = {e: (r, i) for e, r, i in plain.terms() if e[3] + 2 * e[4] <= EPS_K}
    got = {e: (r, i) for e, r, i in eps.terms()}
    return want == got


@settings(max_examples=60, deadline=None)
@given(_eps_pair(4), _eps_pair(4), _eps_pair(5, min_ab=3, max_terms=3))
def test_an_eps_ring_forms_no_term_above_its_order_and_drops_nothing_below(a, b, w):
    """Products, brackets and Lie transforms in the eps ring equal those in the plain ring
    truncated at eps order K afterwards: truncating while multiplying is exact."""
    pa, pb, pw = (PLAIN.from_dict(x) for x in (a, b, w))
    ea, eb, ew = (EPS_RING.from_dict(_kept(x)) for x in (a, b, w))
    assert _same(pa, ea)
    assert _same(pa.mul(pb), ea.mul(eb))
    assert _same(pa.mul(pb, G), ea.mul(eb, G))
    assert _same(pa.bracket(pb, G), ea.bracket(eb, G))
    assert _same(pa.exp_lie(pw, G), ea.exp_lie(ew, G))
    assert _same(pa.with_shift(1).bracket(pb, G), ea.with_shift(1).bracket(eb, G))
    assert ea.grades == sorted(set(ea.grades))
    for g in ea.grades:
        assert _same(pa.part(g), ea.part(g))


ROOT_RING = SeriesRing(["r", "d"], {"d": 1}, relations={"r": (4, 2)})  # r = 2^(1/4)


@settings(max_examples=40, deadline=None)
@given(
    st.dictionaries(st.tuples(st.integers(0, 3), st.integers(0, 3), st.integers(0, 9),
                              st.integers(0, 2)), coef, max_size=4),
    st.dictionaries(st.tuples(st.integers(0, 3), st.integers(0, 3), st.integers(0, 9),
                              st.integers(0, 2)), coef, max_size=4),
)  # fmt: skip
def test_a_root_parameter_stays_below_its_degree_and_keeps_the_value(a, b):
    """r^4 = 2: products and brackets keep r's exponent below 4 and the same function of
    (z, zb, d) at r = 2^(1/4) as the ring without the relation. Tolerance: each value is a sum
    of at most ~100 terms, each <= 6^2 * 2^(18/4) ~ 1e3 with |z|, d < 1, rounded to 1e-16
    relative: 1e-11 absolute, here 1e-9."""
    plain = SeriesRing(["r", "d"], {"d": 1})
    f, g = ROOT_RING.from_dict(a), ROOT_RING.from_dict(b)
    f0, g0 = plain.from_dict(a), plain.from_dict(b)
    pt = {"r": 2**0.25, "d": 0.3}
    for mine, ref in ((f * g, f0 * g0), (f.bracket(g), f0.bracket(g0)), (f, f0)):
        assert all(e[2] < 4 for e, _, _ in mine.terms())
        z = 0.4 + 0.7j
        assert mine.evaluate_z(z, pt) == pytest.approx(ref.evaluate_z(z, pt), rel=1e-12, abs=1e-9)


def test_a_root_relation_survives_the_cache_codec_and_is_checked():
    from lieavg.symbolic.cache_codec import decode, encode

    f = ROOT_RING.from_dict({(1, 0, 6, 1): 3})
    assert [e[2] for e, _, _ in f.terms()] == [2]  # 3 r^6 d z = 6 r^2 d z
    back = decode(encode(f))
    assert back.ring == ROOT_RING and back.ring.relations == (("r", 4, Fraction(2)),)
    with pytest.raises(ValueError, match="relation"):
        SeriesRing(["r", "d"], {"d": 1}, relations={"d": (2, 3)})  # a weighted parameter
    with pytest.raises(ValueError, match="unknown"):
        SeriesRing(["r"], relations={"x": (2, 3)})
