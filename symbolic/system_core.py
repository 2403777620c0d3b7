"""The ring and the Taylor route of a System's normalization: the constants, names and
errors the System modules share, the ring variables that carry non-rational coefficients
(`_Bases`), and `_Core`, the normalization built once per system and order (the route is
described in `system`'s module docstring)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

import sympy as sp
from gmpy2 import mpq

from .cache_codec import cacheable
from .lie import Normalization, normalize
from .model import OdeModel
from .series import PoissonSeries, SeriesRing, _fmpq
from .series_convert import (
    _birkhoff_monomials,
    _lc_add,
    _lc_from_expr,
    _taylor_lc,
    birkhoff_terms,
)

# the averaging orders a System takes (the series' cost grows fast beyond)
MAX_AVERAGING_ORDER = 40
# ring variables above which the parameters are given their values and the irrational numbers
# become rationals before the normalization (the series' cost grows with the variables)
MAX_SYMBOLIC_ATOMS = 4
# names the models built from a System use for their own symbols
RESERVED_NAMES = ("J", "psi", "t")
# angles of the trapezoidal rule of `Averaged.average`
AVERAGE_NODES = 512
TIME = sp.Symbol("t", real=True)
J = sp.Symbol("J", real=True)
PSI = sp.Symbol("psi", real=True)
_Q, _P = sp.symbols("_lieavg_Q _lieavg_P", real=True)
# significant digits of the rational that stands for an irrational number (cos(2/5), sqrt 13)
# where the series cannot carry it as a ring variable
RATIONAL_DIGITS = 30
# rounds of the ring's closure under d/dt in the slow states' own derivatives, after which the
# functions of them become slow quantities with derivatives of their own (`_Core._closed_bases`)
CLOSURE_ROUNDS = 2


class SystemDefinitionError(ValueError):
    """A System that cannot be averaged as declared (a one-line message naming the problem)."""


def _exact(expr: object) -> sp.Expr:
    """sympify with floats read as the exact decimals they print as."""
    e = sp.sympify(expr)
    if e.has(sp.Float):
        e = e.xreplace({f: sp.Rational(str(f)) for f in e.atoms(sp.Float)})
    return e


def _expandable(expr: sp.Expr) -> sp.Expr:
    """expr with tan, the hyperbolic functions and sec/csc written in sin, cos and exp (what
    the Taylor expansion of `series_convert` takes)."""
    e = expr.replace(
        lambda f: isinstance(f, sp.tan), lambda f: sp.sin(f.args[0]) / sp.cos(f.args[0])
    )
    e = e.replace(lambda f: isinstance(f, sp.cot), lambda f: sp.cos(f.args[0]) / sp.sin(f.args[0]))
    e = e.replace(lambda f: isinstance(f, sp.sec), lambda f: 1 / sp.cos(f.args[0]))
    e = e.replace(lambda f: isinstance(f, sp.csc), lambda f: 1 / sp.sin(f.args[0]))
    hyper = (sp.sinh, sp.cosh, sp.tanh)
    return e.replace(lambda f: isinstance(f, hyper), lambda f: f.rewrite(sp.exp))


# ---------------------------------------------------------------------------------------------
# Non-rational coefficients as ring variables


def _atoms(poly: dict, above: int = 2) -> list[sp.Expr]:
    """The non-rational coefficient atoms of the terms of degree > ``above`` of a Taylor
    polynomial."""
    return [a for (i, j), lc in poly.items() if i + j > above for a in lc if a != 1]


def _rational(x: sp.Expr) -> sp.Rational:
    """The rational that stands for an irrational number, to RATIONAL_DIGITS digits."""
    if x.is_Rational:
        return x
    v = sp.N(x, RATIONAL_DIGITS)
    if not v.is_real:
        raise SystemDefinitionError(f"the coefficient {x} is not real")
    return sp.Rational(v)


def _factors(atom: sp.Expr) -> list[tuple[sp.Expr, sp.Rational]]:
    """atom as a product of powers base^e with rational e (a power with another exponent is
    one base)."""
    out = []
    for b, e in atom.as_powers_dict().items():
        e = sp.sympify(e)
        if e.is_Rational:
            out.append((b, sp.Rational(e)))
        else:
            out.append((b**e, sp.Integer(1)))
    return out


class _Bases:
    """The ring variables of the non-rational coefficient atoms: one per base and sign, the
    power base^(+-g) with g the largest rational of which every exponent of that base is a
    multiple, so that every atom of the Hamiltonian is a monomial in them."""

    def __init__(self, atoms: Iterable[sp.Expr]) -> None:
        exps: dict[sp.Expr, list[sp.Rational]] = {}
        for a in atoms:
            for b, e in _factors(a):
                exps.setdefault(b, []).append(e)
        self.index: dict[tuple[sp.Expr, int], tuple[int, sp.Rational]] = {}
        self.exprs: list[sp.Expr] = []  # the SymPy value of each ring variable
        for b in sorted(exps, key=sp.default_sort_key):
            es = exps[b]
            g = sp.Rational(math.gcd(*[abs(e.p) for e in es]), math.lcm(*[e.q for e in es]))
            for sign in (1, -1):
                if any(e * sign > 0 for e in es):
                    self.index[(b, sign)] = (len(self.exprs), g)
                    self.exprs.append(b ** (sign * g))

    def index_list(self) -> list:
        """[(base, sign, slot, g)]: what `from_index` rebuilds the variables from."""
        return [[b, sign, slot, g] for (b, sign), (slot, g) in self.index.items()]

    @classmethod
    def from_index(cls, rows: list) -> _Bases:
        out = cls(())
        for b, sign, slot, g in sorted(rows, key=lambda r: int(r[2])):
            out.index[(b, int(sign))] = (int(slot), sp.Rational(g))
            out.exprs.append(b ** (int(sign) * sp.Rational(g)))
        return out

    def split(self, atom: sp.Expr) -> tuple[tuple[int, ...], sp.Expr]:
        """(exponents of the ring variables, the SymPy factor left over) of one atom."""
        e = [0] * len(self.exprs)
        rest = sp.Integer(1)
        for b, x in _factors(atom):
            slot = self.index.get((b, 1 if x > 0 else -1))
            k = None if slot is None else abs(x) / slot[1]
            if slot is not None and k.is_Integer:
                e[slot[0]] += int(k)
            else:
                rest *= b**x
        return tuple(e), rest


# ---------------------------------------------------------------------------------------------
# The averaged system


@cacheable
@dataclass
class CoreData:
    """What the disk cache keeps of a normalization: the series, the ring variables (as
    `_Bases.index_list` rows), whether the numbers were made rationals and whether the
    parameters were given their values."""

    normalization: Normalization
    index: list
    rationalized: bool
    substitute: bool = False
    # [(u, [names of d^k u / dtau^k])]: the slow quantities of `_Core._closed_bases`
    quantities: list = field(default_factory=list)


class _Core:
    """The normalization of a System to order N and what it is built on (the linear map,
    the ring variables): built once, shared by the `Averaged` views."""

    def __init__(self, system, order: int, values: Mapping[str, float], eps_order: int = 0) -> None:
        self.system = system
        self.order = order
        self.eps_order = eps_order
        # d^k z / dtau^k (tau = omega0 t, the engine's time) of the slow states the fast
        # motion depends on: ring variables of eps order k
        # (those that vanish along the slow rates, as beyond the frozen end of a chain of
        # states, are left out: each would be a ring variable of value 0)
        vanishing = self._vanishing_derivatives(system, eps_order)
        self.Z = {(z, k): sp.Symbol(f"_lieavg_{z.name}_d{k}", real=True)
                  for z in system.adiabatic_states() for k in range(1, eps_order + 1)
                  if (z, k) not in vanishing}  # fmt: skip
        self._values = dict(values)
        # None: the ring closes in the slow states' derivatives Z; a dict {u: [d^k u/dtau^k]}:
        # the functions u of the slow states with opaque derivatives (`_closed_bases`)
        self.quantities: dict[sp.Expr, list[sp.Symbol]] | None = None
        self.substituted: dict[sp.Symbol, sp.Rational] = {}
        self.memo: dict = {}
        self._build()

    @staticmethod
    def _vanishing_derivatives(system, eps_order: int) -> set:
        """{(z, k)}: the d^k z/dtau^k that are 0 along the slow rates by construction (z's
        rate is 0, or its derivatives reach only states whose rates are): the test is the
        expression's own zero, not an expansion, which for an orbit's rates is long."""
        rate = dict(zip(system.slow, system.drift, strict=True))
        moving = system.adiabatic_states()
        out = set()
        for z in moving:
            e = rate[z]
            for k in range(1, eps_order + 1):
                if e == 0:
                    out |= {(z, m) for m in range(k, eps_order + 1)}
                    break
                if k < eps_order:  # (the last one's derivative is not needed)
                    e = sp.Add(*[sp.diff(e, w) * rate[w] for w in moving])
        return out

    def _z(self, z: sp.Symbol, k: int) -> sp.Expr:
        """The ring variable d^k z/dtau^k (0 where it vanishes or k is beyond the eps order)."""
        return self.Z.get((z, k), sp.S.Zero)

    # --- construction ------------------------------------------------------------------------
    def _map(self) -> dict[sp.Symbol, sp.Expr]:
        lam, beta = self.lam, self.beta
        return {
            self.system.q: self.q0 + lam * _Q,
            self.system.p: self.p0 + _P / lam - beta * lam * _Q,
        }

    def _subs(self, expr: sp.Expr) -> sp.Expr:
        return expr.xreplace(self.substituted) if self.substituted else expr

    def _taylor(self, expr: sp.Expr, degree: int) -> dict:
        e = _expandable(self._subs(expr)).xreplace(self._map())
        poly = _taylor_lc(e, degree, _Q, _P)
        if not self.rationalized:
            return poly
        out = {}
        for k, lc in poly.items():  # numbers without symbols become rationals
            new: dict = {}
            for atom, r in lc.items():
                if atom != 1 and not atom.free_symbols:
                    x = _rational(atom)
                    r = r * mpq(int(x.p), int(x.q))
                    atom = sp.Integer(1)
                new[atom] = new.get(atom, 0) + r
            out[k] = {a: c for a, c in new.items() if c != 0}
        return out

    # the three ways to build, cheapest last: exact; the numbers (no symbol) as rationals; the
    # parameters' values substituted too
    MODES = ((False, False), (True, False), (True, True))

    def _setup(self, rationalized: bool, substitute: bool = False) -> None:
        """The linear map's constants; with ``rationalized`` the numbers among the constants
        and coefficients become rationals, with ``substitute`` the parameters get their
        values first."""
        s = self.system
        self.rationalized, self.substitute = rationalized, substitute
        by_name = {p.name: p for p in s.parameters}
        # a perturbation keeps its symbol: its powers count in the grade
        self.substituted = {by_name[k]: sp.Rational(repr(v)) for k, v in self._values.items()
                            if k in by_name and by_name[k] not in s.perturbation
                            } if substitute else {}  # fmt: skip
        lam, beta = s._linear
        consts = [sp.simplify(self._subs(e)) for e in (s.omega0, lam, beta)]
        if rationalized:
            consts = [_rational(e) if not (e.free_symbols or e.is_Rational) else e for e in consts]
        self.omega0, self.lam, self.beta = consts
        self.q0, self.p0 = self._subs(s.q0), self._subs(s.p0)
        self.H0 = sp.simplify(self._subs(s._at_equilibrium(self._fast_hamiltonian())))

    def _moving_map_terms(self) -> sp.Expr:
        """2 R / omega0 in (Q, P): what the slow states' motion adds to H_e through the
        time-dependent linear map (q0, p0, lam, beta of z), R = -(q0'/lam) P + lam (p0' +
        beta q0') Q - (lam'/lam) Q P - lam^2 beta' Q^2 / 2 with ' = d/dt = omega0 d/dtau."""
        lam, beta = self.lam, self.beta
        out = sp.S.Zero
        for z in self.system.adiabatic_states():
            dq0, dp0, dlam, dbeta = (sp.diff(e, z) for e in (self.q0, self.p0, lam, beta))
            r = (-dq0 / lam * _P + lam * (dp0 + beta * dq0) * _Q - dlam / lam * _Q * _P
                 - lam**2 * dbeta * _Q**2 / 2)  # fmt: skip
            out += 2 * self._z(z, 1) * r
        return out

    def _frozen_and_moving(self, degree: int) -> tuple[dict, dict]:
        """Taylor polynomials of H_e (the frozen Hamiltonian, its perturbation's terms of
        degree 1 and 2 left out) and of the terms of degree 1 and 2 that are small: those of
        the perturbation and of the moving map."""
        s = self.system
        frozen = self._taylor(2 * self._fast_hamiltonian() / self.omega0, degree)
        moving = self._taylor(self._moving_map_terms(), 2) if self.Z else {}
        if s.perturbation:
            quad = self._taylor(2 * s.unperturbed(s.hamiltonian) / self.omega0, 2)
            for k in [k for k in frozen if 1 <= sum(k) <= 2]:
                small = _lc_add(frozen.pop(k), quad.get(k, {}), -1)
                moving[k] = _lc_add(moving.get(k, {}), small)
            for k, v in quad.items():
                if 1 <= sum(k) <= 2:
                    frozen[k] = v
        return frozen, {k: v for k, v in moving.items() if v}

    def _cheap_enough(self, degree: int) -> tuple[bool, dict, dict]:
        """Whether this mode's ring is small enough (at most MAX_SYMBOLIC_ATOMS variables
        besides the slow derivatives, of which at most one a number: two independent roots
        such as sqrt 10 and 71^(1/4), whose relations the ring does not know, made order 20
        take 125 s instead of seconds), and the Taylor polynomials of `_frozen_and_moving`."""
        poly, moving = self._frozen_and_moving(degree)
        extra = [a for p in self._extra_polys(degree).values() for a in _atoms(p, 0)]
        exprs = [e for e in _Bases(_atoms(poly) + _atoms(moving, 0) + extra).exprs
                 if not e.free_symbols & set(self.Z.values())]  # fmt: skip
        numbers = sum(1 for e in exprs if not sp.sympify(e).free_symbols)
        return len(exprs) <= MAX_SYMBOLIC_ATOMS and numbers <= 1, poly, moving

    def _build(self) -> None:
        from .derived_cache import cached_result

        s, N = self.system, self.order
        # the mode chosen on a short expansion: the long one is cheap in numbers and can be
        # slow in symbols
        for mode in self.MODES:
            self._setup(*mode)
            if self._cheap_enough(min(4, 2 * N + 2))[0]:
                break
        subst = tuple(sorted((k.name, str(v)) for k, v in self.substituted.items()))
        key = (s.identity(), N, subst, self.rationalized)
        if self.eps_order:  # the slow rates too (K = 0 keeps its earlier key)
            key += (self.eps_order, tuple(map(sp.srepr, s.drift)))
        key += self._key_extra()
        self.cache_key = key
        data = cached_result("system.core", key, self._compute)
        self._setup(data.rationalized, data.substitute)
        self.lattice = _Bases.from_index(data.index)
        if data.quantities:
            self.quantities = {u: [sp.Symbol(n, real=True) for n in names]
                               for u, names in data.quantities}  # fmt: skip
        rates = self._rates()
        # each ring variable's value (a slow derivative: along the slow rates)
        exprs = [sp.sympify(e) for e in self.lattice.exprs]
        if self.quantities:
            exprs = [self._compacts.get(e, e) for e in exprs]
        self.var_exprs = [e.xreplace(rates) for e in exprs]
        self.normalization: Normalization = data.normalization
        self.ring = self.normalization.ring

    def _compute(self) -> CoreData:
        N, K = self.order, self.eps_order
        mode = (self.rationalized, self.substitute)
        ok, poly, moving = self._cheap_enough(2 * N + 2)
        for later in self.MODES[self.MODES.index(mode) + 1 :]:
            if ok:
                break
            self._setup(*later)  # the long expansion needs more than the short one showed
            ok, poly, moving = self._cheap_enough(2 * N + 2)
        self._check_quadratic(poly)
        extra = self._extra_polys(2 * N + 2)
        bases = self._closed_bases(_atoms(poly) + _atoms(moving, 0) +
                                   [a for p in extra.values() for a in _atoms(p, 0)])  # fmt: skip
        self.lattice = bases
        names = tuple(f"a{k}" for k in range(len(bases.exprs)))
        degrees = tuple(self._eps_degree(e) for e in bases.exprs)
        weights = self._weights(bases)
        eps = {n: d for n, d in zip(names, degrees, strict=True) if d}
        self.ring = SeriesRing(names, {n: w for n, w in zip(names, weights, strict=True) if w},
                               eps, K if eps else None, _relations(names, bases.exprs))  # fmt: skip
        terms = {k: v for k, v in poly.items() if sum(k) > 2}
        for k, v in moving.items():
            terms[k] = {**terms.get(k, {})}
            for atom, c in v.items():
                terms[k][atom] = terms[k].get(atom, 0) + c
        H = self.ring.action()
        for c, series in self._series(terms):
            if c != 1:
                raise AssertionError("internal: a Hamiltonian atom outside the ring")
            H = H + series
        nf = self._normalize(H, bases, degrees, extra)
        quantities = [[u, [d.name for d in ds]] for u, ds in (self.quantities or {}).items()]
        return CoreData(nf, bases.index_list(), self.rationalized, self.substitute, quantities)

    def _normalize(self, H: PoissonSeries, bases: _Bases, degrees: tuple, extra: dict):
        if self.eps_order:
            from .adiabatic import normalize_slow

            return normalize_slow(H, self.order, self.eps_order, self._images(bases), degrees)
        return normalize(H, self.order)

    def _fast_hamiltonian(self) -> sp.Expr:
        """The Hamiltonian whose Taylor polynomial `_frozen_and_moving` splits."""
        return self.system.hamiltonian

    def _extra_polys(self, degree: int) -> dict:
        """More Taylor polynomials whose atoms the ring must hold (a forcing's harmonics)."""
        return {}

    def _key_extra(self) -> tuple:
        return ()

    def _map_moves(self) -> bool:
        moving = set(self.system.adiabatic_states())
        return bool(self.Z) and any(sp.sympify(e).free_symbols & moving
                                    for e in (self.q0, self.p0, self.lam, self.beta))  # fmt: skip

    def _weights(self, bases: _Bases) -> list[Fraction]:
        """Each ring variable's grade weight: a perturbation's power (its weight times the
        power), a slow derivative's (that of the state it differentiates, plus k for
        d^k z/dtau^k where the linear map moves: its terms of degree 1 and 2 in Q, P then
        start above grade 1)."""
        pert = self.system.perturbation
        by_sym = {sym: (z, k) for (z, k), sym in self.Z.items()}
        by_sym |= {d: (None, k) for ds in (self.quantities or {}).values()
                   for k, d in enumerate(ds, 1)}  # fmt: skip
        moves = self._map_moves()
        out = []
        for (b, sign), (_, g) in sorted(bases.index.items(), key=lambda kv: kv[1][0]):
            if b in pert:
                if sign < 0:
                    raise SystemDefinitionError(
                        f"H is not analytic in the perturbation {b.name} (a negative power)"
                    )
                out.append(Fraction(int(g.p), int(g.q)) * pert[b])
            elif b in by_sym:
                z, k = by_sym[b]
                out.append(pert.get(z, Fraction(0)) + (k if moves else 0))
            else:
                out.append(Fraction(0))
        return out

    # --- slow derivatives (eps_order > 0) ------------------------------------------------------
    def _eps_degree(self, e: sp.Expr) -> int:
        for (_, k), sym in self.Z.items():
            if e == sym:
                return k
        for ds in (self.quantities or {}).values():
            if e in ds:
                return ds.index(e) + 1
        return 0

    def _D(self, e: sp.Expr) -> sp.Expr:
        """d/dtau of a ring variable's expression: d^k z/dtau^k -> the next one (none beyond
        K), any other through its slow states (`_D_quantity` where they are slow
        quantities)."""
        for (z, k), sym in self.Z.items():
            if e == sym:
                return self._z(z, k + 1)
        if self.quantities is not None:
            return self._D_quantity(e)
        return sp.Add(*[sp.diff(e, z) * self._z(z, 1) for z in self.system.adiabatic_states()])

    def _derivative(self, u: sp.Expr, k: int) -> sp.Expr:
        """The ring variable d^k u/dtau^k of a slow quantity u (0 beyond the eps order)."""
        if k > self.eps_order:
            return sp.S.Zero
        ds = self.quantities.setdefault(u, [])
        m = list(self.quantities).index(u)
        while len(ds) < k:
            ds.append(sp.Symbol(f"_lieavg_u{m}_d{len(ds) + 1}", real=True))
        return ds[k - 1]

    def _D_quantity(self, e: sp.Expr) -> sp.Expr:
        """d/dtau with the functions of the slow states as slow quantities: each ring variable
        u has its own derivatives d^k u/dtau^k, except sin g and cos g, which share those of
        their argument g (one chain for the pair)."""
        for u, ds in self.quantities.items():
            if e in ds:
                return self._derivative(u, ds.index(e) + 2)
        slow = set(self.system.adiabatic_states())
        if not e.free_symbols & slow:
            return sp.S.Zero
        if e in slow:
            return self._z(e, 1)
        if isinstance(e, sp.cos | sp.sin):
            g = e.args[0]
            dg = self._derivative(g, 1)
            return (-sp.sin(g) if isinstance(e, sp.cos) else sp.cos(g)) * dg
        return self._derivative(e, 1)

    def _closure(self, atoms: list, rounds: int) -> _Bases | None:
        """The bases of ``atoms`` with those of their derivatives, added until every ring
        variable's d/dtau is a polynomial in them; None if that takes more than ``rounds``."""
        for _ in range(rounds):
            bases = _Bases(atoms)
            new = [a for e in bases.exprs for a in _lc_from_expr(self._D(e))
                   if a != 1 and bases.split(a)[1] != 1]  # fmt: skip
            if not new:
                return bases
            atoms = atoms + new
        return None

    def _closed_bases(self, atoms: list) -> _Bases:
        """The ring variables of ``atoms``, closed under d/dtau: every ring variable's
        derivative a polynomial in them.

        First in the slow states' own derivatives d^k z/dtau^k, by the chain rule (new bases
        are added until it closes). Where that does not close within CLOSURE_ROUNDS (an
        orbit's 1/r^3 and cos(2 atan2(y, x) - 2 lam): each derivative brings new powers and
        new states), each function of the slow states in the ring becomes a slow quantity
        with opaque derivatives d^k u/dtau^k (sin g and cos g sharing their argument's), as
        the sail's own route takes delta and theta: the ring then closes at once, and the
        derivatives' values along the slow rates are worked out afterwards (`_rates`)."""
        if not self.Z:
            return _Bases(atoms)
        self.quantities = None
        # the derivative chains of the slow states the atoms contain (a chain's other states,
        # which enter only through the rates, would be ring variables no term has)
        present = set().union(*(sp.sympify(a).free_symbols for a in atoms))
        present |= {z for (z, _), sym in self.Z.items() if sym in present}
        seeds = [sym for (z, _), sym in self.Z.items() if z in present]
        closed = self._closure(list(atoms) + seeds, CLOSURE_ROUNDS)
        if closed is not None:
            return closed
        self.quantities = {}
        closed = self._closure(list(atoms), 3)
        if closed is None:
            raise AssertionError("internal: the slow quantities' ring does not close")
        return closed

    def _images(self, bases: _Bases) -> list:
        """[(variable index, d/dtau of that ring variable as a polynomial)]."""
        R = self.ring
        n = len(bases.exprs)
        out = []
        for m, e in enumerate(bases.exprs):
            terms: dict = {}
            for atom, c in _lc_from_expr(self._D(e)).items():
                exps, rest = ((0,) * n, sp.Integer(1)) if atom == 1 else bases.split(atom)
                if rest != 1:
                    raise AssertionError("internal: a slow derivative outside the ring")
                key = (0, 0, *exps)
                terms[key] = terms.get(key, 0) + c
            if terms:
                out.append((2 + m, R.ctx.from_dict({k: _fmpq(v) for k, v in terms.items() if v})))
        return out

    def _rates(self) -> dict[sp.Symbol, sp.Expr]:
        """d^k z/dtau^k along the slow rates (which depend on the slow states alone)."""
        s = self.system
        if not self.Z:
            return {}
        rate = {z: self._subs(e) for z, e in zip(s.slow, s.drift, strict=True)}
        moving = s.adiabatic_states()

        def d_dtau(e: sp.Expr) -> sp.Expr:
            return sp.Add(*[sp.diff(e, w) * rate[w] for w in moving]) / self.omega0

        out = {}
        for z in moving:
            e = rate[z] / self.omega0
            for k in range(1, self.eps_order + 1):
                if (z, k) in self.Z:
                    out[self.Z[(z, k)]] = e
                e = d_dtau(e)
        # each quantity in its factored form, once: its derivatives start from it, and the
        # ring variable that is the quantity itself takes it as its value
        self._compacts = {u: _compact(self._subs(u)) for u in (self.quantities or {})}
        for u, ds in (self.quantities or {}).items():
            e = self._compacts[u]
            for d in ds:
                e = d_dtau(e)
                out[d] = e
        return out

    def _check_quadratic(self, poly: dict) -> None:
        """The map makes H_e = Q^2 + P^2 + (degree >= 3): checked, then taken as exact."""
        want = {(2, 0): 1, (1, 1): 0, (0, 2): 1, (1, 0): 0, (0, 1): 0}
        from .series_convert import _lc_to_expr

        for k, target in want.items():
            got = _lc_to_expr(poly.get(k, {}))
            d = sp.simplify(got - target)
            if d != 0 and any(abs(v) > 1e-20 for v in self._system_numbers(d)):
                raise AssertionError(f"internal: the normalizing map leaves {d} at Q^i P^j {k}")

    def _system_numbers(self, expr: sp.Expr) -> list[complex]:
        return self.system._numbers(expr)

    def _series(self, poly: dict) -> list[tuple[sp.Expr, PoissonSeries]]:
        """sum over (i, j) of coefficient Q^i P^j, Q = (z - zb) / (2 i), P = (z + zb) / 2, as
        [(SymPy coefficient, rational series in the ring)]: atoms in the ring's variables go
        into the series, the rest stays in the coefficient."""
        R, n = self.ring, len(self.lattice.exprs)
        groups: dict[sp.Expr, dict[tuple[int, ...], object]] = {}
        for (i, j), lc in poly.items():
            for atom, r in lc.items():
                e, rest = ((0,) * n, sp.Integer(1)) if atom == 1 else self.lattice.split(atom)
                g = groups.setdefault(rest, {})
                g[(i, j, *e)] = g.get((i, j, *e), 0) + r
        if not groups:
            return []
        amax = max(k[0] for g in groups.values() for k in g)
        bmax = max(k[1] for g in groups.values() for k in g)
        up, vp = _birkhoff_monomials(R, amax, bmax)
        out = []
        for rest in sorted(groups, key=sp.default_sort_key):
            d = birkhoff_terms(R, groups[rest], up, vp)
            series = R.from_dict(d)
            if not series.is_zero():
                out.append((rest, series))
        return out


class _MeanPoint:
    """The numbers an averaged view evaluates at: the parameter point (values given before a
    substituting normalization must not change), the ring variables' values and the linear
    map's constants there. Shared by `system.Averaged` and `forced_system.ForcedAveraged`."""

    system: object
    _values: dict
    substituted: dict
    var_exprs: list
    q0: sp.Expr
    p0: sp.Expr
    lam: sp.Expr
    beta: sp.Expr

    def _point(self, values: Mapping[object, float]) -> dict:
        v = self.system.resolve({**self._values, **values}, need_slow=False)  # type: ignore[attr-defined]
        for k, x in self.substituted.items():
            if v.get(k) != float(x):
                raise SystemDefinitionError(
                    f"{k.name} was given its value {float(x)} before the normalization; build "
                    f"system.averaged(order, parameters={{{k.name!r}: ...}}) for another"
                )
        return v

    def _ring_values(self, pt: dict) -> dict[str, float]:
        return {
            f"a{k}": complex(sp.sympify(a).evalf(RATIONAL_DIGITS, subs=pt)).real
            for k, a in enumerate(self.var_exprs)
        }

    def _linear_values(self, pt: dict) -> tuple[float, float, float, float]:
        return tuple(
            float(sp.sympify(e).evalf(30, subs=pt)) for e in (self.q0, self.p0, self.lam, self.beta)
        )  # type: ignore[return-value]


def _relations(names: Sequence[str], exprs: Sequence[sp.Expr]) -> dict[str, tuple[int, Fraction]]:
    """{name: (n, r)} for the ring variables that are roots of rationals, b^(p/n) with
    (b^(p/n))^n = b^p: the ring keeps their exponents below n (`SeriesRing` relations)."""
    out = {}
    for name, e in zip(names, exprs, strict=True):
        base, ex = sp.sympify(e).as_base_exp()
        if base.is_Rational and base > 0 and ex.is_Rational and ex.q > 1:
            r = base**ex.p
            out[name] = (int(ex.q), Fraction(int(r.p), int(r.q)))
    return out


def _compact(expr: sp.Expr) -> sp.Expr:
    """A slow quantity in its factored form ((x^2 + y^2)^(-3/2), not the expanded
    1/(x^2 sqrt(x^2 + y^2) + y^2 sqrt(x^2 + y^2)) that the Taylor expansion leaves): its
    derivatives and the code that evaluates them stay short."""
    try:
        return sp.factor(expr)
    except sp.PolynomialError:
        return expr


def _doubles(expr: sp.Expr) -> sp.Expr:
    """expr with each rational whose numerator or denominator a double cannot hold exactly
    (from substituted values: 0.0362 is 181071971339413/5000000000000000, and its eighth
    power has 120 digits) as a 20-digit float: the generated C reads it as the nearest
    double, where the emitter would otherwise split it into integers beyond its range."""
    big = {r: sp.Float(r, 20) for r in expr.atoms(sp.Rational)
           if max(abs(r.p), r.q) > 2**53}  # fmt: skip
    return expr.xreplace(big) if big else expr


def _casadi(m: OdeModel) -> dict:
    from .emit_casadi import casadi_functions

    fns = casadi_functions(m)
    return {k[len(m.name) + 1 :]: v for k, v in fns.items()}
