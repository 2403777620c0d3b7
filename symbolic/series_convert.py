"""Conversions between SymPy expressions in (phi, Phi) and Poisson series.

Route: Taylor polynomial about the Sun-pointing attitude (phi, Phi) = (0, 0), then the
Poincare action-angle variables of Eq. 26 with beta = sqrt 2, written with the rescaled action
I = sqrt(2) J (so that the pendulum coefficients stay rational):

    phi = sqrt(2 J / beta) sin psi = sqrt(I) sin psi = (z - zb) / (2 i)
    Phi = sqrt(2 J beta) cos psi  = sqrt(2 I) cos psi = sqrt(2) (z + zb) / 2
    I = phi^2 + Phi^2 / 2,  z = Phi / sqrt(2) + i phi.

(psi, J) is canonical; (psi, I) is canonical for the time sqrt(2) t, which leaves every
transformation unchanged (a generator W_I in (psi, I) equals sqrt(2) W_J).

An expression whose coefficients are not rational (sin alpha, eta, sqrt 2 from odd powers of
Phi, ...) becomes a :class:`SeriesCombination`: a sum of SymPy coefficients times rational
series. Slow parameters that the series engine tracks as polynomial variables (e.g. delta,
cos 2theta, sin 2theta) are named by ``param_map``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from math import factorial

import flint
import sympy as sp
from gmpy2 import mpq

from .series import PoissonSeries, SeriesRing
from .symbols import Phi, phi

TaylorPoly = dict[tuple[int, int], sp.Expr]

# Internally a coefficient is a linear combination {atom: mpq} of SymPy "atoms" (products of
# non-numeric factors such as eta*sin(alpha)**3, or 1) with exact rationals: the Taylor
# arithmetic is then rational arithmetic, SymPy only multiplies the few distinct atoms.
_LC = dict[sp.Expr, object]
_ONE = sp.Integer(1)


def _lc_from_expr(e: sp.Expr) -> _LC:
    out: _LC = {}
    for t in sp.Add.make_args(sp.expand(e)):
        rat, atom = t.as_coeff_Mul()
        if not rat.is_Rational:
            rat, atom = sp.Integer(1), t
        q = mpq(int(rat.p), int(rat.q))
        out[atom] = out.get(atom, 0) + q
    return {a: c for a, c in out.items() if c != 0}


def _lc_to_expr(c: _LC) -> sp.Expr:
    return sp.Add(*[sp.Rational(int(v.numerator), int(v.denominator)) * a for a, v in c.items()])


class _Atoms:
    """Cached products of atoms."""

    def __init__(self) -> None:
        self.table: dict[tuple[sp.Expr, sp.Expr], _LC] = {}

    def mul(self, a: sp.Expr, b: sp.Expr) -> _LC:
        if a is _ONE:
            return {b: mpq(1)}
        if b is _ONE:
            return {a: mpq(1)}
        key = (a, b)
        r = self.table.get(key)
        if r is None:
            r = _lc_from_expr(a * b)
            self.table[key] = r
        return r


def _lc_mul(p: _LC, q: _LC, atoms: _Atoms) -> _LC:
    if len(p) == 1 and len(q) == 1:
        (a, x), (b, y) = next(iter(p.items())), next(iter(q.items()))
        if a is _ONE and b is _ONE:
            return {_ONE: x * y}
    out: _LC = {}
    for a, x in p.items():
        for b, y in q.items():
            for atom, z in atoms.mul(a, b).items():
                out[atom] = out.get(atom, 0) + x * y * z
    return {a: c for a, c in out.items() if c != 0}


def _lc_add(p: _LC, q: _LC, s: int = 1) -> _LC:
    out = dict(p)
    for a, v in q.items():
        out[a] = out.get(a, 0) + s * v
    return {a: c for a, c in out.items() if c != 0}


_TP = dict[tuple[int, int], _LC]


def _tmul(p: _TP, q: _TP, deg: int, atoms: _Atoms) -> _TP:
    out: _TP = {}
    for (a1, b1), c1 in p.items():
        d1 = a1 + b1
        for (a2, b2), c2 in q.items():
            if d1 + a2 + b2 > deg:
                continue
            k = (a1 + a2, b1 + b2)
            prod = _lc_mul(c1, c2, atoms)
            out[k] = _lc_add(out[k], prod) if k in out else prod
    return {k: v for k, v in out.items() if v}


def _tadd(p: _TP, q: _TP, s: int = 1) -> _TP:
    out = dict(p)
    for k, v in q.items():
        out[k] = _lc_add(out[k], v, s) if k in out else ({a: s * c for a, c in v.items()})
    return {k: v for k, v in out.items() if v}


def _tscale(p: _TP, c: _LC, atoms: _Atoms) -> _TP:
    if not c:
        return {}
    out = {k: _lc_mul(v, c, atoms) for k, v in p.items()}
    return {k: v for k, v in out.items() if v}


def _series_of(u: _TP, coeffs, deg: int, atoms: _Atoms) -> _TP:
    """sum_k coeffs(k) u^k (coeffs(k) an _LC) for u without constant term, degree <= deg."""
    if (0, 0) in u:
        raise ValueError("internal: argument has a constant term")
    c0 = coeffs(0)
    out: _TP = {(0, 0): c0} if c0 else {}
    if not u:
        return out
    low = min(a + b for a, b in u)
    power: _TP = {(0, 0): {_ONE: mpq(1)}}
    for k in range(1, deg // low + 1):
        power = _tmul(power, u, deg, atoms)
        if not power:
            break
        c = coeffs(k)
        if c:
            out = _tadd(out, _tscale(power, c, atoms))
    return out


def _rat(q) -> _LC:
    return {_ONE: mpq(q)} if q != 0 else {}


def _taylor_lc(expr: sp.Expr, degree: int, x: sp.Symbol, y: sp.Symbol) -> _TP:
    if degree < 0:
        raise ValueError("degree must be >= 0")
    cache: dict[sp.Expr, _TP] = {}
    atoms = _Atoms()
    cos_c = lambda k: {} if k % 2 else _rat(mpq((-1) ** (k // 2), factorial(k)))  # noqa: E731
    sin_c = lambda k: _rat(mpq((-1) ** (k // 2), factorial(k))) if k % 2 else {}  # noqa: E731

    def const(e: sp.Expr) -> _TP:
        c = _lc_from_expr(e)
        return {(0, 0): c} if c else {}

    def rec(e: sp.Expr) -> _TP:
        if e in cache:
            return cache[e]
        if not e.has(x, y):
            r = const(e)
        elif e == x:
            r = {(1, 0): {_ONE: mpq(1)}} if degree >= 1 else {}
        elif e == y:
            r = {(0, 1): {_ONE: mpq(1)}} if degree >= 1 else {}
        elif isinstance(e, sp.Add):
            r = {}
            for a in e.args:
                r = _tadd(r, rec(a))
        elif isinstance(e, sp.Mul):
            r = {(0, 0): {_ONE: mpq(1)}}
            for a in e.args:
                r = _tmul(r, rec(a), degree, atoms)
        elif isinstance(e, sp.Pow) and e.exp.is_Integer and e.exp >= 0:
            r, base, n = {(0, 0): {_ONE: mpq(1)}}, rec(e.base), int(e.exp)
            while n:
                if n & 1:
                    r = _tmul(r, base, degree, atoms)
                n >>= 1
                if n:
                    base = _tmul(base, base, degree, atoms)
        elif isinstance(e, sp.Pow):
            base = rec(e.base)
            c0 = _lc_to_expr(base.get((0, 0), {}))
            if c0 == 0:
                raise ValueError(f"{e} is not analytic at phi = Phi = 0")
            inv = _lc_from_expr(1 / c0)
            u = _tscale({k: v for k, v in base.items() if k != (0, 0)}, inv, atoms)
            ex = e.exp
            series = _series_of(u, lambda k: _lc_from_expr(sp.binomial(ex, k)), degree, atoms)
            r = _tscale(series, _lc_from_expr(c0**ex), atoms)
        elif isinstance(e, (sp.sin, sp.cos, sp.exp)):
            arg = rec(e.args[0])
            c0 = _lc_to_expr(arg.get((0, 0), {}))
            u = {k: v for k, v in arg.items() if k != (0, 0)}
            if isinstance(e, sp.exp):
                series = _series_of(u, lambda k: _rat(mpq(1, factorial(k))), degree, atoms)
                r = _tscale(series, _lc_from_expr(sp.exp(c0)), atoms)
            else:
                cos_u = _series_of(u, cos_c, degree, atoms)
                sin_u = _series_of(u, sin_c, degree, atoms)
                cc, sc = _lc_from_expr(sp.cos(c0)), _lc_from_expr(sp.sin(c0))
                if isinstance(e, sp.sin):
                    r = _tadd(_tscale(sin_u, cc, atoms), _tscale(cos_u, sc, atoms))
                else:
                    r = _tadd(_tscale(cos_u, cc, atoms), _tscale(sin_u, sc, atoms), -1)
        else:
            raise ValueError(f"cannot expand {type(e).__name__} {e} about phi = Phi = 0")
        cache[e] = r
        return r

    return rec(sp.sympify(expr))


def taylor(expr: sp.Expr, degree: int, x: sp.Symbol = phi, y: sp.Symbol = Phi) -> TaylorPoly:
    """Taylor polynomial of expr about x = y = 0: {(i, j): coefficient of x^i y^j}, i + j <=
    degree. Handles sums, products, integer powers, sin, cos, exp and powers of expressions with
    a non-zero value at the origin; anything else is an error (never a silent truncation)."""
    out = {k: _lc_to_expr(v) for k, v in _taylor_lc(expr, degree, x, y).items()}
    return {k: v for k, v in out.items() if v != 0}


# ---------------------------------------------------------------------------------------------
# Series with SymPy coefficients


@dataclass(frozen=True)
class SeriesCombination:
    """sum_k coefficient_k * series_k: SymPy coefficients (parameters outside the series
    engine, sqrt 2) times exact rational Poisson series."""

    ring: SeriesRing
    parts: tuple[tuple[sp.Expr, PoissonSeries], ...]

    def map(self, fn: Callable[[PoissonSeries], PoissonSeries]) -> SeriesCombination:
        return SeriesCombination(self.ring, tuple((c, fn(s)) for c, s in self.parts))

    def to_sympy(
        self, action: sp.Expr, angle: sp.Expr, params: Mapping[str, sp.Expr] | None = None
    ) -> sp.Expr:
        return sp.Add(*[c * s.to_sympy(action, angle, params) for c, s in self.parts])

    def rational(self) -> PoissonSeries:
        """The single rational series, if every coefficient is rational."""
        total = self.ring.zero()
        for c, s in self.parts:
            if not c.is_Rational:
                raise ValueError(f"coefficient {c} is not rational")
            total = total + s.scale(Fraction(int(c.p), int(c.q)))
        return total


def _birkhoff_monomials(ring: SeriesRing, amax: int, bmax: int):
    """Powers of u = (z - zb)/2 and v = (z + zb)/2 as fmpq_mpoly."""
    z, zb = ring.ctx.gens()[:2]
    u, v = (z - zb) / 2, (z + zb) / 2
    up, vp = [ring.ctx.from_dict({(0,) * ring.ctx.nvars(): 1})], [None]
    vp[0] = up[0]
    for _ in range(amax):
        up.append(up[-1] * u)
    for _ in range(bmax):
        vp.append(vp[-1] * v)
    return up, vp


def to_series(
    expr: sp.Expr,
    ring: SeriesRing,
    max_grade: object,
    param_map: Mapping[sp.Expr, str] | None = None,
) -> SeriesCombination:
    """Expand expr(phi, Phi, ...) about (0, 0) and write it in (z, zb) up to max_grade.

    param_map: SymPy expression -> ring parameter name (e.g. {delta: 'delta',
    cos(2 theta): 'c2t', sin(2 theta): 's2t'}); other symbols stay in the SymPy coefficients."""
    param_map = dict(param_map or {})
    for name in param_map.values():
        if name not in ring.params:
            raise ValueError(f"parameter {name!r} is not in {ring}")
    mg = Fraction(str(max_grade)) if not isinstance(max_grade, Fraction) else max_grade
    deg = int(2 * mg)
    poly = _taylor_lc(expr, deg, phi, Phi)
    gens = {e: ring.params.index(n) for e, n in param_map.items()}
    split_cache: dict[sp.Expr, tuple[tuple[int, ...], sp.Expr]] = {}

    def split(atom: sp.Expr) -> tuple[tuple[int, ...], sp.Expr]:
        """atom -> (exponents of the ring parameters, the rest)."""
        if atom not in split_cache:
            pexp = [0] * len(ring.params)
            rest = []
            for base, ex in atom.as_powers_dict().items():
                if base in gens and ex.is_Integer and ex >= 0:
                    pexp[gens[base]] += int(ex)
                else:
                    rest.append(base**ex)
            split_cache[atom] = (tuple(pexp), sp.Mul(*rest))
        return split_cache[atom]

    # group: atom (SymPy coefficient) -> {(a, b, param exps): rational}
    groups: dict[sp.Expr, dict[tuple[int, ...], Fraction]] = {}
    for (a, b), lc in poly.items():
        for atom0, q in lc.items():
            pexp, atom = split(atom0)
            if ring.grade((a, b) + pexp) > mg:
                continue
            # Phi^b = 2^(b/2) (Phi/sqrt 2)^b: the power of 2 goes to the rational part
            q = q * 2 ** (b // 2)
            if b % 2:
                atom = atom * sp.sqrt(2)
            key = (a, b) + pexp
            g = groups.setdefault(atom, {})
            g[key] = g.get(key, 0) + q
    parts = []
    amax = max([k[0] for g in groups.values() for k in g] + [0])
    bmax = max([k[1] for g in groups.values() for k in g] + [0])
    up, vp = _birkhoff_monomials(ring, amax, bmax)
    for atom in sorted(groups, key=sp.default_sort_key):
        d = birkhoff_terms(ring, groups[atom], up, vp)
        s = ring.from_dict(d).truncate(mg)
        if not s.is_zero():
            parts.append((atom, s))
    return SeriesCombination(ring, tuple(parts))


def birkhoff_terms(ring: SeriesRing, terms: Mapping, up: list, vp: list) -> dict:
    """The monomials of sum c (-i)^a u^a v^b prod p_j^e_j over ``terms`` {(a, b, *e): c}
    (u = (z - zb) / 2, v = (z + zb) / 2, their powers ``up``, ``vp``): phi^a with
    phi = -i u, as {exponents: (real, imag)} for `SeriesRing.from_dict`."""
    re, im = ring.ctx.from_dict({}), ring.ctx.from_dict({})
    for (a, b, *pexp), c in terms.items():
        if c == 0:
            continue
        mono = ring.ctx.from_dict({(0, 0, *pexp): flint.fmpq(int(c.numerator), int(c.denominator))})
        term = mono * up[a] * vp[b]
        r = a % 4  # (-i)^a
        if r == 0:
            re += term
        elif r == 1:
            im -= term
        elif r == 2:
            re -= term
        else:
            im += term
    d: dict = {}
    for e, v in re.to_dict().items():
        d[tuple(int(x) for x in e)] = (v, 0)
    for e, v in im.to_dict().items():
        e = tuple(int(x) for x in e)
        d[e] = (d[e][0], v) if e in d else (0, v)
    return d


def to_rational_series(
    expr: sp.Expr,
    ring: SeriesRing,
    max_grade: object,
    param_map: Mapping[sp.Expr, str] | None = None,
) -> PoissonSeries:
    """As to_series, for an expression whose coefficients are all rational."""
    return to_series(expr, ring, max_grade, param_map).rational()


def to_phi_Phi(series: PoissonSeries, params: Mapping[str, sp.Expr] | None = None) -> sp.Expr:
    """A real series without Laurent factor as a polynomial in (phi, Phi):
    z = Phi/sqrt 2 + i phi, zb = Phi/sqrt 2 - i phi."""
    if series.shift:
        series = series.normalized()
    if series.shift:
        raise ValueError("series has negative powers of the action: not a polynomial in phi, Phi")
    params = params or {}
    psyms = [params.get(p, sp.Symbol(p)) for p in series.ring.params]
    zs = Phi / sp.sqrt(2) + sp.I * phi
    zbs = Phi / sp.sqrt(2) - sp.I * phi
    out = 0
    for e, r, i in series.terms():
        c = sp.Rational(r.numerator, r.denominator) + sp.I * sp.Rational(i.numerator, i.denominator)
        out += (
            c
            * zs ** e[0]
            * zbs ** e[1]
            * sp.Mul(*[s**k for s, k in zip(psyms, e[2:], strict=True)])
        )
    return sp.expand(out)
