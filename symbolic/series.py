"""Poisson series in one action-angle pair with exact rational coefficients.

A series is a function of the (rescaled) action ``I``, the angle ``psi`` and named slow
parameters (e.g. ``delta``, ``c2t = cos 2theta``, ``s2t = sin 2theta``), written in the complex
Birkhoff monomials

    z = sqrt(I) exp(i psi),   zb = sqrt(I) exp(-i psi),   z^a zb^b = I^((a+b)/2) exp(i (a-b) psi),

so half-integer powers of the action and the harmonics of the angle are one monomial, and
every series of a smooth function of the Cartesian pair is a polynomial (d'Alembert rules hold
automatically). A series may carry a factor ``I^(-shift)`` (a Laurent factor) so that angle
functions such as ``psi_old - psi`` are representable as well.

Coefficients are complex rationals kept as a pair (real part, imaginary part) of python-flint
``fmpq_mpoly`` polynomials in ``(z, zb, *params)``: the products run in C, with exact rationals.
The series is stored by grade: a monomial ``z^a zb^b prod p_j^e_j`` has grade

    (a + b)/2 - shift + sum_j weight_j e_j

(powers of the action plus a user weight per parameter), the one book-keeping that is closed
under the bracket: grade({f, g}) = grade(f) + grade(g) - 1. Truncation is by that grade.

Poisson bracket (psi the coordinate, I the momentum): {f, g} = f_psi g_I - f_I g_psi, which in
Birkhoff variables is i (f_z g_zb - f_zb g_z). The Lie derivative is L_W f = {f, W}, and
exp(L_W) f = f o (time-1 flow of W).
"""

from __future__ import annotations

import cmath
import math
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from fractions import Fraction
from functools import cached_property
from typing import TYPE_CHECKING

import flint

if TYPE_CHECKING:
    import sympy as sp

Rat = int | Fraction | flint.fmpq
_Pair = tuple[flint.fmpq_mpoly, flint.fmpq_mpoly]

RESERVED = ("z", "zb")


def _is_sympy_rational(x: object) -> bool:
    # SymPy is imported only by the code that builds series from expressions: a SymPy number
    # can reach here only if it is loaded (evaluating cached series needs no SymPy)
    sympy = sys.modules.get("sympy")
    return sympy is not None and isinstance(x, sympy.Rational)


def _fmpq(x: object) -> flint.fmpq:
    """Exact conversion of int, Fraction, gmpy2 mpq, sympy Rational or fmpq to fmpq."""
    if isinstance(x, flint.fmpq):
        return x
    if isinstance(x, int):
        return flint.fmpq(x)
    if _is_sympy_rational(x):
        return flint.fmpq(int(x.p), int(x.q))
    num, den = getattr(x, "numerator", None), getattr(x, "denominator", None)
    if num is None or den is None:
        raise TypeError(f"not an exact rational: {x!r}")
    return flint.fmpq(int(num), int(den))


def _frac(x: object) -> Fraction:
    if isinstance(x, flint.fmpq):
        return Fraction(int(x.p), int(x.q))
    if _is_sympy_rational(x):
        return Fraction(int(x.p), int(x.q))
    return Fraction(x)  # type: ignore[arg-type]


class SeriesRing:
    """The algebra of Poisson series with given parameter names and grade weights.

    With ``eps_degrees`` (each parameter's order in a small parameter eps) and ``eps_max`` K,
    the ring keeps no term above eps order K: its components are split by eps order as well as
    by grade, so a product or bracket multiplies only the pairs of components whose eps orders
    sum to at most K, and never forms a term that would be dropped."""

    def __init__(
        self,
        params: Sequence[str] = (),
        weights: Mapping[str, object] | None = None,
        eps_degrees: Mapping[str, int] | None = None,
        eps_max: int | None = None,
        relations: Mapping[str, tuple[int, object]] | None = None,
    ) -> None:
        params = tuple(params)
        for p in params:
            if p in RESERVED or not p.isidentifier():
                raise ValueError(f"bad parameter name {p!r}: use an identifier other than z, zb")
        if len(set(params)) != len(params):
            raise ValueError(f"parameter names repeat: {params}")
        weights = dict(weights or {})
        unknown = set(weights) - set(params)
        if unknown:
            raise ValueError(f"weights for unknown parameters {sorted(unknown)}")
        self.params = params
        self.weights = tuple(_frac(weights.get(p, 0)) for p in params)
        if any(w < 0 for w in self.weights):
            raise ValueError("parameter weights must be >= 0")
        self.ctx = flint.fmpq_mpoly_ctx.get(RESERVED + params, "lex")
        degrees = dict(eps_degrees or {})
        if set(degrees) - set(params) or any(int(d) < 0 for d in degrees.values()):
            raise ValueError(f"eps degrees {degrees}: non-negative, for parameters {params}")
        self.eps_degrees = tuple(int(degrees.get(p, 0)) for p in params)
        if any(self.eps_degrees) and (eps_max is None or eps_max < 0):
            raise ValueError("eps degrees need the eps order kept, eps_max >= 0")
        self.eps_max = int(eps_max) if any(self.eps_degrees) else None
        # Components are keyed by the integer grade * L (Fraction keys hash slowly), times M
        # plus the eps order (M = K + 1; M = 1 without eps degrees).
        self.L = math.lcm(2, *[w.denominator for w in self.weights])
        self._wL = tuple(int(w * self.L) for w in self.weights)
        self.M = self.eps_max + 1 if self.eps_max is not None else 1
        self._set_relations(dict(relations or {}))

    def _set_relations(self, relations: dict[str, tuple[int, object]]) -> None:
        """{p: (n, r)}: the parameter p is a number with p^n = r (r rational, n >= 2), such as
        2^(1/4) with n = 4, r = 2. Every series keeps p's exponent below n, so the powers of
        one number do not multiply the terms. Such a p has grade weight 0 and eps order 0."""
        gens = self.ctx.gens()
        self.relations: tuple[tuple[str, int, Fraction], ...] = ()
        self._reducers: list[tuple[int, int, flint.fmpq_mpoly]] = []
        for p in self.params:
            if p not in relations:
                continue
            n, r = relations.pop(p)
            k = self.params.index(p)
            n, r = int(n), _frac(r)
            if n < 2 or r == 0 or self.weights[k] or self.eps_degrees[k]:
                raise ValueError(f"relation {p}^{n} = {r}: n >= 2, r != 0, weight and eps 0")
            self.relations += ((p, n, r),)
            self._reducers.append((2 + k, n, gens[2 + k] ** n - _fmpq(r)))
        if relations:
            raise ValueError(f"relations for unknown parameters {sorted(relations)}")

    def reduce(self, c: _Pair) -> _Pair:
        """The pair with each related parameter's exponent brought below its n."""
        for var, n, poly in self._reducers:
            c = tuple(x % poly if x.degrees()[var] >= n else x for x in c)  # type: ignore[assignment]
        return c

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, SeriesRing)
            and self.params == other.params
            and self.weights == other.weights
            and self.eps_degrees == other.eps_degrees
            and self.eps_max == other.eps_max
            and self.relations == other.relations
        )

    def __hash__(self) -> int:
        return hash((self.params, self.weights, self.eps_degrees, self.eps_max, self.relations))

    def __repr__(self) -> str:
        w = dict(zip(self.params, map(str, self.weights), strict=True))
        eps = ""
        if self.eps_max is not None:
            d = {p: k for p, k in zip(self.params, self.eps_degrees, strict=True) if k}
            eps = f", eps_degrees={d}, eps_max={self.eps_max}"
        if self.relations:
            eps += f", relations={ {p: (n, str(r)) for p, n, r in self.relations} }"
        return f"SeriesRing(params={self.params}, weights={w}{eps})"

    def eps_order(self, exps: Sequence[int]) -> int:
        """The eps order of a monomial (0 without eps degrees)."""
        if self.M == 1:
            return 0
        return sum(d * e for d, e in zip(self.eps_degrees, exps[2:], strict=True) if d)

    def grade(self, exps: Sequence[int], shift: int = 0) -> Fraction:
        g = Fraction(exps[0] + exps[1], 2) - shift
        for w, e in zip(self.weights, exps[2:], strict=True):
            if e:
                g += w * e
        return g

    def key(self, exps: Sequence[int], shift: int = 0) -> int:
        """(grade * L) * M + eps order of a monomial, an integer."""
        k = (exps[0] + exps[1]) * (self.L // 2) - shift * self.L
        for w, e in zip(self._wL, exps[2:], strict=True):
            if e:
                k += w * e
        return k * self.M + self.eps_order(exps) if self.M > 1 else k

    def key_floor(self, grade: object) -> int:
        """The largest key whose grade is <= grade."""
        return math.floor(_frac(grade) * self.L) * self.M + self.M - 1

    def grade_of_key(self, key: int) -> Fraction:
        return Fraction(key // self.M, self.L)

    def action_key(self) -> int:
        """The key of I = z zb."""
        return self.L * self.M

    def joined(self, k1: int, k2: int, lowered: int = 0) -> int | None:
        """The key of a product of components k1, k2 (its grade lowered by ``lowered`` * the
        grade of I, as a bracket's is), or None where its eps order exceeds the ring's."""
        if self.M > 1 and k1 % self.M + k2 % self.M > self.eps_max:  # type: ignore[operator]
            return None
        return k1 + k2 - lowered * self.L * self.M

    # --- constructors ------------------------------------------------------------------------
    def zero(self) -> PoissonSeries:
        return PoissonSeries(self, {})

    def from_dict(self, terms: Mapping[tuple[int, ...], object], shift: int = 0) -> PoissonSeries:
        """Series from {(a, b, *param_exps): coefficient}; a complex coefficient is a pair
        (real, imag) of rationals, a plain rational is real."""
        by_grade: dict[int, tuple[dict, dict]] = {}
        n = 2 + len(self.params)
        for exps, c in terms.items():
            exps = tuple(int(e) for e in exps)
            if len(exps) != n or min(exps) < 0:
                raise ValueError(f"bad exponent tuple {exps}: need {n} non-negative integers")
            if self.M > 1 and self.eps_order(exps) > self.eps_max:  # type: ignore[operator]
                continue  # above the eps order this ring keeps
            re, im = c if isinstance(c, tuple) else (c, 0)
            re, im = _fmpq(re), _fmpq(im)
            slot = by_grade.setdefault(self.key(exps, shift), ({}, {}))
            if re != 0:
                slot[0][exps] = re
            if im != 0:
                slot[1][exps] = im
        comps = {
            g: self.reduce((self.ctx.from_dict(r), self.ctx.from_dict(i)))
            for g, (r, i) in by_grade.items()
            if r or i
        }
        return PoissonSeries(self, comps, shift)

    def from_real_terms(
        self, terms: Mapping[tuple[Fraction | int, int, str, tuple[int, ...]], object]
    ) -> PoissonSeries:
        """Series from real terms {(p, m, 'cos'|'sin', param_exps): c} meaning
        c I^p cos(m psi) (or sin), p a multiple of 1/2 with p - m/2 an integer."""
        raw: dict[tuple[int, int, tuple[int, ...]], tuple[Fraction, Fraction]] = {}

        def put(a: int, b: int, e: tuple[int, ...], re: Fraction, im: Fraction) -> None:
            r0, i0 = raw.get((a, b, e), (Fraction(0), Fraction(0)))
            raw[(a, b, e)] = (r0 + re, i0 + im)

        for (p, m, kind, e), c in terms.items():
            p2 = _frac(p) * 2
            if p2.denominator != 1 or (int(p2) - m) % 2:
                raise ValueError(f"I^{p} exp(i {m} psi) is not a Birkhoff monomial")
            m = abs(int(m)) if kind == "cos" else int(m)
            c = _frac(c)
            a, b = (int(p2) + m) // 2, (int(p2) - m) // 2
            if kind == "cos":
                put(a, b, tuple(e), c / 2 if m else c, Fraction(0))
                if m:
                    put(b, a, tuple(e), c / 2, Fraction(0))
            elif kind == "sin":  # sin m psi = (e^{im psi} - e^{-im psi}) / (2i)
                if m:
                    put(a, b, tuple(e), Fraction(0), -c / 2)
                    put(b, a, tuple(e), Fraction(0), c / 2)
            else:
                raise ValueError(f"kind must be 'cos' or 'sin', not {kind!r}")
        shift = max([0] + [max(-a, -b) for a, b, _ in raw])
        return self.from_dict(
            {(a + shift, b + shift, *e): c for (a, b, e), c in raw.items()}, shift
        )

    def z(self) -> PoissonSeries:
        return self.from_dict({(1, 0) + (0,) * len(self.params): 1})

    def zb(self) -> PoissonSeries:
        return self.from_dict({(0, 1) + (0,) * len(self.params): 1})

    def action(self) -> PoissonSeries:
        """I = z zb."""
        return self.from_dict({(1, 1) + (0,) * len(self.params): 1})

    def constant(self, c: object) -> PoissonSeries:
        return self.from_dict({(0, 0) + (0,) * len(self.params): c})

    def param(self, name: str) -> PoissonSeries:
        e = [0] * (2 + len(self.params))
        e[2 + self.params.index(name)] = 1
        return self.from_dict({tuple(e): 1})


def _cmul(x: _Pair, y: _Pair) -> _Pair:
    xr, xi = x
    yr, yi = y
    xr0, xi0, yr0, yi0 = xr.is_zero(), xi.is_zero(), yr.is_zero(), yi.is_zero()
    zero = xr - xr if not xr0 else xr
    re = zero
    im = zero
    if not xr0 and not yr0:
        re = xr * yr
    if not xi0 and not yi0:
        re = re - xi * yi
    if not xr0 and not yi0:
        im = xr * yi
    if not xi0 and not yr0:
        im = im + xi * yr
    return re, im


def _cadd(x: _Pair, y: _Pair) -> _Pair:
    return x[0] + y[0], x[1] + y[1]


def _csub(x: _Pair, y: _Pair) -> _Pair:
    return x[0] - y[0], x[1] - y[1]


def _times_i(x: _Pair) -> _Pair:
    return -x[1], x[0]


def _is_zero(x: _Pair) -> bool:
    return x[0].is_zero() and x[1].is_zero()


def _deriv(x: _Pair, var: int) -> _Pair:
    return x[0].derivative(var), x[1].derivative(var)


class PoissonSeries:
    """An element of a SeriesRing: graded components {grade: (real poly, imag poly)}.

    Value semantics: operations return new series. The represented function is
    sum_g (re_g + i im_g)(z, zb, params) / I^shift.
    """

    __slots__ = ("ring", "comps", "shift", "__dict__")

    def __init__(self, ring: SeriesRing, comps: dict[int, _Pair], shift: int = 0) -> None:
        self.ring = ring
        self.comps = {g: c for g, c in comps.items() if not _is_zero(c)}
        self.shift = shift

    # --- basic algebra -----------------------------------------------------------------------
    def _check(self, other: PoissonSeries) -> None:
        if other.ring != self.ring:
            raise ValueError(f"series of different rings: {self.ring} and {other.ring}")

    def _aligned(self, other: PoissonSeries) -> tuple[PoissonSeries, PoissonSeries]:
        """Both series over the same power of I in the denominator."""
        self._check(other)
        if self.shift == other.shift:
            return self, other
        k = max(self.shift, other.shift)
        return self.with_shift(k), other.with_shift(k)

    def with_shift(self, k: int) -> PoissonSeries:
        """The same function written over I^k (k >= shift)."""
        if k < self.shift:
            raise ValueError("can only raise the shift")
        if k == self.shift:
            return self
        f = self.ring.action().comps[self.ring.action_key()][0] ** (k - self.shift)
        return PoissonSeries(self.ring, {g: (c[0] * f, c[1] * f) for g, c in self.comps.items()}, k)

    def __add__(self, other: PoissonSeries) -> PoissonSeries:
        a, b = self._aligned(other)
        out = dict(a.comps)
        for g, c in b.comps.items():
            out[g] = _cadd(out[g], c) if g in out else c
        return PoissonSeries(self.ring, out, a.shift)

    def __neg__(self) -> PoissonSeries:
        return PoissonSeries(
            self.ring, {g: (-r, -i) for g, (r, i) in self.comps.items()}, self.shift
        )

    def __sub__(self, other: PoissonSeries) -> PoissonSeries:
        return self + (-other)

    def scale(self, c: object) -> PoissonSeries:
        """Multiply by a rational (or a complex rational pair (re, im))."""
        re, im = c if isinstance(c, tuple) else (c, 0)
        re, im = _fmpq(re), _fmpq(im)
        out = {}
        for g, (r, i) in self.comps.items():
            out[g] = (r * re - i * im, r * im + i * re)
        return PoissonSeries(self.ring, out, self.shift)

    def times_i(self) -> PoissonSeries:
        return PoissonSeries(self.ring, {g: _times_i(c) for g, c in self.comps.items()}, self.shift)

    def conjugate(self) -> PoissonSeries:
        """Complex conjugate as a function (z <-> zb, coefficients conjugated)."""
        out: dict[int, _Pair] = {}
        for g, (r, i) in self.comps.items():
            out[g] = (_swap(r), -_swap(i))
        return PoissonSeries(self.ring, out, self.shift)

    def mul(self, other: PoissonSeries, max_grade: object = None) -> PoissonSeries:
        self._check(other)
        mg = None if max_grade is None else self.ring.key_floor(max_grade)
        out: dict[int, _Pair] = {}
        R = self.ring
        for g1, c1 in self.comps.items():
            for g2, c2 in other.comps.items():
                g = g1 + g2 if R.M == 1 else R.joined(g1, g2)
                if g is None or (mg is not None and g > mg):
                    continue
                p = _cmul(c1, c2)
                out[g] = _cadd(out[g], p) if g in out else p
        if R._reducers:
            out = {g: R.reduce(c) for g, c in out.items()}
        return PoissonSeries(self.ring, out, self.shift + other.shift)

    def __mul__(self, other: PoissonSeries) -> PoissonSeries:
        return self.mul(other)

    def truncate(self, max_grade: object) -> PoissonSeries:
        mg = self.ring.key_floor(max_grade)
        return PoissonSeries(
            self.ring, {g: c for g, c in self.comps.items() if g <= mg}, self.shift
        )

    def part(self, grade: object) -> PoissonSeries:
        g = _frac(grade) * self.ring.L
        if g.denominator != 1:
            return self.ring.zero()
        M = self.ring.M
        g = int(g)
        if M == 1:
            return PoissonSeries(self.ring, {g: self.comps[g]} if g in self.comps else {},
                                 self.shift)  # fmt: skip
        return PoissonSeries(self.ring, {k: c for k, c in self.comps.items() if k // M == g},
                             self.shift)  # fmt: skip

    def is_zero(self) -> bool:
        return not self.comps

    @property
    def grades(self) -> list[Fraction]:
        if self.ring.M == 1:
            return [self.ring.grade_of_key(k) for k in sorted(self.comps)]
        return sorted({self.ring.grade_of_key(k) for k in self.comps})

    def min_grade(self) -> Fraction | None:
        return self.ring.grade_of_key(min(self.comps)) if self.comps else None

    def max_grade(self) -> Fraction | None:
        return self.ring.grade_of_key(max(self.comps)) if self.comps else None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PoissonSeries):
            return NotImplemented
        return (self - other).normalized().is_zero()

    def __hash__(self) -> int:  # series are mutable-free but compared by value
        return hash(
            tuple(
                sorted((str(g), str(c[0]), str(c[1])) for g, c in self.normalized().comps.items())
            )
        )

    # --- terms --------------------------------------------------------------------------------
    def terms(self) -> Iterator[tuple[tuple[int, ...], Fraction, Fraction]]:
        """(exponents (a, b, *params), real, imag) of every monomial, the I^-shift not applied;
        by grade, then by exponents (the eps slices of a grade merged)."""
        M = self.ring.M
        groups: dict[int, list[_Pair]] = {}
        for g in sorted(self.comps):
            groups.setdefault(g // M, []).append(self.comps[g])
        for pairs in groups.values():
            dr: dict = {}
            di: dict = {}
            for r, i in pairs:
                dr.update(r.to_dict())
                di.update(i.to_dict())
            for e in sorted(set(dr) | set(di)):
                yield tuple(int(x) for x in e), _frac(dr.get(e, 0)), _frac(di.get(e, 0))

    def normalized(self) -> PoissonSeries:
        """Divide out common factors of I so that shift is as small as possible (>= 0)."""
        if self.shift == 0 or not self.comps:
            return PoissonSeries(self.ring, self.comps, 0) if not self.comps else self
        k = self.shift
        for e, _, _ in self.terms():
            k = min(k, e[0], e[1])
            if k == 0:
                return self
        out: dict[tuple[int, ...], tuple[Fraction, Fraction]] = {}
        for e, r, i in self.terms():
            out[(e[0] - k, e[1] - k, *e[2:])] = (r, i)
        return self.ring.from_dict(out, self.shift - k)

    def is_real(self) -> bool:
        return (self - self.conjugate()).is_zero()

    # --- calculus -------------------------------------------------------------------------------
    def map_terms(self, fn) -> PoissonSeries:
        """The series with each monomial's coefficient c = re + i im replaced by
        fn(exponents, re, im) -> (re, im) or None (dropped), component by component: the
        exponents, so the grade and eps order of each term, stay the same."""
        ctx = self.ring.ctx
        out: dict[int, _Pair] = {}
        for g, (re, im) in self.comps.items():
            terms: dict[tuple[int, ...], tuple] = {}
            zero = flint.fmpq(0)
            for e, c in re.to_dict().items():
                terms[e] = (c, zero)
            for e, c in im.to_dict().items():
                terms[e] = (terms[e][0], c) if e in terms else (zero, c)
            dr, di = {}, {}
            for e, (r, i) in terms.items():
                v = fn(e, r, i)
                if v is not None:
                    if v[0]:
                        dr[e] = v[0]
                    if v[1]:
                        di[e] = v[1]
            out[g] = (ctx.from_dict(dr), ctx.from_dict(di))
        return PoissonSeries(self.ring, out, self.shift)

    def average(self) -> PoissonSeries:
        """psi-average: the terms with a == b."""
        return self.map_terms(lambda e, r, i: (r, i) if e[0] == e[1] else None)

    def oscillating(self) -> PoissonSeries:
        """The terms with a != b."""
        return self.map_terms(lambda e, r, i: (r, i) if e[0] != e[1] else None)

    def harmonic(self, k: int) -> PoissonSeries:
        """The terms in e^{+-i k psi}: |a - b| == k."""
        return self.map_terms(lambda e, r, i: (r, i) if abs(e[0] - e[1]) == k else None)

    def d_psi(self) -> PoissonSeries:
        """d/dpsi: z^a zb^b -> i (a - b) z^a zb^b."""
        out = {}
        for e, r, i in self.terms():
            m = e[0] - e[1]
            if m:
                out[e] = (-m * i, m * r)
        return self.ring.from_dict(out, self.shift)

    def d_action(self) -> PoissonSeries:
        """d/dI at fixed psi (the result is over I^(shift+1))."""
        out = {}
        for e, r, i in self.terms():
            p = Fraction(e[0] + e[1], 2) - self.shift
            if p:
                out[e] = (p * r, p * i)
        return self.ring.from_dict(out, self.shift + 1)

    def d_param(self, name: str) -> PoissonSeries:
        return self.d_var(2 + self.ring.params.index(name))

    def d_var(self, k: int) -> PoissonSeries:
        """d/d(variable k): 0 is z, 1 zb, 2 + j the ring's parameter j (z and zb only for a
        series without powers of 1/I, which depend on them)."""
        if k < 2 and self.shift:
            raise ValueError("d/dz of a series over a power of I")
        out = {}
        for e, r, i in self.terms():
            if e[k]:
                e2 = list(e)
                e2[k] -= 1
                out[tuple(e2)] = (e[k] * r, e[k] * i)
        return self.ring.from_dict(out, self.shift)

    def bracket(self, other: PoissonSeries, max_grade: object = None) -> PoissonSeries:
        """{self, other} = self_psi other_I - self_I other_psi, truncated at max_grade."""
        self._check(other)
        mg = None if max_grade is None else self.ring.key_floor(max_grade)
        R = self.ring
        L = R.L
        k, l = self.shift, other.shift
        # Derivatives of the second argument are reused for every component of the first.
        dz2 = {g: _deriv(c, 0) for g, c in other.comps.items()}
        dzb2 = {g: _deriv(c, 1) for g, c in other.comps.items()}
        rot2 = {g: _rot(c) for g, c in other.comps.items()} if k else {}
        act = R.action().comps[R.action_key()][0]
        out: dict[int, _Pair] = {}
        for g1, c1 in self.comps.items():
            dz1 = dzb1 = rot1 = None
            for g2, c2 in other.comps.items():
                g = g1 + g2 - L if R.M == 1 else R.joined(g1, g2, lowered=1)
                if g is None or (mg is not None and g > mg):
                    continue
                if dz1 is None:
                    dz1, dzb1 = _deriv(c1, 0), _deriv(c1, 1)
                    rot1 = _rot(c1) if l else None
                pb = _times_i(_csub(_cmul(dz1, dzb2[g2]), _cmul(dzb1, dz2[g2])))
                if k or l:
                    # {P/I^k, Q/I^l} = (I{P,Q} - k P{I,Q} + l Q{I,P}) / I^(k+l+1)
                    pb = (pb[0] * act, pb[1] * act)
                    if k:
                        t = _cmul(c1, rot2[g2])
                        pb = (pb[0] - t[0] * k, pb[1] - t[1] * k)
                    if l:
                        t = _cmul(c2, rot1)
                        pb = (pb[0] + t[0] * l, pb[1] + t[1] * l)
                if _is_zero(pb):
                    continue
                out[g] = _cadd(out[g], pb) if g in out else pb
        if R._reducers:
            out = {g: R.reduce(c) for g, c in out.items()}
        shift = k + l + 1 if (k or l) else 0
        return PoissonSeries(self.ring, out, shift)

    def lie(self, W: PoissonSeries, max_grade: object = None) -> PoissonSeries:
        """Lie derivative L_W self = {self, W}."""
        return self.bracket(W, max_grade)

    def exp_lie(self, W: PoissonSeries, max_grade: object, sign: int = 1) -> PoissonSeries:
        """exp(sign L_W) self = sum_k (sign L_W)^k self / k!, truncated at max_grade.

        W must raise the grade (every term of grade > 1), so the sum is finite."""
        mg = _frac(max_grade)
        gmin = W.min_grade()
        if gmin is None:
            return self.truncate(mg)
        if gmin <= 1:
            raise ValueError(
                f"generator has terms of grade {gmin} <= 1: exp(L_W) does not truncate"
            )
        result = self.truncate(mg)
        term = result
        k = 0
        while not term.is_zero():
            k += 1
            term = term.bracket(W, mg).scale(Fraction(sign, k))
            result = result + term
        return result

    # --- evaluation and output -------------------------------------------------------------------
    @cached_property
    def _float_terms(self) -> list[tuple[int, int, tuple[int, ...], complex]]:
        return [(e[0], e[1], e[2:], complex(float(r), float(i))) for e, r, i in self.terms()]

    def evaluate(
        self, action: float, angle: float, params: Mapping[str, float] | None = None
    ) -> complex:
        """Value at I = action, psi = angle (double precision)."""
        params = params or {}
        pv = [float(params.get(p, 0.0)) for p in self.ring.params]
        missing = [p for p in self.ring.params if p not in params]
        total = 0j
        sq = math.sqrt(action)
        for a, b, e, c in self._float_terms:
            if any(e[j] and p in missing for j, p in enumerate(self.ring.params)):
                raise ValueError(f"missing parameter values {missing}")
            v = c * sq ** (a + b) * cmath.exp(1j * (a - b) * angle)
            for ej, x in zip(e, pv, strict=True):
                if ej:
                    v *= x**ej
            total += v
        return total / action**self.shift if self.shift else total

    def evaluate_z(self, z: complex, params: Mapping[str, float] | None = None) -> complex:
        """Value at the Birkhoff point z (zb = conj z): I = |z|^2, psi = arg z."""
        return self.evaluate(abs(z) ** 2, cmath.phase(z), params)

    def to_sympy(
        self,
        action: sp.Symbol | sp.Expr,
        angle: sp.Symbol | sp.Expr,
        params: Mapping[str, sp.Expr] | None = None,
    ) -> sp.Expr:
        """Real SymPy expression in (action, angle) for a real series (I = action)."""
        import sympy as sp

        if not self.is_real():
            raise ValueError("to_sympy needs a real series")
        params = params or {}
        psyms = [params.get(p, sp.Symbol(p)) for p in self.ring.params]
        out = []
        for e, r, i in self.terms():
            a, b = e[0], e[1]
            if a < b:
                continue
            pw = sp.Rational(a + b, 2) - self.shift
            mon = action**pw * sp.Mul(*[s**k for s, k in zip(psyms, e[2:], strict=True)])
            m = a - b
            if m == 0:
                out.append(sp.Rational(r.numerator, r.denominator) * mon)
            else:
                re = 2 * sp.Rational(r.numerator, r.denominator)
                im = 2 * sp.Rational(i.numerator, i.denominator)
                out.append(mon * (re * sp.cos(m * angle) - im * sp.sin(m * angle)))
        return sp.Add(*out)

    def action_coefficients(self) -> dict[tuple[Fraction, tuple[int, ...]], Fraction]:
        """For a psi-independent real series: {(power of I, param exps): coefficient}."""
        out: dict[tuple[Fraction, tuple[int, ...]], Fraction] = {}
        for e, r, i in self.terms():
            if e[0] != e[1]:
                raise ValueError("series depends on the angle")
            if i:
                raise ValueError("series is not real")
            key = (Fraction(e[0]) - self.shift, tuple(e[2:]))
            out[key] = out.get(key, Fraction(0)) + r
        return out

    def __repr__(self) -> str:
        n = sum(len(c[0].to_dict()) + len(c[1].to_dict()) for c in self.comps.values())
        return (
            f"<PoissonSeries {n} terms, grades {[str(g) for g in self.grades]}, shift {self.shift}>"
        )


def _swap(p: flint.fmpq_mpoly) -> flint.fmpq_mpoly:
    d = p.to_dict()
    return p.context().from_dict({(e[1], e[0], *e[2:]): c for e, c in d.items()})


def _rot(c: _Pair) -> _Pair:
    """{I, Q} = i (zb Q_zb - z Q_z): the monomial z^a zb^b gets i (b - a)."""
    out_r: dict = {}
    out_i: dict = {}
    for e, v in c[0].to_dict().items():
        m = e[1] - e[0]
        if m:
            out_i[e] = v * m
    for e, v in c[1].to_dict().items():
        m = e[1] - e[0]
        if m:
            out_r[e] = -v * m
    ctx = c[0].context()
    return ctx.from_dict(out_r), ctx.from_dict(out_i)


def sum_series(items: Iterable[PoissonSeries], ring: SeriesRing) -> PoissonSeries:
    total = ring.zero()
    for s in items:
        total = total + s
    return total
