"""Shared machinery of the code emitters: hashing, rewrites, the parameter/state split, CSE.

The emitters never print a model's SymPy expressions as they come. `prepare` turns a list of
expressions into a `Prepared` program in three layers, so that the generated code is cheap and
the same inputs always give the same program:

1. rewrites that are exact identities: every sine and cosine of a state-dependent argument
   becomes a named *trig atom* defined from sin/cos of single states by the addition and
   multiple-angle formulas; atan2(y, x) inside sin/cos is an extra angle A with the algebraic
   sin A = y / r, cos A = x / r, so sin(2A - 2psi) = s_2A c_2psi - c_2A s_2psi with
   s_2A = 2 x y / r^2, c_2A = (x^2 - y^2) / r^2 (the identity of `rewrite_atan2`, kept
   factored so that powers of it do not expand in x, y): no atan2 in the rhs; every power
   (x^2 + y^2)^(k/2) becomes a power of a named root atom r (or its inverse ir), so one sqrt
   and one division serve every radius term;
2. each output, now a polynomial in the state atoms, is split into parameter-only coefficients
   (computed once per parameter set: the *cache*) times state monomials;
3. `sympy.cse` with stable, numbered temporary names over the cache and over the state part.

Nothing here evaluates strings; the printers walk the SymPy trees.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import sympy as sp

from .files import write_atomic  # noqa: F401  (re-exported: emitters write through it)

GENERATOR_VERSION = "lieavg-codegen 1"


# ---------------------------------------------------------------------------------------------
# Exact rewrites


def _atan2_terms(arg: sp.Expr) -> tuple[sp.Expr, int, sp.Expr] | None:
    """Split arg = k atan2(Y, X) + rest with integer k; None when arg has no atan2."""
    atans = sorted(arg.atoms(sp.atan2), key=sp.default_sort_key)
    if not atans:
        return None
    a = atans[0]
    k = sp.expand(arg).coeff(a)
    rest = sp.expand(arg - k * a)
    if not (k.is_Integer and not rest.has(a)):
        raise ValueError(f"atan2 enters {arg} other than linearly with an integer factor")
    return a, int(k), rest


def _poly_parts(z: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """Real and imaginary parts of a polynomial in real symbols and I, exactly."""
    re, im = sp.S.Zero, sp.S.Zero
    for term in sp.Add.make_args(sp.expand(z)):
        c, rest = term.as_independent(sp.I)
        if rest == 1:
            re += term
        elif rest == sp.I:
            im += c
        else:  # pragma: no cover - expand leaves only I^0, I^1
            raise ValueError(term)
    return re, im


def rewrite_atan2(expr: sp.Expr) -> sp.Expr:
    """Replace sin/cos(k atan2(Y, X) + rest) by polynomials in X, Y over (X^2 + Y^2)^(k/2).

    sin(kA + rest) = sin kA cos rest + cos kA sin rest, and (cos kA, sin kA) are the real and
    imaginary parts of (X + iY)^k / r^k; e.g. sin(2 atan2(y, x) - 2 psi)
    = (2 x y cos 2psi - (x^2 - y^2) sin 2psi) / r^2. An atan2 outside sin/cos is left alone.
    """

    def repl(f: sp.Expr) -> sp.Expr:
        arg = f.args[0]
        split = _atan2_terms(arg)
        if split is None:
            return f
        a, k, rest = split
        Y, X = a.args
        re, im = _poly_parts((X + sp.I * Y) ** abs(k))
        if k < 0:
            im = -im
        norm = (X**2 + Y**2) ** sp.Rational(abs(k), 2)
        ck, sk = re / norm, im / norm
        if isinstance(f, sp.sin):
            return rewrite_atan2(sk * sp.cos(rest) + ck * sp.sin(rest))
        return rewrite_atan2(ck * sp.cos(rest) - sk * sp.sin(rest))

    return expr.replace(lambda e: isinstance(e, sp.sin | sp.cos) and e.has(sp.atan2), repl)


# ---------------------------------------------------------------------------------------------
# The prepared program


@dataclass
class Prepared:
    """A straight-line program: cache (parameters only), state atoms, temporaries, outputs.

    ``cache`` entries are (symbol, expr in params); ``state`` entries are (symbol, expr in states,
    params' cache symbols and earlier entries) in evaluation order; ``outputs`` are exprs in all
    of those. Symbols: cache k0.., state atoms by name (s_phi, c_lam, r, ir, ...), temporaries
    t0...
    """

    states: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    cache: list[tuple[sp.Symbol, sp.Expr]] = field(default_factory=list)
    state: list[tuple[sp.Symbol, sp.Expr]] = field(default_factory=list)
    outputs: list[sp.Expr] = field(default_factory=list)


def _lin_name(arg: sp.Expr, syms: Sequence[sp.Symbol]) -> str:
    """A C identifier for an integer linear combination of symbols (2*lam + 2*phi -> 2lam_2phi)."""
    parts = []
    for s in syms:
        c = arg.coeff(s)
        if c == 0:
            continue
        sign = "m" if c < 0 else ""
        mag = "" if abs(c) == 1 else str(abs(c))
        parts.append(f"{sign}{mag}{s.name}")
    return "_".join(parts)


class _Atoms:
    """Builds the state atoms (trig of linear state combinations, radius roots) on demand."""

    def __init__(self, states: Sequence[sp.Symbol], params: Sequence[sp.Symbol]):
        self.states = tuple(states)
        self.params = set(params)
        self.defs: list[tuple[sp.Symbol, sp.Expr]] = []
        self.memo: dict[tuple[str, sp.Expr], sp.Symbol] = {}
        # atan2(Y, X) of the states enters as an extra angle A whose sine and cosine are
        # algebraic, Y / r and X / r: sin/cos(k A + rest) never call atan2 (the identity of
        # `rewrite_atan2`, kept in factored form so powers of it do not expand in x, y).
        self.angles: dict[sp.Symbol, sp.atan2] = {}
        # the named intermediates of `prepare_defined`: a sine, cosine or atan2 of them is a
        # value of its own (`function_of_defined`), not an angle of the states
        self.defined: set[sp.Symbol] = set()

    def function_of_defined(self, expr: sp.Expr) -> sp.Symbol:
        """sin, cos or atan2 of an argument in named intermediates, as one value."""
        args = [_atomize(a, self) for a in expr.args]
        value = expr.func(*args)
        idx = sum(1 for key in self.memo if key[0] == "fn")
        return self._new(("fn", value), f"f{idx}", value)

    def angle_vars(self) -> tuple[sp.Symbol, ...]:
        return self.states + tuple(self.angles)

    def angle_of(self, a: sp.atan2) -> sp.Symbol:
        for sym, expr in self.angles.items():
            if expr == a:
                return sym
        sym = sp.Symbol("A" if not self.angles else f"A{len(self.angles)}", real=True)
        self.angles[sym] = a
        return sym

    def _new(self, key: tuple[str, sp.Expr], name: str, expr: sp.Expr) -> sp.Symbol:
        if key in self.memo:
            return self.memo[key]
        sym = sp.Symbol(name, real=True)
        self.defs.append((sym, expr))
        self.memo[key] = sym
        return sym

    def trig(self, kind: str, arg: sp.Expr) -> sp.Expr:
        """sin or cos of a state-dependent argument as an atom (or a polynomial of atoms)."""
        arg = sp.expand(arg)
        angles = self.angle_vars()
        state_part = sum((arg.coeff(s) * s for s in angles), sp.S.Zero)
        par = sp.expand(arg - state_part)
        if par.free_symbols & set(angles):
            raise ValueError(f"argument {arg} is not linear in the states")
        for s in angles:
            c = arg.coeff(s)
            if c != 0 and not c.is_Integer:
                raise ValueError(f"argument {arg}: state {s} has a non-integer factor")
        if par != 0:  # sin(L + P) = sin L cos P + cos L sin P, P parameter-only
            sL, cL = self.trig("sin", state_part), self.trig("cos", state_part)
            sP, cP = sp.sin(par), sp.cos(par)
            return sL * cP + cL * sP if kind == "sin" else cL * cP - sL * sP
        # normalise the sign so that the first state's coefficient is positive
        first = next(s for s in angles if arg.coeff(s) != 0)
        if arg.coeff(first) < 0:
            v = self.trig(kind, -arg)
            return -v if kind == "sin" else v
        key = (kind, arg)
        if key in self.memo:
            return self.memo[key]
        name = ("s_" if kind == "sin" else "c_") + _lin_name(arg, angles)
        terms = [(arg.coeff(s), s) for s in angles if arg.coeff(s) != 0]
        if len(terms) == 1 and terms[0][0] == 1 and terms[0][1] in self.angles:
            Y, X = self.angles[terms[0][1]].args
            Y, X = _atomize(Y, self), _atomize(X, self)
            ir = self.root(X**2 + Y**2, sp.Rational(-1, 2))
            return self._new(key, name, (Y if kind == "sin" else X) * ir)
        if len(terms) == 1 and terms[0][0] == 1:
            fn = sp.sin if kind == "sin" else sp.cos
            return self._new(key, name, fn(terms[0][1]))
        if len(terms) == 1:  # multiple angle: halve when even, else peel one
            n, s = terms[0]
            if n % 2 == 0:
                half = sp.Integer(n // 2) * s
                sh, ch = self.trig("sin", half), self.trig("cos", half)
                expr = 2 * sh * ch if kind == "sin" else (ch - sh) * (ch + sh)
            else:
                rest = sp.Integer(n - 1) * s
                s1, c1 = self.trig("sin", s), self.trig("cos", s)
                sr, cr = self.trig("sin", rest), self.trig("cos", rest)
                expr = sr * c1 + cr * s1 if kind == "sin" else cr * c1 - sr * s1
            return self._new(key, name, expr)
        # sum of several states: peel the first term
        n, s = terms[0]
        a, b = n * s, sp.expand(arg - n * s)
        sa, ca_ = self.trig("sin", a), self.trig("cos", a)
        sb, cb = self.trig("sin", b), self.trig("cos", b)
        expr = sa * cb + ca_ * sb if kind == "sin" else ca_ * cb - sa * sb
        return self._new(key, name, expr)

    def inverse(self, base: sp.Expr) -> sp.Symbol:
        """1 / base as an atom (one division for every negative power of it)."""
        key = ("inv", base)
        idx = sum(1 for k in self.memo if k[0] == "inv")
        return self._new(key, f"inv{idx}", 1 / base)

    def root(self, base: sp.Expr, power: sp.Rational) -> sp.Expr:
        """base^power with base > 0 state-dependent: powers of r = sqrt(base) or ir = 1/r."""
        k = 2 * power
        if not k.is_Integer:
            raise ValueError(f"power {power} of {base} is not a multiple of 1/2")
        idx = sum(1 for key in self.memo if key[0] == "r")
        key = ("r", base)
        if key in self.memo:
            r = self.memo[key]
        else:
            name = "r" if idx == 0 else f"r{idx}"
            r = self._new(key, name, sp.sqrt(base))
        k = int(k)
        if k >= 0:
            return r**k
        ir = self._new(("ir", base), "i" + r.name, 1 / r)
        return ir ** (-k)


def _is_state_dep(e: sp.Expr, states: set[sp.Symbol]) -> bool:
    return bool(e.free_symbols & states)


def _atomize(expr: sp.Expr, atoms: _Atoms) -> sp.Expr:
    """Replace state trig and radius powers by atoms, bottom-up."""
    # the named intermediates vary with the states: their powers are atoms as the states' are
    states = set(atoms.states) | atoms.defined
    if isinstance(expr, sp.sin | sp.cos | sp.atan2) and expr.free_symbols & atoms.defined:
        return atoms.function_of_defined(expr)
    if not _is_state_dep(expr, states) or expr.is_Symbol:
        return expr
    if isinstance(expr, sp.sin | sp.cos):
        arg = expr.args[0]
        arg = arg.xreplace({a: atoms.angle_of(a) for a in arg.atoms(sp.atan2)})
        if arg.has(sp.sin, sp.cos, sp.atan2, sp.Pow):
            raise ValueError(f"cannot emit {expr}: nested function of the states")
        return atoms.trig("sin" if isinstance(expr, sp.sin) else "cos", arg)
    if isinstance(expr, sp.Pow):
        base, ex = expr.args
        if ex.is_Rational and not ex.is_Integer and _is_state_dep(base, states):
            return atoms.root(_atomize(base, atoms), ex)
        if ex.is_Integer and ex < 0 and _is_state_dep(base, states):  # 1/(1 + q^2), 1/z
            b = _atomize(base, atoms)
            if ("r", b) in atoms.memo:  # a known positive radius: reuse its inverse
                return atoms.root(b, ex)
            return atoms.inverse(b) ** int(-ex)
        return _atomize(base, atoms) ** ex
    if expr.args:
        return expr.func(*[_atomize(a, atoms) for a in expr.args])
    return expr


def _terms_by_monomial(e: sp.Expr, gens: Sequence[sp.Symbol]) -> list[tuple[tuple, sp.Expr]]:
    """(exponents of gens, coefficient) of the expanded e, by monomial: what sp.Poly(e,
    *gens).terms() gives, without building a polynomial domain for the coefficients (the
    emission's largest cost). An e with floats goes through sp.Poly, whose domain of reals
    rounds their sums in its own way."""
    if e.has(sp.Float):
        return sorted(sp.Poly(e, *gens).terms(), key=lambda mc: mc[0])
    index = {g: i for i, g in enumerate(gens)}
    groups: dict[tuple, list[sp.Expr]] = {}
    for term in sp.Add.make_args(e):
        exps = [0] * len(gens)
        rest = []
        for f in sp.Mul.make_args(term):
            b, x = f.as_base_exp()
            if b in index and x.is_Integer and x > 0:
                exps[index[b]] += int(x)
            else:
                rest.append(f)
        groups.setdefault(tuple(exps), []).append(sp.Mul(*rest))
    terms = ((m, sp.Add(*cs)) for m, cs in groups.items())
    return sorted(((m, c) for m, c in terms if c != 0), key=lambda mc: mc[0])


def _numbered(prefix: str, start: int = 0) -> Iterable[sp.Symbol]:
    i = start
    while True:
        yield sp.Symbol(f"{prefix}{i}", real=True)
        i += 1


def prepare(
    exprs: Sequence[sp.Expr],
    states: Sequence[sp.Symbol],
    params: Sequence[sp.Symbol],
    *,
    atoms: _Atoms | None = None,
    cache_prefix: str = "k",
    cache: list[tuple[sp.Symbol, sp.Expr]] | None = None,
) -> Prepared:
    """Turn expressions in (states, params) into a `Prepared` straight-line program.

    Pass the same ``atoms`` and ``cache`` to several calls (e.g. the regions of the piecewise
    model) to share state atoms and parameter coefficients between them.
    """
    states = tuple(states)
    params = tuple(params)
    atoms = atoms or _Atoms(states, params)
    cache = cache if cache is not None else []
    cache_index = {e: s for s, e in cache}
    n_atoms_before = len(atoms.defs)
    exprs = [sp.sympify(e) for e in exprs]
    # Radii first: a base that appears under a square root is positive, so its integer
    # negative powers reuse ir = 1/r instead of a separate division.
    for e in exprs:
        for pw in sorted(e.atoms(sp.Pow), key=sp.default_sort_key):
            b, n = pw.args
            if n.is_Rational and not n.is_Integer and b.free_symbols & set(states):
                atoms.root(_atomize(b, atoms), sp.S.Half)
    rewritten = [_atomize(e, atoms) for e in exprs]
    # atoms defined during this call (their definitions are in states and earlier atoms only)
    new_defs = atoms.defs[n_atoms_before:]
    gens = [s for s in states] + [s for s, _ in atoms.defs]
    gen_set = set(gens)

    def coeff_symbol(c: sp.Expr) -> sp.Expr:
        if c.is_Number:
            return c
        neg = c.could_extract_minus_sign()
        key = -c if neg else c
        if key not in cache_index:
            sym = sp.Symbol(f"{cache_prefix}{len(cache)}", real=True)
            cache.append((sym, key))
            cache_index[key] = sym
        return -cache_index[key] if neg else cache_index[key]

    # a state atom that holds a parameter (1 / (1 + kappa q^2)) reads it from the cache
    pset = set(params)
    new_defs = [(sym, e.xreplace({p: coeff_symbol(p) for p in e.free_symbols & pset}))
                for sym, e in new_defs]  # fmt: skip
    outputs = []
    for e in rewritten:
        e = sp.expand(e)
        free = e.free_symbols
        used = [g for g in gens if g in free]
        if not used:
            outputs.append(coeff_symbol(sp.simplify(e)) if e != 0 else sp.S.Zero)
            continue
        by_monomial = _terms_by_monomial(e, used)
        if any(s in gen_set for _, c in by_monomial for s in c.free_symbols):  # pragma: no cover
            raise ValueError("coefficient depends on the states")
        terms = []  # one Add at the end: adding term by term re-sorts the sum each time
        for monom, coef in by_monomial:
            m = sp.Mul(*[g**k for g, k in zip(used, monom, strict=True) if k])
            terms.append(coeff_symbol(sp.factor_terms(coef)) * m)
        outputs.append(sp.Add(*terms))
    # Only state atoms actually used, in definition order (definitions only point backwards).
    return Prepared(states, params, cache=cache, state=list(new_defs), outputs=outputs)


def prepare_defined(
    exprs: Sequence[sp.Expr],
    states: Sequence[sp.Symbol],
    params: Sequence[sp.Symbol],
    definitions: Sequence[tuple[sp.Symbol, sp.Expr]],
    *,
    cache: list[tuple[sp.Symbol, sp.Expr]],
) -> Prepared:
    """`prepare` for expressions in the states, the parameters and named intermediates
    (``definitions``: (symbol, expression in the states, the parameters and the earlier
    definitions), in order). Each intermediate is one value of the program and a generator of
    the output polynomials, where expanding it into every output would multiply their terms."""
    atoms = _Atoms(states, params)
    head: list[tuple[sp.Symbol, sp.Expr]] = []
    for sym, e in definitions:
        p = prepare([e], states, params, atoms=atoms, cache=cache)
        head += p.state + [(sym, p.outputs[0])]
        atoms.defs.append((sym, p.outputs[0]))
        atoms.defined.add(sym)
    body = prepare(exprs, states, params, atoms=atoms, cache=cache)
    return Prepared(tuple(states), tuple(params), cache=cache, state=head + body.state,
                    outputs=body.outputs)  # fmt: skip


def cse_program(
    defs: Sequence[tuple[sp.Symbol, sp.Expr]],
    outputs: Sequence[sp.Expr],
    prefix: str,
) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """CSE over outputs with stable names prefix0, prefix1, ...; defs are kept first, in order."""
    repl, reduced = sp.cse(
        list(outputs), symbols=_numbered(prefix), optimizations=None, order="canonical"
    )
    return list(defs) + list(repl), list(reduced)


def prune(
    defs: Sequence[tuple[sp.Symbol, sp.Expr]], outputs: Sequence[sp.Expr]
) -> list[tuple[sp.Symbol, sp.Expr]]:
    """Drop definitions that no output (directly or through another definition) uses."""
    needed: set[sp.Symbol] = set()
    for o in outputs:
        needed |= o.free_symbols
    keep = []
    for sym, e in reversed(list(defs)):
        if sym in needed:
            keep.append((sym, e))
            needed |= e.free_symbols
    return list(reversed(keep))


def rounding_scale(expr: sp.Expr) -> sp.Expr:
    """First-order scale of the rounding error of evaluating ``expr`` as written.

    Two correct evaluation orders of the same function differ by about ulp times this scale
    (each Add contributes the sum of the magnitudes of its terms, sin and cos their argument's
    scale times the derivative), so agreement tests compare |a - b| with tol * scale: near a
    cancellation, plain relative error measures the conditioning, not the code.
    """
    e = expr
    if e.is_Number or e.is_NumberSymbol:
        return sp.Abs(e)
    if e.is_Symbol:
        return sp.Abs(e)
    if isinstance(e, sp.Add | sp.Mul):
        return e.func(*[rounding_scale(a) for a in e.args])
    if isinstance(e, sp.Pow):
        b, n = e.args
        if not n.is_Number:
            raise ValueError(f"rounding_scale: non-numeric exponent in {e}")
        return sp.Abs(b) ** n + sp.Abs(n) * sp.Abs(b) ** (n - 1) * rounding_scale(b)
    if isinstance(e, sp.sin):
        return sp.Abs(e) + sp.Abs(sp.cos(e.args[0])) * rounding_scale(e.args[0])
    if isinstance(e, sp.cos):
        return sp.Abs(e) + sp.Abs(sp.sin(e.args[0])) * rounding_scale(e.args[0])
    if isinstance(e, sp.atan2):
        Y, X = e.args
        return sp.Abs(e) + (sp.Abs(X) * rounding_scale(Y) + sp.Abs(Y) * rounding_scale(X)) / (
            X**2 + Y**2
        )
    if isinstance(e, sp.Piecewise):
        return sp.Piecewise(*[(rounding_scale(v), c) for v, c in e.args])
    raise ValueError(f"rounding_scale: unsupported {type(e).__name__} in {e}")


def event_context(m) -> dict:
    """The events the model declares, for the integrator templates: ``crossings`` (its
    `crossing_table`, each with a description for the generated file's header), ``guard`` (its
    `guard_table` or None), ``period`` (the counted state's index, -1: none) and
    ``period_name``."""
    rows = m.crossing_table()
    for c, row in zip(m.crossings, rows, strict=True):
        way = ("", ", upward", ", downward")[c.direction]
        cond = f", {c.where} {'<' if c.where_sign < 0 else '>'} 0" if c.where else ""
        row["text"] = f"{{ {c.state} = 0{cond} }}{way}"
    return {"crossings": rows, "guard": m.guard_table(), "period": m.period_index(),
            "period_name": m.period}  # fmt: skip


def _c_enum(prefix: str, names: tuple[str, ...], last: str = "") -> str:
    """enum { PREFIX_NAME0 = 0, ... [, last] }; wrapped at 100 columns."""
    items = [f"{prefix}{n.upper()} = {i}" for i, n in enumerate(names)] + ([last] if last else [])
    lines, line = [], "enum {"
    for k, item in enumerate(items):
        piece = f" {item}" + ("," if k < len(items) - 1 else " };")
        if len(line) + len(piece) > 100:
            lines.append(line)
            line = "      "
        line += piece
    return "\n".join(lines + [line])


def interface_enums() -> str:
    """The C enums of the integrators' interface arrays and stop reasons (`sources.OPTIONS`,
    `COUNTS`, `TIMES`, `STOP_REASONS`), one text both integrator templates include."""
    from .sources import COUNTS, OPTIONS, STOP_REASONS, TIMES

    return "\n".join([
        _c_enum("OPT_", OPTIONS, "N_OPTS"), _c_enum("COUNT_", COUNTS, "N_COUNTS"),
        _c_enum("TIME_", TIMES), _c_enum("STOP_", STOP_REASONS),
    ])  # fmt: skip
