"""Lie-series normalization (averaging) of a one-degree-of-freedom Hamiltonian.

Input: a Hamiltonian series H = I + (terms of grade > 1) + constants, in the rescaled Poincare
variables of :mod:`lieavg.symbolic.series_convert` (H0 = I, frequency 1 in the time sqrt(2) t).
Orders: the order of a term is its grade minus 1 (grade = power of I plus the parameter
weights), so a generator of order n raises the grade of what it acts on by n, and "order N"
keeps everything up to grade N + 1 in the Hamiltonian and up to grade N in an observable.

Method: a sequence of Lie transforms, one per order n = n_1 < n_2 < ... <= N (each order
present in the lattice of grades). At order n the angle-dependent part h_n of the current
Hamiltonian is removed by the generator chi_n solving the homological equation
{I, chi_n} = -osc(h_n); then H <- exp(L_chi_n) H. With x the old (Poincare) variables and y the
new (mean) ones, x = flow_chi_1 o ... o flow_chi_N (y), so a function f of x reads, in y,

    f~ = exp(L_chi_N) ... exp(L_chi_1) f          (observables, Hamiltonian)
    g(y) as a function of x = exp(-L_chi_1) ... exp(-L_chi_N) g      (inverse map)

Generator choices (the paper's Remark 2):
- ``"zero_average"``: every chi_n has zero psi-average (the change of variables stays
  2pi-periodic and near the identity with no secular angle shift).
- ``"mean_angle"``: the generator keeps a psi-average, a function S(I) chosen so that the old
  angle has zero average offset from the new one, <psi_old - psi>_psi = 0 (the mean variables
  are the averages of the osculating ones). It acts as one more transform exp(L_S) after the
  chain. In one degree of freedom the normal form K~(I), the mean action and every psi-average
  are the same for both choices (the freedom is an angle shift depending on I only); the
  generator and the angle map differ.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import sympy as sp

from .cache_codec import cacheable
from .progress import report
from .series import PoissonSeries, SeriesRing
from .series_convert import to_rational_series
from .symbols import delta, theta

GENERATOR_CHOICES = ("zero_average", "mean_angle")

# The ring parameters of the gravity-gradient terms and the SymPy expressions they stand for.
GG_PARAMS = ("delta", "c2t", "s2t")
GG_PARAM_MAP: dict[sp.Expr, str] = {
    delta: "delta",
    sp.cos(2 * theta): "c2t",
    sp.sin(2 * theta): "s2t",
}


def gg_ring(delta_weight: object = 1) -> SeriesRing:
    """Ring of the gravity-gradient problem: parameters delta (weight as given), c2t, s2t."""
    w = Fraction(str(delta_weight))
    if w <= Fraction(1, 2):
        raise ValueError(
            f"delta weight {w} is too small: the term delta sqrt(I) sin psi must have grade > 1, "
            "so the weight must be > 1/2"
        )
    return SeriesRing(GG_PARAMS, {"delta": w})


def invert_rotation(f: PoissonSeries) -> PoissonSeries:
    """chi with {I, chi} = osc(f): z^a zb^b gets 1 / (i (b - a))."""

    def divided(e: tuple[int, ...], r, i):
        m = e[1] - e[0]
        return (i / m, -r / m) if m else None  # (r + i i) / (i m) = (i - i r) / m

    return f.map_terms(divided)


def _phi1(A: PoissonSeries, W: PoissonSeries, max_grade: Fraction) -> PoissonSeries:
    """sum_j L_W^j A / (j+1)!: the increment exp(L_W) psi - psi when A = {psi, W} = W_I."""
    result = A.truncate(max_grade)
    term = result
    k = 1
    while not term.is_zero():
        k += 1
        term = term.bracket(W, max_grade).scale(Fraction(1, k))
        result = result + term
    return result


@cacheable
@dataclass
class Normalization:
    """Result of :func:`normalize`: generators, normal form and the maps built from them.

    ``hamiltonian`` is the input series (truncated at grade N + 1), ``generators`` the chain
    [(order n, chi_n)], ``normal_form`` the psi-free K~(I) to grade N + 1."""

    ring: SeriesRing
    order: Fraction
    hamiltonian: PoissonSeries
    generators: list[tuple[Fraction, PoissonSeries]]
    normal_form: PoissonSeries
    choice: str = "zero_average"
    angle_generator: PoissonSeries | None = None
    _cache: dict = field(default_factory=dict, repr=False)

    def chain(self) -> list[PoissonSeries]:
        """The generators in the order they are applied to a function of the old variables."""
        gens = [w for _, w in self.generators]
        if self.angle_generator is not None and not self.angle_generator.is_zero():
            gens.append(self.angle_generator)
        return gens

    def generator(self, max_grade: object | None = None) -> PoissonSeries:
        """The single Lie-series generator W with exp(L_W) = exp(L_chi_N) ... exp(L_chi_1) on
        every function, up to grade max_grade + 1 of W (default: the order N).

        Found order by order from the coordinate map: at grade g + 1/2 the residual of z is
        {z, W_g+1} = i dW/dzb, that of zb is -i dW/dz (in (psi, I); W_J = W / sqrt 2)."""
        mg = Fraction(str(max_grade)) if max_grade is not None else self.order
        key = ("W", mg)
        if key in self._cache:
            return self._cache[key]
        R = self.ring
        z, zb = R.z(), R.zb()
        top = mg + Fraction(1, 2)
        zt, zbt = self.to_mean(z, top), self.to_mean(zb, top)
        W = R.zero()
        step = Fraction(1, R.L)
        g = 1 + step  # grade of the next piece of W
        while g <= mg + 1:
            rz = (zt - z.exp_lie(W, top)).part(g - Fraction(1, 2))
            rzb = (zbt - zb.exp_lie(W, top)).part(g - Fraction(1, 2))
            piece = {}
            # i dW/dzb = rz: z^a zb^b (b >= 1) from rz at z^a zb^(b-1)
            for e, r, i in rz.terms():
                bb = e[1] + 1
                piece[(e[0], bb, *e[2:])] = (i / bb, -r / bb)  # (r + i i) / (i bb)
            # -i dW/dz = rzb: the terms without zb (b = 0) from rzb at z^(a-1)
            for e, r, i in rzb.terms():
                if e[1] == 0:
                    aa = e[0] + 1
                    piece[(aa, 0, *e[2:])] = (-i / aa, r / aa)  # i (r + i i) / aa
            if piece:
                W = W + R.from_dict(piece)
            g += step
        self._cache[key] = W
        return W

    def to_mean(self, f: PoissonSeries, max_grade: object | None = None) -> PoissonSeries:
        """A function of the old variables (psi_bar, I_bar) written in the mean variables."""
        mg = Fraction(str(max_grade)) if max_grade is not None else self.order
        for w in self.chain():
            f = f.exp_lie(w, mg)
        return f

    def to_osculating(self, g: PoissonSeries, max_grade: object | None = None) -> PoissonSeries:
        """A function of the mean variables written in the old ones (the inverse map)."""
        mg = Fraction(str(max_grade)) if max_grade is not None else self.order
        for w in reversed(self.chain()):
            g = g.exp_lie(w, mg, sign=-1)
        return g

    def angle_offset(self, max_grade: object | None = None) -> PoissonSeries:
        """D = psi_old - psi as a series in the mean variables (may carry powers of 1/I)."""
        mg = Fraction(str(max_grade)) if max_grade is not None else self.order
        D = self.ring.zero()
        for w in self.chain():
            D = D.exp_lie(w, mg) + _phi1(w.d_action(), w, mg)
        return D

    def frequency_series(self) -> PoissonSeries:
        """dK~/dI (the frequency in the time sqrt(2) t; multiply by sqrt 2 for d/dJ)."""
        return self.normal_form.d_action().normalized()


def normalize(
    hamiltonian: sp.Expr | PoissonSeries,
    order: object,
    *,
    ring: SeriesRing | None = None,
    delta_weight: object = 1,
    param_map: Mapping[sp.Expr, str] | None = None,
    generator: str = "zero_average",
) -> Normalization:
    """Normalize a Hamiltonian to order N (kept up to grade N + 1).

    hamiltonian: a SymPy expression in (phi, Phi) (e.g. ``model.fast_hamiltonian_g()``), or a
    series. With delta (and theta) in the expression the gravity-gradient ring is used, with the
    given weight for delta; expressions without them use the parameterless ring."""
    N = Fraction(str(order))
    if N < 0:
        raise ValueError(f"order must be >= 0, got {order}")
    if generator not in GENERATOR_CHOICES:
        raise ValueError(f"generator must be one of {GENERATOR_CHOICES}, not {generator!r}")
    if isinstance(hamiltonian, PoissonSeries):
        H = hamiltonian.truncate(N + 1)
        ring = hamiltonian.ring
    else:
        expr = sp.sympify(hamiltonian)
        if ring is None:
            ring = gg_ring(delta_weight) if expr.has(delta) or expr.has(theta) else SeriesRing()
        if param_map is None:
            param_map = GG_PARAM_MAP if set(GG_PARAMS) <= set(ring.params) else {}
        H = to_rational_series(expr, ring, N + 1, param_map)
    _check_h0(H)
    gens, nf = remove_angle(H, N, lambda H, chi: H.exp_lie(chi, N + 1))
    result = Normalization(ring, N, H, gens, nf, generator)
    if generator == "mean_angle":
        result.angle_generator = _mean_angle_generator(result)
    return result


def remove_angle(
    H: PoissonSeries,
    N: Fraction,
    transform: Callable[[PoissonSeries, PoissonSeries], PoissonSeries],
    passes: int = 1,
) -> tuple[list[tuple[Fraction, PoissonSeries]], PoissonSeries]:
    """The chain of generators [(order n, chi)] and the normal form of H to grade N + 1.

    For each order present, n_1 < n_2 < ... <= N, the angle-dependent part at grade n + 1 is
    removed by chi solving {I, chi} = -osc, and H <- transform(H, chi). ``passes`` > 1 solves
    again at the same grade for what the transform leaves there (the slowly varying form)."""
    gens: list[tuple[Fraction, PoissonSeries]] = []
    last = Fraction(0)
    while True:
        cand = [g - 1 for g in H.grades if last < g - 1 <= N]
        if not cand:
            break
        n = last = min(cand)
        report("normal form (order)", float(n), float(N))
        for _ in range(passes):
            osc = H.part(n + 1).oscillating()
            if osc.is_zero():
                break
            chi = invert_rotation(-osc)
            gens.append((n, chi))
            H = transform(H, chi)
    report("normal form (order)", float(N), float(N))
    nf = H.average()
    if not (H - nf).truncate(N + 1).is_zero():
        raise RuntimeError("internal: the normal form still depends on the angle")
    return gens, nf


def _check_h0(H: PoissonSeries) -> None:
    """The grade <= 1 part must be I plus constants (H0 = I, frequency 1)."""
    low = H.ring.zero()
    for g in H.grades:
        if g <= 1:
            low = low + H.part(g)
    rest = low - H.ring.action()
    for e, _, _ in rest.terms():
        if e[0] or e[1]:
            raise ValueError(
                "the Hamiltonian's part of grade <= 1 must be I (+ constants) in the rescaled "
                f"Poincare variables; found the term z^{e[0]} zb^{e[1]} params^{e[2:]}"
            )


def _mean_angle_generator(nf: Normalization) -> PoissonSeries:
    """S(I) with S'(I) = -<psi_old - psi>, so that the angle offset has zero average."""
    D = nf.angle_offset(nf.order).average()
    terms = {}
    for (p, pexp), c in D.action_coefficients().items():
        if c == 0:
            continue
        if p == -1:
            raise NotImplementedError("angle offset has an I^-1 term: S would need log I")
        terms[(p + 1, 0, "cos", pexp)] = -c / (p + 1)
    return nf.ring.from_real_terms(terms).normalized() if terms else nf.ring.zero()


def coefficients_in_J(
    series: PoissonSeries, param_symbols: Sequence[sp.Expr] | None = None
) -> dict[sp.Rational, sp.Expr]:
    """A psi-independent series in I written as sum_k coefficient_k J^k with I = sqrt(2) J:
    {k: exact SymPy coefficient} (parameters as the given symbols)."""
    ps = (
        list(param_symbols)
        if param_symbols is not None
        else [sp.Symbol(p) for p in series.ring.params]
    )
    out: dict[sp.Rational, sp.Expr] = {}
    for (p, pexp), c in series.action_coefficients().items():
        k = sp.Rational(p.numerator, p.denominator)
        val = sp.Rational(c.numerator, c.denominator) * sp.sqrt(2) ** k
        val *= sp.Mul(*[s**e for s, e in zip(ps, pexp, strict=True)])
        out[k] = out.get(k, 0) + val
    return {k: v for k, v in sorted(out.items()) if v != 0}
