"""C99 emitter: an `OdeModel` becomes one header and one source, rendered from templates.

ABI (for model names full_g, full_piecewise, averaged_n<N>; see the generated header):

    int lieavg_<m>_rhs(double t, const double *x, const double *p, double *dxdt);
    int lieavg_<m>_jac(double t, const double *x, const double *p, double *J);  /* row-major */
    extern const int lieavg_<m>_n_states, lieavg_<m>_n_params, lieavg_<m>_n_cache;
    extern const char *const lieavg_<m>_state_names[], *const lieavg_<m>_param_names[];

Parameter-only subexpressions (sin alpha, eps^2 c2, the SRP coefficients, ...) live in a cache
of ``n_cache`` doubles computed by ``lieavg_<m>_prepare(p, cache)``; ``*_rhs_prepared`` and
``*_jac_prepared`` take that cache and are what an integrator calls in its loop. The plain
``*_rhs``/``*_jac`` keep the standalone ABI: they reuse a thread-local copy of the cache keyed
by the bytes of ``p`` (recomputed only when the parameters change), or, on a compiler with no
thread-local storage, recompute it on every call. Either way one compiled file serves every
parameter set and is safe to call from several threads.
"""

from __future__ import annotations

import importlib.resources
from collections.abc import Sequence
from dataclasses import dataclass

import jinja2
import sympy as sp
from sympy.printing.c import C99CodePrinter

from .codegen_common import (
    GENERATOR_VERSION,
    Prepared,
    cse_program,
    prepare,
    prepare_defined,
    prune,
)
from .hashing import sha256_text
from .model import OdeModel


class CPrinter(C99CodePrinter):
    """The C99 printer of the generated code: symbols by the names given (p[i], k[j], ...),
    integer powers as products, numbers as round-trip double literals. The Taylor emitter's
    printer is this one with its own literals."""

    def __init__(self, names: dict[sp.Symbol, str]):
        super().__init__({"math_macros": {}})
        self._names = names

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        return self._names.get(expr, expr.name)

    def _print_Integer(self, expr: sp.Integer) -> str:
        return f"{int(expr)}.0"

    def _print_Rational(self, expr: sp.Rational) -> str:
        return repr(float(expr))

    def _print_Float(self, expr: sp.Float) -> str:
        return repr(float(expr))

    def _print_Pow(self, expr: sp.Pow) -> str:
        base, ex = expr.args
        if expr.is_number:
            return repr(float(expr))
        b = self.parenthesize(base, 100)  # always safe inside a product
        if ex == sp.S.Half:
            return f"sqrt({self._print(base)})"
        if ex == -sp.S.Half:
            return f"(1.0/sqrt({self._print(base)}))"
        if ex.is_Integer:
            n = int(ex)
            prod = "*".join([b] * abs(n))
            if n > 0:
                return prod if n == 1 else f"({prod})"
            return f"(1.0/({prod}))"
        return f"pow({self._print(base)}, {self._print(ex)})"

    def _print_NumberSymbol(self, expr: sp.Expr) -> str:
        return repr(float(expr))

    def _print_Exp1(self, expr: sp.Expr) -> str:
        return repr(float(expr))

    def _print_Pi(self, expr: sp.Expr) -> str:
        return repr(float(expr))


def _body(
    prep: Prepared,
    outputs: Sequence[sp.Expr],
    target: str,
    *,
    load_states: bool = True,
    zero_fill: bool = False,
    temp_prefix: str = "t",
) -> list[str]:
    """Statements: load used states, atoms and CSE temporaries, then the output assignments."""
    defs, reduced = cse_program(prep.state, outputs, temp_prefix)
    defs = prune(defs, reduced)
    used: set[sp.Symbol] = set()
    for _, e in defs:
        used |= e.free_symbols
    for o in reduced:
        used |= o.free_symbols
    names = {sym: f"k[{i}]" for i, (sym, _) in enumerate(prep.cache)}
    pr = CPrinter(names)
    lines = []
    if load_states:
        for i, s in enumerate(prep.states):
            if s in used:
                lines.append(f"const double {s.name} = xs[{i}];")
    for sym, e in defs:
        lines.append(f"const double {sym.name} = {pr.doprint(e)};")
    for i, o in enumerate(reduced):
        if o == 0 and not zero_fill:
            continue
        lines.append(f"{target}[{i}] = {pr.doprint(o)};")
    return lines


def _cache_body(prep: Prepared) -> list[str]:
    """The prepare function: parameters -> cache, with its own CSE (prefix u)."""
    pr_names: dict[sp.Symbol, str] = {}
    pr = CPrinter(pr_names)
    exprs = [e for _, e in prep.cache]
    defs, reduced = cse_program([], exprs, "u")
    used: set[sp.Symbol] = set()
    for _, e in defs:
        used |= e.free_symbols
    for o in reduced:
        used |= o.free_symbols
    lines = [f"const double {s.name} = p[{i}];" for i, s in enumerate(prep.params) if s in used]
    lines += [f"const double {s.name} = {pr.doprint(e)};" for s, e in defs]
    lines += [
        f"k[{i}] = {pr.doprint(o)};  /* {sp.sstr(e)} */"
        if len(sp.sstr(e)) < 60
        else f"k[{i}] = {pr.doprint(o)};"
        for i, (o, e) in enumerate(zip(reduced, exprs, strict=True))
    ]
    return lines


def environment(trim_blocks: bool = True) -> jinja2.Environment:
    """The strict Jinja2 environment of the templates (trim_blocks=False for templates that lay
    out their own whitespace, as the Taylor integrator's)."""
    root = importlib.resources.files("lieavg.templates")
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(root)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=trim_blocks,
        lstrip_blocks=trim_blocks,
        autoescape=False,
    )


MODEL_TEMPLATES = ("model.c.j2", "model.h.j2")


def template_sources(names: tuple[str, ...] | None = MODEL_TEMPLATES) -> dict[str, str]:
    """Text of the templates a model's files come from (part of their input hash); names=None:
    every template."""
    root = importlib.resources.files("lieavg.templates")
    if names is None:
        names = tuple(sorted(p.name for p in root.iterdir() if p.name.endswith(".j2")))
    return {name: root.joinpath(name).read_text() for name in names}


def render(template: str, **ctx: object) -> str:
    return environment().get_template(template).render(**ctx)


def model_input_hash(model: OdeModel, extra: object = None) -> str:
    """sha256 of everything a model's generated files depend on."""
    return sha256_text(
        GENERATOR_VERSION,
        model.name,
        model.description,
        model.states,
        model.params,
        model.rhs,
        [(r.name, r.index, r.lit, r.rhs) for r in model.regions],
        model.switching,
        sorted(model.observables.items()),
        extra,
        template_sources(),
        *([model.definitions] if model.definitions else []),  # the hashes of the others stay
    )


def jacobian(rhs: Sequence[sp.Expr], states: Sequence[sp.Symbol]) -> list[sp.Expr]:
    """Row-major entries of d rhs / d states (SymPy's Matrix.jacobian)."""
    return list(sp.Matrix(list(rhs)).jacobian(list(states)))


def defined_jacobian(
    model: OdeModel,
) -> tuple[list[sp.Expr], tuple[tuple[sp.Symbol, sp.Expr], ...]]:
    """Row-major d rhs / d states of a model with definitions, forward through them: the
    entries, and the definitions extended by each one's partial derivatives d<s>_d<u> in the
    earlier definitions u and its total derivatives d<s>_d<state> (the chain rule, each partial
    a value of the program once, not expanded into every entry)."""
    out: list[tuple[sp.Symbol, sp.Expr]] = []
    total: dict[tuple[sp.Symbol, sp.Symbol], sp.Expr] = {}  # (definition, state) -> derivative
    defined = [s for s, _ in model.definitions]
    for k, (s, e) in enumerate(model.definitions):
        out.append((s, e))
        partials = []
        used = sp.sympify(e).free_symbols
        for u in defined[:k]:
            if u in used and (pe := sp.diff(e, u)) != 0:
                if not (pe.is_Number or pe.is_Symbol):
                    out.append((sym := sp.Symbol(f"d{s.name}_d{u.name}", real=True), pe))
                    pe = sym
                partials.append((u, pe))
        for q in model.states:
            d = sp.diff(e, q) + sum((pe * total[u, q] for u, pe in partials if (u, q) in total),
                                    sp.S.Zero)  # fmt: skip
            if d != 0:
                out.append((sym := sp.Symbol(f"d{s.name}_d{q.name}", real=True), d))
                total[s, q] = sym
    entries = []
    for f in model.rhs:
        # each partial in an intermediate once, for every state
        used = sp.sympify(f).free_symbols
        partial = {s: sp.diff(f, s) for s in defined if s in used}
        for q in model.states:
            entries.append(sp.diff(f, q) + sum((partial[s] * total[s, q] for s in partial
                                                if (s, q) in total), sp.S.Zero))  # fmt: skip
    return entries, tuple(out)


def _rhs_programs(model: OdeModel, cache: list) -> tuple[Prepared, Prepared]:
    """The rhs and Jacobian programs; a model's definitions are computed once each."""
    if not model.definitions:
        rp = prepare(model.rhs, model.states, model.params, cache=cache)
        jp = prepare(jacobian(model.rhs, model.states), model.states, model.params, cache=cache)
        return rp, jp
    st, pa = model.states, model.params
    rp = prepare_defined(model.rhs, st, pa, model.definitions, cache=cache)
    entries, defs = defined_jacobian(model)
    return rp, prepare_defined(entries, st, pa, defs, cache=cache)


@dataclass(frozen=True)
class EmittedC:
    """A model's C files and what a caller needs to know about them without reading the C."""

    sources: dict[str, str]  # {lieavg_<model>.h, lieavg_<model>.c: text}
    header: str
    source: str
    n_cache: int  # doubles of the parameter cache (lieavg_<model>_n_cache)


def emit_c(model: OdeModel, *, comment: str = "", extra_hash: object = None) -> dict[str, str]:
    """{filename: text} for lieavg_<model>.h and lieavg_<model>.c."""
    return emit_c_program(model, comment=comment, extra_hash=extra_hash).sources


def emit_c_program(model: OdeModel, *, comment: str = "", extra_hash: object = None) -> EmittedC:
    """The C files of ``model`` with their metadata."""
    n = len(model.states)
    cache: list[tuple[sp.Symbol, sp.Expr]] = []
    piecewise = bool(model.regions)
    if piecewise and model.definitions:
        raise ValueError(f"{model.name}: definitions in a piecewise model are not supported")
    region_blocks = []
    if piecewise:
        for r in model.regions:
            rp = prepare(r.rhs, model.states, model.params, cache=cache)
            jp = prepare(jacobian(r.rhs, model.states), model.states, model.params, cache=cache)
            region_blocks.append(
                {
                    "name": r.name,
                    "index": r.index,
                    "lit": [int(v) for v in r.lit],
                    "rhs": _body(rp, rp.outputs, "dxdt", zero_fill=True),
                    "jac": _body(jp, jp.outputs, "jac_out", zero_fill=False),
                }
            )
        sp_ = prepare(model.switching, model.states, model.params, cache=cache)
        switching = _body(sp_, sp_.outputs, "s", zero_fill=True)
        rhs_body: list[str] = []
        jac_body: list[str] = []
    else:
        rp, jp = _rhs_programs(model, cache)
        rhs_body = _body(rp, rp.outputs, "dxdt", zero_fill=True)
        jac_body = _body(jp, jp.outputs, "jac_out", zero_fill=False)
        switching = []
    all_prep = Prepared(model.states, model.params, cache=cache)
    prepare_body = _cache_body(all_prep)
    input_hash = model_input_hash(model, extra_hash)
    comment = comment or model.header_note
    ctx = {
        "version": GENERATOR_VERSION,
        "input_hash": input_hash,
        "model": model.name,
        "description": model.description,
        "comment": comment,
        "states": list(model.state_names),
        "params": list(model.param_names),
        "n_states": n,
        "n_params": len(model.params),
        "n_cache": len(cache),
        "n_cache_alloc": max(1, len(cache)),
        "prepare_body": prepare_body,
        "rhs_body": rhs_body,
        "jac_body": jac_body,
        "piecewise": piecewise,
        "regions": region_blocks,
        "n_switching": len(model.switching),
        "switching_text": [sp.sstr(e) for e in model.switching],
        "switching_body": switching,
    }
    header, source = f"lieavg_{model.name}.h", f"lieavg_{model.name}.c"
    return EmittedC(
        sources={header: render("model.h.j2", **ctx), source: render("model.c.j2", **ctx)},
        header=header,
        source=source,
        n_cache=len(cache),
    )
