"""C source of the runtime's DOP853 integrator for one model, from ``templates/dop853.c.j2``.

The integrator is compiled in one translation unit with the model's generated C (so the
compiler can inline the right-hand side). It carries quadrature states, time integrals of
observables of the model, used for time averages: for the full model in G these are Phibar
and the SRP factors a_u, a_perp (so A_eff* = -<a_u>).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from scipy.integrate._ivp import dop853_coefficients as dp
from sympy.printing.c import C99CodePrinter

from . import __version__, model
from .codegen_common import sha256_text
from .emit_c import emit_c, render

STOP_REASONS = {
    0: "done",
    1: "guard",
    2: "max_steps",
    3: "step_underflow",
    4: "records_full",
    5: "rhs_error",
    6: "nonfinite",
}


@dataclass(frozen=True)
class IntegratorSource:
    """Everything the runtime needs to compile and call one model's integrator."""

    model: str
    state_names: tuple[str, ...]
    param_names: tuple[str, ...]
    quad_names: tuple[str, ...]
    guard: bool
    sources: dict[str, str]
    input_hash: str


def _lit(v: float) -> str:
    return repr(float(v))


def _quadrature_code(m: model.OdeModel, exprs: list[sp.Expr]) -> list[str]:
    names = {s: f"x[{i}]" for i, s in enumerate(m.states)}
    names |= {s: f"p[{i}]" for i, s in enumerate(m.params)}
    printer = C99CodePrinter({"math_macros": {}})
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("q"), order="canonical")
    lines = []
    rename = {s: sp.Symbol(n) for s, n in names.items()}
    for sym, e in subs:
        lines.append(f"const double {sym} = {printer.doprint(e.xreplace(rename))};")
    for i, e in enumerate(reduced):
        lines.append(f"dq[{i}] = {printer.doprint(e.xreplace(rename))};")
    return lines


def integrator_source(m: model.OdeModel) -> IntegratorSource:
    """Render the integrator for ``m`` (full_g, full_piecewise or an averaged model)."""
    names = m.state_names
    full = "phi" in names
    piecewise = bool(m.regions)
    quad_code: list[str] = []
    if piecewise:
        # the SRP factor depends on the region: one block of integrands per region
        quad = {"Phibar": None, "a_u": None, "a_perp": None}
        quad_code.append("switch (region) {")
        for r in m.regions:
            quad_code.append(f"case {r.index}: {{  /* {r.name} */")
            exprs = [m.observables["Phibar"], *r.srp]
            quad_code += ["    " + line for line in _quadrature_code(m, exprs)]
            quad_code += ["    break;", "}"]
        quad_code.append("default: break;")
        quad_code.append("}")
    elif full:
        a_u, a_perp = model.srp_factors_g()
        quad = {"Phibar": m.observables["Phibar"], "a_u": a_u, "a_perp": a_perp}
        quad_code = _quadrature_code(m, list(quad.values()))
    else:
        quad = {}
    model_sources = emit_c(m)
    ctx = {
        "version": __version__,
        "model": m.name,
        "ns": len(names),
        "nq": len(quad),
        "quad_names": list(quad) or ["none"],
        "quad_code": quad_code,
        "piecewise": piecewise,
        "n_regions": len(m.regions),
        "region_lit": [[int(v) for v in r.lit] for r in m.regions],
        "ix": names.index("x"),
        "iy": names.index("y"),
        "x_name": "x",
        "y_name": "y",
        "guard": full and not piecewise,
        "iphi": names.index("phi") if full else -1,
        "ifreq": names.index("Phi") if full else -1,
        "guard_alpha_index": m.param_names.index("alpha") if full else -1,
        "C": [_lit(v) for v in dp.C[:16]],
        "A": [[_lit(v) for v in row] for row in dp.A[:16, :16]],
        "B": [_lit(v) for v in dp.B],
        "E3": [_lit(v) for v in dp.E3],
        "E5": [_lit(v) for v in dp.E5],
        "D": [[_lit(v) for v in row] for row in dp.D],
    }
    ctx["input_hash"] = sha256_text(sorted(model_sources.items()), sorted(ctx.items()))
    text = render("dop853.c.j2", **ctx)
    header = f"lieavg_{m.name}.h"
    unit = f'#include "{header}"\n' + model_sources[f"lieavg_{m.name}.c"] + "\n" + text
    return IntegratorSource(
        model=m.name,
        state_names=names,
        param_names=m.param_names,
        quad_names=tuple(quad),
        guard=full and not piecewise,
        sources={header: model_sources[header], f"lieavg_{m.name}_dop853.c": unit},
        input_hash=ctx["input_hash"],
    )
