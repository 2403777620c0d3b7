"""Normal forms with a forcing angle: Poisson series in (psi, I) and a second angle M.

A forced series is f = sum_m f_m(z, zb) e^(i m M), |m| <= F (the Fourier order), each f_m a
`PoissonSeries` of one ring (complex coefficients; f is real when f_-m = conj f_m). M advances
at the constant rate nu in the engine's time (the forcing's frequency over the linear one), so
in the extended phase space (psi, I; M, T) the unperturbed Hamiltonian is H0 = I + nu T, and

    {H0, c z^a zb^b e^(i m M)} = -i ((a - b) + m nu) c z^a zb^b e^(i m M).

A generator chi carries no T, so on every function without T its Lie derivative is the (psi, I)
bracket, harmonic by harmonic (M is a parameter of it); on H0 it adds -nu d chi/dM. Products and
brackets form no harmonic above F and no term above the grade kept.

The resonance module is the lattice of angle vectors (a - b, m) kept in the normal form:
``None`` keeps (0, 0) only (the non-resonant form, free of both angles), ``(k, l)`` keeps the
multiples of (k, -l), the terms in the resonant angle phi = k psi - l M (k near l nu in the
engine's time: k omega0 near l Omega).
Every other term is removed by the homological equation, dividing by i ((a - b) + m nu).
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction

import sympy as sp

from .cache_codec import cacheable
from .progress import report
from .series import PoissonSeries, SeriesRing

Resonance = tuple[int, int] | None


class CommensurabilityError(ValueError):
    """An exact commensurability n + m nu = 0 outside the module: the angle vector (n, m) has
    no divisor, so its resonance must be kept."""

    def __init__(self, n: int, m: int) -> None:
        super().__init__(
            f"exact commensurability at the angle vector ({n}, {m}): put it in the resonance module"
        )
        g = math.gcd(n, m)
        self.resonance = (abs(n) // g, abs(m) // g)


def check_resonance(resonance: object) -> Resonance:
    """(k, l) with k >= 1, l >= 1 coprime, or None."""
    if resonance is None:
        return None
    try:
        if any(isinstance(x, bool) for x in resonance):  # type: ignore[union-attr]
            raise TypeError
        k, l = (int(x) for x in resonance)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise ValueError(f"resonance must be (k, l) or None, not {resonance!r}") from None
    if (k, l) != tuple(resonance) or k < 1 or l < 1 or math.gcd(k, l) != 1:  # type: ignore[arg-type]
        raise ValueError(f"resonance (k, l) needs coprime integers k, l >= 1, not {resonance!r}")
    return k, l


def kept(n: int, m: int, resonance: Resonance) -> bool:
    """Whether the angle vector (n, m) = (a - b, m) is in the module."""
    if resonance is None:
        return n == 0 and m == 0
    k, l = resonance
    return n * l + m * k == 0


@cacheable
@dataclass(eq=False)
class ForcedSeries:
    """sum over m of comps[m] e^(i m M), |m| <= fourier_order (module docstring)."""

    ring: SeriesRing
    fourier_order: int
    comps: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.comps = {m: s for m, s in self.comps.items()
                      if abs(m) <= self.fourier_order and not s.is_zero()}  # fmt: skip

    def _new(self, comps: dict) -> ForcedSeries:
        return ForcedSeries(self.ring, self.fourier_order, comps)

    @classmethod
    def constant_in_M(cls, series: PoissonSeries, fourier_order: int) -> ForcedSeries:
        return cls(series.ring, fourier_order, {0: series})

    def is_zero(self) -> bool:
        return not self.comps

    def __add__(self, other: ForcedSeries) -> ForcedSeries:
        out = dict(self.comps)
        for m, s in other.comps.items():
            out[m] = out[m] + s if m in out else s
        return self._new(out)

    def __neg__(self) -> ForcedSeries:
        return self._new({m: -s for m, s in self.comps.items()})

    def __sub__(self, other: ForcedSeries) -> ForcedSeries:
        return self + (-other)

    def scale(self, c: object) -> ForcedSeries:
        return self._new({m: s.scale(c) for m, s in self.comps.items()})

    def d_M(self) -> ForcedSeries:
        """d/dM: the harmonic m gets i m."""
        return self._new({m: s.scale((0, m)) for m, s in self.comps.items() if m})

    def times_harmonic(self, j: int, sine: bool = False) -> ForcedSeries:
        """Times cos(j M), or sin(j M): e^(i m M) goes to (e^(i (m + j) M) + e^(i (m - j) M)) / 2,
        or to (e^(i (m + j) M) - e^(i (m - j) M)) / (2 i); no harmonic above F."""
        if j == 0:
            return self._new({}) if sine else self
        half = Fraction(1, 2)
        up, down = ((0, -half), (0, half)) if sine else (half, half)
        out: dict = {}
        for m, s in self.comps.items():
            for shifted, c in ((m + j, up), (m - j, down)):
                t = s.scale(c)
                out[shifted] = out[shifted] + t if shifted in out else t
        return self._new(out)

    def truncate(self, max_grade: object) -> ForcedSeries:
        return self._new({m: s.truncate(max_grade) for m, s in self.comps.items()})

    def part(self, grade: object) -> ForcedSeries:
        return self._new({m: s.part(grade) for m, s in self.comps.items()})

    @property
    def grades(self) -> list[Fraction]:
        return sorted({g for s in self.comps.values() for g in s.grades})

    def min_grade(self) -> Fraction | None:
        gs = self.grades
        return gs[0] if gs else None

    def _convolve(self, other: ForcedSeries, product) -> ForcedSeries:
        """sum over m1, m2 of product(f_m1, g_m2) e^(i (m1 + m2) M), no harmonic above F."""
        out: dict = {}
        for m1, s1 in self.comps.items():
            for m2, s2 in other.comps.items():
                m = m1 + m2
                if abs(m) <= self.fourier_order:
                    p = product(s1, s2)
                    out[m] = out[m] + p if m in out else p
        return self._new(out)

    def mul(self, other: ForcedSeries, max_grade: object = None) -> ForcedSeries:
        return self._convolve(other, lambda a, b: a.mul(b, max_grade))

    def bracket(self, other: ForcedSeries, max_grade: object = None) -> ForcedSeries:
        """The (psi, I) bracket, harmonic by harmonic (neither side carries T)."""
        return self._convolve(other, lambda a, b: a.bracket(b, max_grade))

    def exp_lie(self, W: ForcedSeries, max_grade: object, sign: int = 1) -> ForcedSeries:
        """exp(sign L_W) self, truncated at max_grade (W of grade > 1, no T)."""
        gmin = W.min_grade()
        if gmin is None:
            return self.truncate(max_grade)
        if gmin <= 1:
            raise ValueError(f"generator has terms of grade {gmin} <= 1")
        result = term = self.truncate(max_grade)
        k = 0
        while not term.is_zero():
            k += 1
            term = term.bracket(W, max_grade).scale(Fraction(sign, k))
            result = result + term
        return result

    def split(self, resonance: Resonance) -> tuple[ForcedSeries, ForcedSeries]:
        """(the terms in the module, the rest)."""
        keep: dict = {}
        rest: dict = {}
        for m, s in self.comps.items():
            a, b = {}, {}
            for e, r, i in s.terms():
                (a if kept(e[0] - e[1], m, resonance) else b)[e] = (r, i)
            if a:
                keep[m] = self.ring.from_dict(a, s.shift)
            if b:
                rest[m] = self.ring.from_dict(b, s.shift)
        return self._new(keep), self._new(rest)

    def evaluate(self, action: float, angle: float, M: float, params: Mapping | None = None):
        """Value at I = action, psi = angle, M (double precision)."""
        return sum(s.evaluate(action, angle, params) * cmath.exp(1j * m * M)
                   for m, s in self.comps.items())  # fmt: skip

    def evaluate_z(self, z: complex, M: float, params: Mapping | None = None) -> complex:
        return self.evaluate(abs(z) ** 2, cmath.phase(z), M, params)

    def terms(self):
        """(m, exponents, real, imag) of every monomial."""
        for m in sorted(self.comps):
            for e, r, i in self.comps[m].terms():
                yield m, e, r, i


def invert_forced(h: ForcedSeries, nu: Fraction) -> ForcedSeries:
    """chi with {H0, chi} = -h: the monomial of angle vector (n, m) gets 1 / (i (n + m nu))."""
    out: dict = {}
    for m, s in h.comps.items():
        terms = {}
        for e, r, i in s.terms():
            d = (e[0] - e[1]) + m * nu
            if d == 0:
                raise CommensurabilityError(e[0] - e[1], m)
            terms[e] = (i / d, -r / d)  # (r + i i) / (i d)
        out[m] = h.ring.from_dict(terms, s.shift)
    return h._new(out)


def transform_hamiltonian(H: ForcedSeries, chi: ForcedSeries, nu: Fraction, top: Fraction):
    """exp(L_chi) (H + nu T) - nu T: the series part exp(L_chi) H plus what the flow does to
    nu T, sum_k L_chi^(k-1) (-nu chi_M) / k!."""
    out = H.exp_lie(chi, top)
    G = chi.d_M().scale(-nu).truncate(top)
    term, k = G, 1
    while not term.is_zero():
        out = out + term
        k += 1
        term = term.bracket(chi, top).scale(Fraction(1, k))
    return out


@cacheable
@dataclass(eq=False)
class ForcedNormalization:
    """The chain of generators [(order, chi)] and the normal form (the Hamiltonian's terms in
    the module) of a forced Hamiltonian, to order N (grade N + 1)."""

    ring: SeriesRing
    order: Fraction
    nu: Fraction
    fourier_order: int
    resonance: tuple | None
    hamiltonian: ForcedSeries
    generators: list
    normal_form: ForcedSeries

    def chain(self) -> list[ForcedSeries]:
        return [w for _, w in self.generators]

    def to_mean(self, f: ForcedSeries, max_grade: object | None = None) -> ForcedSeries:
        """A function of the old variables (and M) written in the mean ones."""
        mg = self.order if max_grade is None else Fraction(str(max_grade))
        for w in self.chain():
            f = f.exp_lie(w, mg)
        return f

    def to_osculating(self, g: ForcedSeries, max_grade: object | None = None) -> ForcedSeries:
        """A function of the mean variables (and M) written in the old ones."""
        mg = self.order if max_grade is None else Fraction(str(max_grade))
        for w in reversed(self.chain()):
            g = g.exp_lie(w, mg, sign=-1)
        return g

    def lift(self, s: PoissonSeries) -> ForcedSeries:
        return ForcedSeries.constant_in_M(s, self.fourier_order)


def normalize_forced(
    H: ForcedSeries, order: object, nu: object, resonance: Resonance = None
) -> ForcedNormalization:
    """Normalize H (grade <= 1 part I + constants, every other term of grade > 1) to order N:
    at each order n present, the terms of grade n + 1 outside the module are removed."""
    N = Fraction(str(order))
    nu = Fraction(nu)  # type: ignore[arg-type]
    if nu <= 0:
        raise ValueError(f"the forcing frequency ratio must be > 0, not {nu}")
    resonance = check_resonance(resonance)
    H = H_in = H.truncate(N + 1)
    low = [g for g in H.grades if g <= 1]
    for g in low:
        rest = H.part(g) - ForcedSeries.constant_in_M(
            H.ring.action() if g == 1 else H.ring.zero(), H.fourier_order
        )
        for m, e, _, _ in rest.terms():
            if m or e[0] or e[1]:
                raise ValueError(
                    f"the forced Hamiltonian has the term z^{e[0]} zb^{e[1]} e^(i {m} M) at grade "
                    f"{g} <= 1: the forcing's terms must be of grade > 1 (a perturbation)"
                )
    gens: list = []
    last = Fraction(0)
    while True:
        cand = [g - 1 for g in H.grades if last < g - 1 <= N]
        if not cand:
            break
        n = last = min(cand)
        report("normal form (order)", float(n), float(N))
        _, removed = H.part(n + 1).split(resonance)
        if removed.is_zero():
            continue
        chi = invert_forced(removed, nu)
        gens.append((n, chi))
        H = transform_hamiltonian(H, chi, nu, N + 1)
    report("normal form (order)", float(N), float(N))
    nf, rest = H.split(resonance)
    if not rest.truncate(N + 1).is_zero():
        raise RuntimeError("internal: the forced normal form keeps a term outside the module")
    return ForcedNormalization(
        H.ring, N, nu, H.fourier_order, resonance, H_in, gens, nf.truncate(N + 1)
    )


def fourier_in(expr: sp.Expr, M: sp.Symbol, what: str = "the Hamiltonian"
               ) -> dict[int, tuple[sp.Expr, sp.Expr]]:  # fmt: skip
    """{j: (A_j, B_j)} with expr = sum_j A_j cos(j M) + B_j sin(j M) (B_0 = 0), for an expr
    in which M enters only through cos and sin of integer multiples of it (plus a phase);
    ``what`` names the expression in the errors."""
    W = sp.Dummy("W")

    def harmonic(f: sp.Expr) -> sp.Expr:
        arg = sp.expand(f.args[0])
        j = arg.coeff(M)
        rest = sp.expand(arg - j * M)
        if not j.is_Integer or rest.has(M):
            raise ValueError(
                f"{what} must be 2 pi-periodic in the forcing angle {M.name} "
                f"(cos and sin of integer multiples of it); found {f}"
            )
        c = (W**j + W ** (-j)) / 2
        s = (W**j - W ** (-j)) / (2 * sp.I)
        if isinstance(f, sp.cos):
            return c * sp.cos(rest) - s * sp.sin(rest)
        return s * sp.cos(rest) + c * sp.sin(rest)

    e = sp.expand(sp.sympify(expr)).replace(
        lambda x: isinstance(x, (sp.cos, sp.sin)) and x.has(M), harmonic
    )
    e = sp.expand(e)
    if e.has(M):
        raise ValueError(
            f"{what} depends on the forcing angle {M.name} other than through cos and "
            "sin of integer multiples of it"
        )
    coeffs: dict[int, sp.Expr] = {}
    for t in sp.Add.make_args(e):
        powers = [f for f in sp.Mul.make_args(t) if f.has(W)]
        j = 0
        for f in powers:
            b, x = f.as_base_exp()
            if b != W or not x.is_Integer:
                raise ValueError(f"internal: a harmonic term {t} of {M.name}")
            j += int(x)
        coeffs[j] = coeffs.get(j, 0) + t.xreplace({W: 1})
    out: dict[int, tuple[sp.Expr, sp.Expr]] = {}
    for j in sorted({abs(k) for k in coeffs}):
        cp, cm = coeffs.get(j, 0), coeffs.get(-j, 0)
        if j == 0:
            out[0] = (sp.expand(cp), sp.S.Zero)
        else:
            out[j] = (sp.expand(cp + cm), sp.expand(sp.I * (cp - cm)))
    return out
