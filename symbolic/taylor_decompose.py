"""Taylor decomposition: a model's right-hand side as a DAG of elementary operations.

A Taylor integrator needs the normalized derivatives x_k = x^(k)(t0) / k! of the solution. They
follow from the right-hand side by recurrences on elementary operations (sum, product, quotient,
powers, the sine-cosine pair, atan2, exp), once the rhs is written as a sequence of such
operations. This module builds that sequence from the model's SymPy expressions:

- every state-free subexpression (a function of the parameters only) is a *constant*: it is
  computed once per parameter set, never inside the recurrences (sin(alpha)^3 eta, eps c2, ...);
- sums are linear combinations with constant coefficients, after grouping terms by their state
  monomial and pulling out common factors greedily (multivariate Horner), which removes products
  (x r^-3 + c3 x r^-5 becomes x (r^-3 + c3 r^-5));
- identical operations are one node (hash-consing): r^-3 from both accelerations and the
  gravity-gradient torque is computed once;
- positive integer powers are products (binary powering, no division by a_0, so sin(phi)^3 is
  fine at phi = 0); other real powers use the power recurrence;
- each node knows an upper bound of its degree as a polynomial in time (lam' = const makes lam
  linear), so convolutions skip coefficients that are zero;
- the sine-cosine pair of a linear argument a0 + s t is cut after order `TRIG_TRUNCATION`
  (``truncated``): its remainder over a step h is at most |s h|^(K+1) / (K+1)!, which the
  integrator keeps below a tenth of the unit roundoff by capping h (`trig_step_cap`). The Sun's
  longitude moves so slowly against the step that its pair's terms past the first few are below
  rounding anyway; cut, every product with the pair costs K+1 terms per order instead of n+1.

The result is a plain `TaylorDecomposition`; `symbolic.emit_taylor` turns it into C.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import sympy as sp

INF = 1 << 30  # degree of a node that is not a polynomial in time
TRIG_TRUNCATION = 6  # order after which the sine-cosine pair of a linear argument is cut


def trig_step_cap(unit_roundoff: float, order: int = TRIG_TRUNCATION) -> float:
    """c with |s h| <= c keeping the cut pair's remainder |s h|^(K+1) / (K+1)! below a tenth of
    ``unit_roundoff``: the integrator's steps are at most c / |s| (s the argument's rate)."""
    return (math.factorial(order + 1) * unit_roundoff / 10) ** (1 / (order + 1))


OPS = ("var", "const", "lin", "mul", "sqr", "sqrt", "pow", "div", "sin", "cos", "atan2", "exp")


class UnsupportedExpressionError(ValueError):
    """The rhs uses a function the Taylor decomposition has no recurrence for."""


@dataclass(frozen=True)
class Node:
    """One elementary operation; ``args`` are node indices.

    lin:   consts[i] * args[i] summed, plus consts[-1] (the offset, order 0 only)
    const: consts[0]; var: the state args[0] (no args)
    pow:   args[0] ** consts[0] (a number); sqrt, sqr, exp: of args[0]
    mul:   args[0] * args[1]; div: args[0] / args[1]
    sin/cos: of args[0]; ``partner`` is the other member of the pair; ``truncated``: args[0] is
           linear in time and the pair's series stops at ``degree`` (see `TRIG_TRUNCATION`)
    atan2: atan2(args[0], args[1]) with args[2] = args[0]^2 + args[1]^2
    """

    op: str
    args: tuple[int, ...] = ()
    consts: tuple[sp.Expr, ...] = ()
    degree: int = INF
    partner: int = -1
    state: int = -1
    truncated: bool = False


@dataclass(frozen=True)
class Operand:
    """An output: a node, or a state-free constant (then ``node`` is -1)."""

    node: int = -1
    const: sp.Expr = sp.S.Zero

    @property
    def is_const(self) -> bool:
        return self.node < 0


@dataclass(frozen=True)
class TaylorDecomposition:
    states: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    nodes: tuple[Node, ...]  # the first len(states) are the state variables
    rhs: tuple[Operand, ...]  # x_i' for each state
    outputs: dict[str, tuple[Operand, ...]] = field(default_factory=dict)  # e.g. integrands

    def count(self, op: str) -> int:
        return sum(1 for n in self.nodes if n.op == op)

    def constants(self) -> list[sp.Expr]:
        """Every distinct state-free expression the nodes and outputs use (sorted, stable)."""
        found: set[sp.Expr] = set()
        for n in self.nodes:
            if n.op in ("lin", "const"):
                found.update(c for c in n.consts if not c.is_Number)
        for ops in (self.rhs, *self.outputs.values()):
            found.update(o.const for o in ops if o.is_const and not o.const.is_Number)
        return sorted(found, key=sp.default_sort_key)


class _Builder:
    def __init__(self, states: Sequence[sp.Symbol], params: Sequence[sp.Symbol], rhs_sets):
        self.states = tuple(states)
        self.state_set = set(states)
        self.params = set(params)
        self.nodes: list[Node] = []
        self.index: dict[tuple, int] = {}
        self.memo: dict[sp.Expr, Operand] = {}
        for i, s in enumerate(states):
            # x' = const (in every rhs set) makes x a polynomial of degree 1 (0 if always zero)
            fs = [sp.sympify(r[i]) for r in rhs_sets]
            deg = INF
            if not any(f.free_symbols & self.state_set for f in fs):
                deg = 0 if all(f == 0 for f in fs) else 1
            self.nodes.append(Node("var", degree=deg, state=i))
            self.memo[s] = Operand(i)

    # -- nodes ----------------------------------------------------------------------------------
    def _add(self, node: Node) -> int:
        key = (node.op, node.args, tuple(sp.srepr(c) for c in node.consts))
        if key not in self.index:
            self.index[key] = len(self.nodes)
            self.nodes.append(node)
        return self.index[key]

    def deg(self, i: int) -> int:
        return self.nodes[i].degree

    def const_node(self, c: sp.Expr) -> int:
        return self._add(Node("const", consts=(c,), degree=0))

    def as_node(self, v: Operand) -> int:
        return self.const_node(v.const) if v.is_const else v.node

    def lin(self, terms: list[tuple[sp.Expr, int]], offset: sp.Expr) -> Operand:
        terms = [(c, n) for c, n in terms if c != 0]
        if not terms:
            return Operand(const=offset)
        if len(terms) == 1 and terms[0][0] == 1 and offset == 0:
            return Operand(terms[0][1])
        merged: dict[int, sp.Expr] = {}
        for c, n in sorted(terms, key=lambda cn: cn[1]):
            nd = self.nodes[n]
            if nd.op == "lin":  # flatten: a linear combination of linear combinations is one
                offset = offset + c * nd.consts[-1]
                for a, w in zip(nd.args, nd.consts[:-1], strict=True):
                    merged[a] = merged.get(a, sp.S.Zero) + c * w
            else:
                merged[n] = merged.get(n, sp.S.Zero) + c
        merged = {n: w for n, w in sorted(merged.items()) if w != 0}
        if not merged:
            return Operand(const=offset)
        if len(merged) == 1 and offset == 0 and next(iter(merged.values())) == 1:
            return Operand(next(iter(merged)))
        args = tuple(merged)
        consts = tuple(merged[n] for n in args)
        deg = max(self.deg(n) for n in args)
        return Operand(self._add(Node("lin", args, (*consts, sp.sympify(offset)), deg)))

    def mul(self, a: int, b: int) -> int:
        if a == b:
            return self._add(Node("sqr", (a,), degree=min(INF, 2 * self.deg(a))))
        a, b = min(a, b), max(a, b)
        return self._add(Node("mul", (a, b), degree=min(INF, self.deg(a) + self.deg(b))))

    def product(self, factors: list[int]) -> int:
        factors = sorted(factors)
        acc = factors[0]
        for f in factors[1:]:
            acc = self.mul(acc, f)
        return acc

    def _unary(self, op: str, a: int, consts=()) -> int:
        deg = 0 if self.deg(a) == 0 else INF
        return self._add(Node(op, (a,), tuple(consts), deg))

    # -- expressions ----------------------------------------------------------------------------
    def is_const(self, e: sp.Expr) -> bool:
        return not (e.free_symbols & self.state_set)

    def series(self, e: sp.Expr) -> Operand:
        e = sp.sympify(e)
        if e in self.memo:
            return self.memo[e]
        if self.is_const(e):
            extra = e.free_symbols - self.params
            if extra:
                raise UnsupportedExpressionError(
                    f"{e} depends on {sorted(map(str, extra))}: neither a state nor a parameter"
                )
            out = Operand(const=e)
        elif isinstance(e, sp.Add):
            out = self._sum([self._split(t) for t in e.args])
        elif isinstance(e, sp.Mul):
            c, mono = self._split(e)
            out = self._monomial(c, mono)
        elif isinstance(e, sp.Pow):
            out = self._pow(e.base, e.exp)
        elif isinstance(e, (sp.sin, sp.cos)) and self._double_angle(e.args[0]) is not None:
            # sin 2s = 2 sin s cos s, cos 2s = cos^2 s - sin^2 s: one product, no new pair
            s_ = self._double_angle(e.args[0])
            out = self.series(
                2 * sp.sin(s_) * sp.cos(s_)
                if isinstance(e, sp.sin)
                else sp.cos(s_) ** 2 - sp.sin(s_) ** 2
            )
        elif isinstance(e, (sp.sin, sp.cos)):
            a = self.series(e.args[0])
            cut = self.deg(a.node) == 1  # a linear argument: cut (see TRIG_TRUNCATION)
            deg = TRIG_TRUNCATION if cut else INF
            s = self._add(Node("sin", (a.node,), degree=deg, partner=len(self.nodes) + 1,
                               truncated=cut))  # fmt: skip
            if self.nodes[s].partner == len(self.nodes):  # new pair: add its cosine next
                self.nodes.append(Node("cos", (a.node,), degree=deg, partner=s, truncated=cut))
                self.index[("cos", (a.node,), ())] = s + 1
            out = Operand(s if isinstance(e, sp.sin) else self.nodes[s].partner)
        elif isinstance(e, sp.atan2):
            yy, xx = (self.as_node(self.series(a)) for a in e.args)
            d = self.as_node(self.series(e.args[0] ** 2 + e.args[1] ** 2))
            out = Operand(self._add(Node("atan2", (yy, xx, d), degree=INF)))
        elif isinstance(e, sp.exp):
            out = Operand(self._unary("exp", self.as_node(self.series(e.args[0]))))
        else:
            raise UnsupportedExpressionError(
                f"no Taylor recurrence for {type(e).__name__} in {e}; supported: "
                "+, *, real powers, sqrt, sin, cos, atan2, exp"
            )
        self.memo[e] = out
        return out

    def _double_angle(self, arg: sp.Expr) -> sp.Symbol | None:
        c, rest = arg.as_coeff_Mul()
        return rest if c == 2 and rest in self.state_set else None

    def _split(self, term: sp.Expr) -> tuple[sp.Expr, dict[sp.Expr, sp.Expr]]:
        """term = coefficient * prod(base ** exp) with a state-free coefficient."""
        coeff, mono = sp.S.One, {}
        for f in sp.Mul.make_args(term):
            if self.is_const(f):
                coeff *= f
                continue
            base, ex = (
                (f.base, f.exp) if isinstance(f, sp.Pow) and self.is_const(f.exp) else (f, sp.S.One)
            )
            mono[base] = mono.get(base, sp.S.Zero) + ex
        return coeff, mono

    def _monomial(self, coeff: sp.Expr, mono: dict[sp.Expr, sp.Expr]) -> Operand:
        if not mono:
            return Operand(const=coeff)
        num, den = [], []
        for base, ex in sorted(mono.items(), key=lambda be: sp.default_sort_key(be[0])):
            if ex == -1:  # a plain denominator: one quotient instead of a power and a product
                den.append(self.as_node(self.series(base)))
            else:
                num.append(self.as_node(self._pow(base, ex)))
        if num and den:
            node = self._add(Node("div", (self.product(num), self.product(den)), degree=INF))
        elif den:
            node = self._unary("pow", self.product(den), (sp.S.NegativeOne,))
        else:
            node = self.product(num)
        return self.lin([(coeff, node)], sp.S.Zero)

    def _sum(self, terms: list[tuple[sp.Expr, dict]]) -> Operand:
        # group by state monomial, then factor out the base shared by most terms (Horner)
        grouped: dict[tuple, list] = {}
        for c, mono in terms:
            key = tuple(sorted(mono.items(), key=lambda be: sp.default_sort_key(be[0])))
            if key in grouped:
                grouped[key][0] += c
            else:
                grouped[key] = [c, dict(mono)]
        offset = sum((c for c, m in grouped.values() if not m), sp.S.Zero)
        items = [(c, m) for c, m in grouped.values() if m and c != 0]
        return self._horner(items, offset)

    def _horner(self, items: list[tuple[sp.Expr, dict]], offset: sp.Expr) -> Operand:
        counts: dict[sp.Expr, int] = {}
        for _, m in items:
            for b, ex in m.items():
                if ex.is_Integer and ex > 0:
                    counts[b] = counts.get(b, 0) + 1
        best = [b for b, n in counts.items() if n >= 2]
        if not best:
            lin_terms = [(c, self.as_node(self._monomial(sp.S.One, m))) for c, m in items]
            return self.lin(lin_terms, offset)
        b = max(best, key=lambda b: (counts[b], sp.default_sort_key(b)))
        inner, rest = [], []
        for c, m in items:
            ex = sp.sympify(m.get(b, 0))
            (inner if ex.is_Integer and ex > 0 else rest).append((c, m))
        emin = min(m[b] for _, m in inner)
        reduced = []
        for c, m in inner:
            m2 = dict(m)
            m2[b] -= emin
            if m2[b] == 0:
                del m2[b]
            reduced.append((c, m2))
        inner_sum = self._sum(reduced)
        f = self.as_node(self._pow(b, emin))
        if inner_sum.is_const:
            rest.append((inner_sum.const, {b: emin}))
            return self._horner(rest, offset) if rest else Operand(const=offset)
        prod = self.mul(f, inner_sum.node)
        if rest:  # the remaining terms may share factors among themselves
            rest_sum = self._horner(rest, offset)
            if rest_sum.is_const:
                return self.lin([(sp.S.One, prod)], rest_sum.const)
            return self.lin([(sp.S.One, prod), (sp.S.One, rest_sum.node)], sp.S.Zero)
        return self.lin([(sp.S.One, prod)], offset)

    def _pow(self, base: sp.Expr, ex: sp.Expr) -> Operand:
        ex = sp.sympify(ex)
        if ex == 1:
            return self.series(base)
        if ex == 0:
            return Operand(const=sp.S.One)
        key = base**ex
        if key in self.memo:
            return self.memo[key]
        b = self.as_node(self.series(base))
        if ex.is_Integer and ex > 0:  # binary powering: products only
            n, acc, sq = int(ex), None, b
            while n:
                if n & 1:
                    acc = sq if acc is None else self.mul(acc, sq)
                n >>= 1
                if n:
                    sq = self.mul(sq, sq)
            out = Operand(acc)
        elif ex == sp.Rational(1, 2):
            out = Operand(self._unary("sqrt", b))
        elif ex.is_Number:
            out = Operand(self._unary("pow", b, (ex,)))
        else:
            raise UnsupportedExpressionError(f"exponent {ex} of {base} must be a number")
        self.memo[key] = out
        return out


def decompose(
    states: Sequence[sp.Symbol],
    params: Sequence[sp.Symbol],
    rhs: Sequence[sp.Expr],
    outputs: dict[str, Sequence[sp.Expr]] | None = None,
    *,
    alt_rhs: Sequence[Sequence[sp.Expr]] = (),
    node_outputs: Sequence[str] = (),
) -> TaylorDecomposition:
    """Decompose x' = rhs(x, p) (and extra outputs, e.g. quadrature integrands) into nodes.

    ``alt_rhs``: other right-hand sides the same states may follow (the regions of a piecewise
    model; given as outputs too), so degree bounds hold for all of them. Outputs named in
    ``node_outputs`` are nodes even where constant (a constant becomes a `const` node), so that
    they can be selected per lane by node index.
    """
    rhs = [sp.sympify(e) for e in rhs]
    b = _Builder(states, params, [rhs, *alt_rhs])
    rhs_ops = tuple(b.series(e) for e in rhs)
    outs = {k: tuple(b.series(sp.sympify(e)) for e in v) for k, v in (outputs or {}).items()}
    for k in node_outputs:
        outs[k] = tuple(Operand(b.as_node(o)) for o in outs[k])
    return _prune(TaylorDecomposition(tuple(states), tuple(params), tuple(b.nodes), rhs_ops, outs))


def needed(nodes: Sequence[Node], roots) -> set[int]:
    """The nodes that ``roots`` (node indices) read, themselves included: their arguments and
    the partners of their sine-cosine pairs, transitively."""
    need: set[int] = set()
    stack = list(roots)
    while stack:
        k = stack.pop()
        if k in need:
            continue
        need.add(k)
        stack.extend(nodes[k].args)
        if nodes[k].partner >= 0:
            stack.append(nodes[k].partner)
    return need


def _prune(d: TaylorDecomposition) -> TaylorDecomposition:
    """Drop nodes no output needs (left behind by flattening) and renumber the rest."""
    roots = [o.node for ops in (d.rhs, *d.outputs.values()) for o in ops if not o.is_const]
    need = needed(d.nodes, roots) | set(range(len(d.states)))
    keep = sorted(need)
    new = {old: i for i, old in enumerate(keep)}
    nodes = []
    for old in keep:
        nd = d.nodes[old]
        partner = new[nd.partner] if nd.partner >= 0 else -1
        nodes.append(replace(nd, args=tuple(new[a] for a in nd.args), partner=partner))

    def ren(o: Operand) -> Operand:
        return o if o.is_const else Operand(new[o.node])

    outs = {k: tuple(map(ren, v)) for k, v in d.outputs.items()}
    return TaylorDecomposition(d.states, d.params, tuple(nodes), tuple(map(ren, d.rhs)), outs)


def evaluate(decomp: TaylorDecomposition, state: Sequence, params: Sequence, order: int):
    """Taylor coefficients (order+1 per state) by the same recurrences in Python floats or
    mpmath numbers: a readable twin of the generated C, used to debug the emitter. It keeps
    every term of a cut sine-cosine pair (`TRIG_TRUNCATION`), where the C stops."""
    import mpmath

    subs = dict(zip(decomp.params, params, strict=True))
    nodes = decomp.nodes
    c: list[list] = [[mpmath.mpf(0)] * (order + 1) for _ in nodes]

    def kval(e):
        return mpmath.mpf(sp.N(sp.sympify(e).subs(subs), mpmath.mp.dps + 5))

    def out_coeff(o: Operand, n: int):
        if o.is_const:
            return kval(o.const) if n == 0 else mpmath.mpf(0)
        return c[o.node][n]

    for i, v in enumerate(state):
        c[i][0] = mpmath.mpf(v)
    for n in range(order + 1):
        if n > 0:
            for i, o in enumerate(decomp.rhs):
                c[i][n] = out_coeff(o, n - 1) / n
        for k, nd in enumerate(nodes):
            if nd.op == "var" or (nd.op == "cos"):
                continue
            a = [c[j] for j in nd.args]
            if nd.op == "const":
                c[k][n] = kval(nd.consts[0]) if n == 0 else 0
            elif nd.op == "lin":
                c[k][n] = sum(kval(w) * x[n] for w, x in zip(nd.consts[:-1], a, strict=True))
                if n == 0:
                    c[k][n] += kval(nd.consts[-1])
            elif nd.op == "mul":
                c[k][n] = sum(a[0][j] * a[1][n - j] for j in range(n + 1))
            elif nd.op == "sqr":
                c[k][n] = sum(a[0][j] * a[0][n - j] for j in range(n + 1))
            elif nd.op in ("sqrt", "pow"):
                al = mpmath.mpf(0.5) if nd.op == "sqrt" else kval(nd.consts[0])
                if n == 0:
                    c[k][0] = a[0][0] ** al
                else:
                    s = sum((n * al - j * (al + 1)) * a[0][n - j] * c[k][j] for j in range(n))
                    c[k][n] = s / (n * a[0][0])
            elif nd.op == "div":
                q = a[0][n] - sum(a[1][j] * c[k][n - j] for j in range(1, n + 1))
                c[k][n] = q / a[1][0]
            elif nd.op == "sin":
                p = nd.partner
                if n == 0:
                    c[k][0], c[p][0] = mpmath.sin(a[0][0]), mpmath.cos(a[0][0])
                else:
                    c[k][n] = sum(j * a[0][j] * c[p][n - j] for j in range(1, n + 1)) / n
                    c[p][n] = -sum(j * a[0][j] * c[k][n - j] for j in range(1, n + 1)) / n
            elif nd.op == "exp":
                if n == 0:
                    c[k][0] = mpmath.exp(a[0][0])
                else:
                    c[k][n] = sum(j * a[0][j] * c[k][n - j] for j in range(1, n + 1)) / n
            elif nd.op == "atan2":
                yy, xx, d = a
                if n == 0:
                    c[k][0] = mpmath.atan2(yy[0], xx[0])
                else:
                    s = sum(j * (xx[n - j] * yy[j] - yy[n - j] * xx[j]) for j in range(1, n + 1))
                    s -= sum(j * c[k][j] * d[n - j] for j in range(1, n))
                    c[k][n] = s / (n * d[0])
            else:  # pragma: no cover - OPS is closed
                raise AssertionError(nd.op)
    return [[c[i][n] for n in range(order + 1)] for i in range(len(decomp.states))]
