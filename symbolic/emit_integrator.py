"""C source of the runtime's DOP853 integrator for one model, from ``templates/dop853.c.j2``.

The integrator is compiled in one translation unit with the model's generated C (so the
compiler can inline the right-hand side). It carries the quadratures the model declares
(`model.OdeModel.quadratures`: time integrals for averages over a run) as extra states.
"""

from __future__ import annotations

from dataclasses import replace

import sympy as sp
from scipy.integrate._ivp import dop853_coefficients as dp

from . import __version__, model
from .codegen_common import event_context, interface_enums
from .emit_c import emit_c_program, render
from .hashing import sha256_text
from .sources import IntegratorSource


def _lit(v: float) -> str:
    return repr(float(v))


def _augmented(m: model.OdeModel, quad: dict[str, sp.Expr], region_quad) -> model.OdeModel:
    """The model with its quadrature integrands as extra states' right-hand sides."""
    qsyms = tuple(sp.Symbol(f"q_{name}", real=True) for name in quad)
    regions = tuple(replace(r, rhs=r.rhs + tuple(region_quad(r))) for r in m.regions)
    return replace(
        m,
        name=f"{m.name}_q",
        description=m.description + ", with quadratures of " + ", ".join(quad),
        states=m.states + qsyms,
        rhs=m.rhs + tuple(quad.values()),
        regions=regions,
    )


def with_quadratures(m: model.OdeModel) -> tuple[dict[str, sp.Expr], model.OdeModel]:
    """The quadratures the model declares ({name: integrand}) and the model augmented with
    them (a piecewise model's regions with their own integrands)."""
    if not m.quadratures:
        return {}, m
    quad = dict(m.quadratures)
    return quad, _augmented(m, quad, lambda r: r.quadratures)


def integrator_source(m: model.OdeModel) -> IntegratorSource:
    """Render the integrator for ``m`` (full_g, full_piecewise or an averaged model)."""
    names = m.state_names
    piecewise = bool(m.regions)
    quad, aug = with_quadratures(m)
    emitted = emit_c_program(aug)
    aug_sources, header, csrc = emitted.sources, emitted.header, emitted.source
    ctx = {
        "version": __version__,
        "model": m.name,
        "amodel": aug.name,
        "ns": len(names),
        "nq": len(quad),
        "quad_names": list(quad) or ["none"],
        "n_cache": max(1, emitted.n_cache),  # a compile-time constant here
        "piecewise": piecewise,
        "n_regions": len(m.regions),
        "region_lit": [[int(v) for v in r.lit] for r in m.regions],
        **event_context(m),
        "interface_enums": interface_enums(),
        "C": [_lit(v) for v in dp.C[:16]],
        "A": [[_lit(v) for v in row] for row in dp.A[:16, :16]],
        "B": [_lit(v) for v in dp.B],
        "E3": [_lit(v) for v in dp.E3],
        "E5": [_lit(v) for v in dp.E5],
        "D": [[_lit(v) for v in row] for row in dp.D],
    }
    ctx["input_hash"] = sha256_text(sorted(aug_sources.items()), sorted(ctx.items()))
    text = render("dop853.c.j2", **ctx)
    # one self-contained translation unit: header, model (rhs inlinable), integrator
    body = aug_sources[csrc].replace(f'#include "{header}"', f"/* {header}: above */")
    unit = aug_sources[header] + "\n" + body + "\n" + text
    return IntegratorSource(
        model=m.name,
        state_names=names,
        param_names=m.param_names,
        quad_names=tuple(quad),
        guard=m.guard is not None,
        crossings=tuple(c.name for c in m.crossings),
        sources={f"lieavg_{m.name}_dop853.c": unit},
        input_hash=ctx["input_hash"],
    )
