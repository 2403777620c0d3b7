"""C source of the runtime's Taylor integrator for one model, from ``templates/taylor.c.j2``.

The model's rhs and its quadrature integrands (the same observables as the DOP853 path: Phibar
and the SRP factors a_u, a_perp for the full model in G) are decomposed into elementary
operations (`symbolic.taylor_decompose`); this module prints, for each node, the C of its
order-0 value and of its order-n recurrence, and renders the template around them: the
parameter-only constants, the step-size control, events on the step polynomial and the
lane-batched driver. ``real`` picks the floating-point type (``LIEAVG_REAL``; "long double" for
reference runs); literals are printed through the ``RL()`` macro so they keep that precision.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import sympy as sp

from . import __version__, model
from .codegen_common import event_context, interface_enums
from .emit_c import CPrinter, environment
from .hashing import sha256_text
from .names import has_attitude
from .sources import IntegratorSource
from .taylor_decompose import (
    INF,
    TRIG_TRUNCATION,
    Operand,
    TaylorDecomposition,
    decompose,
    needed,
)

PMAX = 32  # highest Taylor order the generated code supports (tol ~ 1e-27)
# Default order of the models with the attitude (see `order_gain`): ceil(ORDER_GAIN ln(1/E)).
ORDER_GAIN = 0.65
# the radius of convergence is estimated from this many trailing orders (Jorba and Zou: 2)
RHO_ORDERS = 4


def jz_order(tol: float) -> int:
    """Jorba and Zou's Taylor order for a tolerance: ceil(-ln(tol) / 2 + 1), at least 2."""
    return max(2, math.ceil(-math.log(tol) / 2 + 1))


def local_error_log(tol: float) -> float:
    """ln E, the local error target at tolerance tol: what Jorba and Zou's step
    rho e^-2 e^(-0.7/(q-1)) allows at their order q, E = exp(-q (2 + 0.7/(q-1)))."""
    q = jz_order(tol)
    return -q * (2 + 0.7 / (q - 1))


def order_gain(m: model.OdeModel) -> float:
    """The default order's gain for a model: ORDER_GAIN where the attitude is a state, else 0
    (Jorba and Zou's order). Their p ~ ln(1/E) / 2 is the optimum when a step costs ~p^2. With
    the attitude, every step samples three event functions and a Phi upcrossing falls in every
    few: the step costs about linearly in p, whose optimum is higher. On the averaged model q
    was the fastest at the error it needs (measured: docs/taylor.md, decisions)."""
    return ORDER_GAIN if has_attitude(m.state_names) else 0.0


def taylor_order(tol: float, gain: float) -> int:
    """The generated integrator's default order at tolerance tol (before clamping to 2..PMAX):
    ceil(gain ln(1/E)), at least Jorba and Zou's q (gain 0: q). The step is rho E^(1/p) at any
    order p, so the order is the cost choice and E the accuracy one. Same formula, in the same
    double arithmetic, as the C driver."""
    q = jz_order(tol)
    return max(q, math.ceil(-gain * local_error_log(tol))) if gain > 0 else q


REALS = ("double", "long double")


def _literal(v: sp.Expr) -> str:
    """A numeric literal at full precision of either real type, through RL()."""
    if v.is_Integer:
        s = f"RL({abs(int(v))}.0)"
    elif v.is_Rational:
        s = f"(RL({abs(v.p)}.0) / RL({v.q}.0))"
    else:
        s = f"RL({sp.N(abs(v), 36)})"
    return f"(-{s})" if v < 0 else s


class _Printer(CPrinter):
    """The model printer (`emit_c`) for the Taylor constants: parameters as p[i], literals
    through RL() (so long double keeps their precision), small positive powers as products."""

    def _print_Integer(self, expr):  # noqa: N802 - SymPy's printer protocol
        return _literal(expr)

    def _print_Rational(self, expr):  # noqa: N802
        return _literal(expr)

    def _print_Float(self, expr):  # noqa: N802
        return _literal(expr)

    def _print_NumberSymbol(self, expr):  # noqa: N802
        return _literal(sp.Float(expr.evalf(40), 40))

    _print_Pi = _print_NumberSymbol
    _print_Exp1 = _print_NumberSymbol

    def _print_Pow(self, expr):  # noqa: N802
        if expr.exp == sp.Rational(1, 2):
            return f"sqrt({self._print(expr.base)})"
        if expr.exp.is_Integer and 0 < expr.exp <= 4:
            b = self.parenthesize(expr.base, 100)
            return "(" + "*".join([b] * int(expr.exp)) + ")"
        return f"pow({self._print(expr.base)}, {self._print(expr.exp)})"


def _pow0(a: str, e: sp.Expr) -> str:
    """a^e at order 0: integer and half-integer exponents by sqrt and products (these
    vectorize; pow() is a scalar library call)."""
    k = 2 * e
    if k.is_Integer and 0 < abs(k) <= 12:
        base, m = (f"sqrt({a})", abs(int(k))) if k % 2 else (a, abs(int(k)) // 2)
        prod = "*".join([base] * m)
        return f"(1 / ({prod}))" if e < 0 else f"({prod})"
    return f"pow({a}, {_literal(e)})"


def _lo(n_minus: int) -> str:
    """max(0, n - d) for a degree bound d (INF: 0)."""
    return "0" if n_minus >= INF else f"(n > {n_minus} ? n - {n_minus} : 0)"


def _hi(d: int) -> str:
    return "n" if d >= INF else f"(n < {d} ? n : {d})"


class _Code:
    """C lines of one decomposition."""

    def __init__(
        self,
        d: TaylorDecomposition,
        rhs_sets: list[tuple[Operand, ...]],
        quad_sets: list[tuple[Operand, ...]],
    ):
        self.d = d
        self.rhs_sets = rhs_sets  # one per region (a single one for smooth models)
        self.quad_sets = quad_sets
        consts = d.constants()
        self.kidx = {c: i for i, c in enumerate(consts)}
        self.consts = consts
        self.fused = self._fused()
        self.masks = self._region_masks()

    def weight(self, w: sp.Expr, K: Callable[[int], str]) -> str:
        return _literal(w) if w.is_Number else K(self.kidx[w])

    def operand(self, o: Operand, V: Callable[[int], str], K: Callable[[int], str]) -> str:
        return self.weight(o.const, K) if o.is_const else V(o.node)

    def const_code(self, printer: _Printer) -> list[str]:
        if not self.consts:
            return []
        subs, reduced = sp.cse(self.consts, symbols=sp.numbered_symbols("k"), order="canonical")
        lines = [f"const R {s} = {printer.doprint(e)};" for s, e in subs]
        lines += [f"k[{i}] = {printer.doprint(e)};" for i, e in enumerate(reduced)]
        return lines

    def order0(self, V, K, A, vector_trig: bool = False) -> list[str]:
        """Order-0 lines; ``vector_trig``: sin/cos by the template's branch-free kernels."""
        sin, cos = ("SIN0", "COS0") if vector_trig else ("sin", "cos")
        out = []
        for i, nd in enumerate(self.d.nodes):
            a = [V(j) for j in nd.args]
            op = nd.op
            if op == "var" or op == "cos":
                continue
            if op == "const":
                out.append(f"{V(i)} = {self.weight(nd.consts[0], K)};")
            elif op == "lin":
                terms = [
                    f"{self.weight(w, K)} * {x}" for w, x in zip(nd.consts[:-1], a, strict=True)
                ]
                off = nd.consts[-1]
                if off != 0:
                    terms.append(self.weight(off, K))
                out.append(f"{V(i)} = {' + '.join(terms)};")
            elif op == "mul":
                out.append(f"{V(i)} = {a[0]} * {a[1]};")
            elif op == "sqr":
                out.append(f"{V(i)} = {a[0]} * {a[0]};")
            elif op == "sqrt":
                out.append(f"{V(i)} = sqrt({a[0]}); {A(i)} = 1 / (2 * {V(i)});")
            elif op == "pow":
                out.append(f"{V(i)} = {_pow0(a[0], nd.consts[0])}; {A(i)} = 1 / {a[0]};")
            elif op == "div":
                out.append(f"{A(i)} = 1 / {a[1]}; {V(i)} = {a[0]} * {A(i)};")
            elif op == "sin":
                out.append(f"{V(i)} = {sin}({a[0]}); {V(nd.partner)} = {cos}({a[0]});")
            elif op == "exp":
                out.append(f"{V(i)} = exp({a[0]});")
            elif op == "atan2":
                at = "ATAN20" if vector_trig else "atan2"
                out.append(f"{V(i)} = {at}({a[0]}, {a[1]}); {A(i)} = 1 / {a[2]};")
            else:  # pragma: no cover - the decomposition's ops are closed
                raise AssertionError(op)
        return out

    def trig_fixup(self, V) -> list[str]:
        """Lanes whose sine argument is beyond the kernels' range: redo them with libm."""
        lines = []
        for i, nd in enumerate(self.d.nodes):
            if nd.op == "sin":
                a = V(nd.args[0])
                lines.append(
                    f"for (l = 0; l < W; ++l) if (!(fabs({a}) < 1e6)) "
                    f"{{ {V(i)} = sin({a}); {V(nd.partner)} = cos({a}); }}"
                )
        return lines

    def var_slots(self) -> list[tuple[int, list[Operand]]]:
        """(slot, its derivative's operand in each region) for the states and quadratures."""
        d = self.d
        slots = [(i, [r[i] for r in self.rhs_sets]) for i in range(len(d.states))]
        nq = len(self.quad_sets[0])
        return slots + [(len(d.nodes) + q, [r[q] for r in self.quad_sets]) for q in range(nq)]

    def _fused(self) -> set[int]:
        """Linear combinations used only as the derivative of states or quadratures (the same
        in every region): the state update computes them from their operands, so their slots
        are never written or read (a smaller cache footprint, one pass less per order)."""
        d = self.d
        blocked = {j for nd in d.nodes for j in nd.args}
        var_sets = [*self.rhs_sets, *self.quad_sets]
        for ops in d.outputs.values():
            if ops not in var_sets:  # switching functions and other outputs
                blocked |= {o.node for o in ops if not o.is_const}
        cand = set()
        for _, ops in self.var_slots():
            if any(x != ops[0] for x in ops):
                blocked |= {x.node for x in ops if not x.is_const}
            elif not ops[0].is_const:
                cand.add(ops[0].node)
        return {j for j in cand if d.nodes[j].op == "lin" and j not in blocked}

    def _region_masks(self) -> list[int]:
        """Per node, the bit mask of the regions whose rhs, integrands or switching functions
        need it (one region: none). The order-n recurrences of a node run only while a lane is
        in one of its regions: the coefficients start afresh at every step, and a node a region
        needs reads only nodes that region needs."""
        d, n_reg = self.d, len(self.rhs_sets)
        if n_reg == 1:
            return []
        switch = [o.node for o in d.outputs.get("switch", ()) if not o.is_const]
        masks = [0] * len(d.nodes)
        for r in range(n_reg):
            roots = [o.node for o in (*self.rhs_sets[r], *self.quad_sets[r]) if not o.is_const]
            for k in needed(d.nodes, [*roots, *switch, *range(len(d.states))]):
                masks[k] |= 1 << r
        return masks

    def var_code(self) -> list[str]:
        lines = []
        d = self.d
        for i, ops in self.var_slots():
            o = ops[0]
            if any(x != o for x in ops):  # region-dependent: the lane's region picks the node
                src = ", ".join(str(x.node) for x in ops)
                lines.append(
                    f"{{ static const int SRC[] = {{ {src} }}; "
                    f"LANELOOP CF({i})[n * W + l] = CF(SRC[reg[l]])[(n - 1) * W + l] * invn; }}"
                )
            elif o.is_const:
                if o.const != 0:
                    w = self.weight(o.const, lambda k: f"K[{k} * W + l]")
                    lines.append(f"if (n == 1) LANELOOP CF({i})[W + l] = {w};")
            elif o.node in self.fused:
                nd = d.nodes[o.node]
                w = [self.weight(c, lambda k: f"K[{k} * W + l]") for c in nd.consts]
                terms = zip(w[:-1], nd.args, strict=True)
                expr = " + ".join(f"{wk} * CF({a})[(n - 1) * W + l]" for wk, a in terms)
                if nd.consts[-1] != 0:  # the offset enters at order 0 only
                    expr += f" + (n == 1 ? {w[-1]} : RL(0.0))"
                lines.append(f"LANELOOP CF({i})[n * W + l] = ({expr}) * invn;")
            else:
                lines.append(f"LANELOOP CF({i})[n * W + l] = CF({o.node})[(n - 1) * W + l] * invn;")
        return lines

    def ordern(self) -> list[str]:
        out = []
        nodes = self.d.nodes
        every = (1 << len(self.rhs_sets)) - 1  # a node every region needs runs unmasked
        for i, nd in enumerate(nodes):
            op, a = nd.op, nd.args
            if op in ("var", "cos", "const") or i in self.fused:
                continue
            deg = [nodes[j].degree for j in a]
            if op == "lin":
                terms = [
                    f"{self.weight(w, lambda k: f'K[{k} * W + l]')} * CF({j})[n * W + l]"
                    for w, j in zip(nd.consts[:-1], a, strict=True)
                ]
                line = f"LANELOOP CF({i})[n * W + l] = {' + '.join(terms)};"
            elif op == "mul":
                lo, hi = _lo(deg[1]), _hi(deg[0])
                line = f"tz_mul(CF({i}), CF({a[0]}), CF({a[1]}), n, {lo}, {hi});"
            elif op == "sqr":
                line = f"tz_sqr(CF({i}), CF({a[0]}), n);"
            elif op == "sqrt":
                line = f"tz_sqrt(CF({i}), CF({a[0]}), AUXP({i}), n);"
            elif op == "pow":
                e = _literal(nd.consts[0])
                line = f"tz_pow(CF({i}), CF({a[0]}), AUXP({i}), {e}, n, {_lo(deg[0])}, invn);"
            elif op == "div":
                line = f"tz_div(CF({i}), CF({a[0]}), CF({a[1]}), AUXP({i}), n, {_hi(deg[1])});"
            elif op == "sin":
                hi = _hi(deg[0])
                line = f"tz_sincos(CF({i}), CF({nd.partner}), CF({a[0]}), n, {hi}, invn);"
            elif op == "exp":
                line = f"tz_exp(CF({i}), CF({a[0]}), n, {_hi(deg[0])}, invn);"
            elif op == "atan2":
                line = f"tz_atan2(CF({i}), CF({a[0]}), CF({a[1]}), CF({a[2]}), AUXP({i}), n, invn);"
            else:  # pragma: no cover
                raise AssertionError(op)
            if nd.degree < INF:  # higher coefficients are zero (the workspace starts zeroed)
                line = f"if (n <= {nd.degree}) {{ {line} }}"
            if self.masks and self.masks[i] != every:  # only while a lane is in its regions
                line = f"if (rmask & {self.masks[i]}u) {{ {line} }}"
            out.append(line)
        return out


def model_for_taylor(m: model.OdeModel) -> tuple[dict[str, sp.Expr], bool]:
    """The quadratures the model declares (for the piecewise model its model-level ones, region
    0's: each region gives its own) and whether it has a guard."""
    return dict(m.quadratures), m.guard is not None


def taylor_source(
    m: model.OdeModel, *, real: str = "double", lanes: int = 1, with_coeffs: bool = True
) -> IntegratorSource:
    """Render the Taylor integrator of ``m`` (full_g, full_piecewise or an averaged model) with
    ``lanes`` lanes.

    The entry point is ``lieavg_<model>_taylor``; with ``with_coeffs`` the source also exports
    ``_taylor_coeffs`` (coefficients at a state), ``_taylor_rhs`` and ``_taylor_info``.
    """
    if real not in REALS:
        raise ValueError(f"real must be one of {REALS}, got {real!r}")
    if not isinstance(lanes, int) or not 1 <= lanes <= 64:
        raise ValueError(f"lanes must be an integer in 1..64, got {lanes!r}")
    quad, guard = model_for_taylor(m)
    quad = {k: m.closed(e) for k, e in quad.items()}
    events = event_context(m)
    # the guard's limit (a parameter) is a constant of the decomposition
    limit_sym = m.params[events["guard"]["limit"]] if guard else None
    extra = {"guard": [limit_sym]} if guard else {}
    regions = sorted(m.regions, key=lambda r: r.index)
    if regions:  # all regions in one decomposition; each lane follows its own region
        outs = {"switch": list(m.switching)}
        for r in regions:
            outs[f"rhs{r.index}"] = list(r.rhs)
            outs[f"quad{r.index}"] = list(r.quadratures)
        keys = [k for k in outs if k != "switch"]
        d = decompose(m.states, m.params, regions[0].rhs, outs,
                      alt_rhs=[r.rhs for r in regions], node_outputs=keys)  # fmt: skip
        rhs_sets = [d.outputs[f"rhs{r.index}"] for r in regions]
        quad_sets = [d.outputs[f"quad{r.index}"] for r in regions]
        if any(o.is_const for o in d.outputs["switch"]):
            raise ValueError("switching functions must depend on the state")
    else:
        rhs = [m.closed(e) for e in m.rhs]  # the decomposition shares what SymPy shares
        d = decompose(m.states, m.params, rhs, {"quad": list(quad.values()), **extra})
        rhs_sets, quad_sets = [d.rhs], [d.outputs["quad"]]
    code = _Code(d, rhs_sets, quad_sets)
    names = m.state_names
    pnames = {s: f"((R)p[{i}])" for i, s in enumerate(m.params)}
    ns = len(names)
    sfx = "" if real == "double" else "_ld"

    def vb(i: int) -> str:
        return f"CF({i})[l]"

    def kb(i: int) -> str:
        return f"K[{i} * W + l]"

    def ab(i: int) -> str:
        return f"aux[{i} * W + l]"

    def vs(i: int) -> str:
        return f"v[{i}]"

    def ks(i: int) -> str:
        return f"k[{i}]"

    def as_(i: int) -> str:
        return f"a[{i}]"

    def per_region(sets, fmt) -> list[str]:
        if len(sets) == 1:
            return [fmt(i, o) for i, o in enumerate(sets[0])]
        lines = ["switch (region) {"]
        for r, ops in enumerate(sets):  # the last region is the default (regions: 0..NREG-1)
            lines.append(f"case {r}:" if r < len(sets) - 1 else "default:")
            lines += ["    " + fmt(i, o) for i, o in enumerate(ops)] + ["    break;"]
        return lines + ["}"]

    rhs0 = per_region(rhs_sets, lambda i, o: f"out[{i}] = (double)({code.operand(o, vs, ks)});")
    integrand = per_region(quad_sets, lambda q, o: f"dq[{q}] = {code.operand(o, vs, ks)};")
    sw_nodes = [o.node for o in d.outputs["switch"]] if regions else []
    crossings = events["crossings"]
    # the slots whose polynomials are checked for events, in this order: the recorded
    # crossings' states, the guard's state, the period's state, the switching functions' nodes;
    # at_zero 0 for the guard's (its events are at state = +-limit), 1 for events at zero
    slot_of_event: list[tuple[int, int]] = [(c["i"], 1) for c in crossings]
    slots = {"guard_slot": -1, "period_slot": -1}
    if guard:
        slots["guard_slot"] = len(slot_of_event)
        slot_of_event.append((events["guard"]["i"], 0))
    if events["period"] >= 0:
        slots["period_slot"] = len(slot_of_event)
        slot_of_event.append((events["period"], 1))
    slots["sw_slot"] = len(slot_of_event)
    slot_of_event += [(node, 1) for node in sw_nodes]
    ctx = {
        "version": __version__,
        "model": m.name,
        "suffix": sfx,
        "real": real,
        "literal_macro": "x" if real == "double" else "x##L",
        "lanes": lanes,
        "pmax": PMAX,
        "order_gain": repr(order_gain(m)),
        "rho_orders": RHO_ORDERS,
        "ns": ns,
        "nq": len(quad),
        "quad_names": list(quad) or ["none"],
        "n_nodes": len(d.nodes),
        "n_consts": len(code.consts),
        "n_consts_alloc": max(1, len(code.consts)),
        "const_code": code.const_code(_Printer(pnames)),
        "order0_code": code.order0(vb, kb, ab, vector_trig=True),
        "order0_fixup": code.trig_fixup(vb),
        "order0_scalar": code.order0(vs, ks, as_),
        "var_code": code.var_code(),
        "ordern_code": code.ordern(),
        "integrand_code": integrand,
        "piecewise": bool(regions),
        "region_masks": bool(code.masks),
        "n_regions": max(1, len(regions)),
        "region_lit": [[int(v) for v in r.lit] for r in regions] or [[1, 1]],
        "sw_nodes": sw_nodes,
        "rhs0_code": rhs0,
        "with_coeffs": with_coeffs,
        "ops": sorted({nd.op for nd in d.nodes}),
        "interface_enums": interface_enums(),
        **events,
        **slots,
        "event_slots": [i for i, _ in slot_of_event],
        "event_at_zero": [z for _, z in slot_of_event],
        "limit_const": code.kidx[limit_sym] if guard else -1,
        # the arguments of the cut sine-cosine pairs, whose rates cap the step
        "trig_args": sorted({nd.args[0] for nd in d.nodes if nd.op == "sin" and nd.truncated}),
        "trig_order": TRIG_TRUNCATION,
        "trig_factorial": math.factorial(TRIG_TRUNCATION + 1),
    }
    ctx["input_hash"] = sha256_text(sorted(ctx.items()))
    text = environment(trim_blocks=False).get_template("taylor.c.j2").render(**ctx)
    fname = f"lieavg_{m.name}_taylor{sfx}_w{lanes}.c"
    return IntegratorSource(
        model=m.name,
        state_names=names,
        param_names=m.param_names,
        quad_names=tuple(quad),
        guard=guard,
        crossings=tuple(c.name for c in m.crossings),
        sources={fname: text},
        input_hash=ctx["input_hash"],
    )
