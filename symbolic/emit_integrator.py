"""C source of the runtime's DOP853 integrator for one model, from ``templates/dop853.c.j2``.

The integrator is compiled in one translation unit with the model's generated C (so the
compiler can inline the right-hand side). It carries quadrature states, time integrals of
observables of the model, used for time averages: for the full model in G these are Phibar
and the SRP factors a_u, a_perp (so A_eff* = -<a_u>).
"""

from __future__ import annotations

import re
from dataclasses import replace

import sympy as sp
from scipy.integrate._ivp import dop853_coefficients as dp

from . import __version__, model
from .codegen_common import sha256_text
from .emit_c import emit_c, render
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
    """The quadratures of a model ({name: integrand}) and the model augmented with them.

    Full models carry Phibar and the SRP factors a_u, a_perp (so A_eff* = -<a_u>); in the
    piecewise model the SRP factor is that of the region's lit panels. Averaged models: none.
    """
    if "phi" not in m.state_names:
        return {}, m
    a_u, a_perp = model.srp_factors_g()
    quad = {"Phibar": m.observables["Phibar"], "a_u": a_u, "a_perp": a_perp}
    return quad, _augmented(m, quad, lambda r: (m.observables["Phibar"], *r.srp))


def integrator_source(m: model.OdeModel) -> IntegratorSource:
    """Render the integrator for ``m`` (full_g, full_piecewise or an averaged model)."""
    names = m.state_names
    full = "phi" in names
    piecewise = bool(m.regions)
    quad, aug = with_quadratures(m)
    aug_sources = emit_c(aug)
    header, csrc = f"lieavg_{aug.name}.h", f"lieavg_{aug.name}.c"
    # the cache size, a compile-time constant here (the header exports it as a variable)
    found = re.search(rf"const int lieavg_{aug.name}_n_cache = (\d+);", aug_sources[csrc])
    if found is None:
        raise RuntimeError(f"no n_cache in the generated source of {aug.name}")
    ctx = {
        "version": __version__,
        "model": m.name,
        "amodel": aug.name,
        "ns": len(names),
        "nq": len(quad),
        "quad_names": list(quad) or ["none"],
        "n_cache": max(1, int(found.group(1))),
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
        guard=full and not piecewise,
        sources={f"lieavg_{m.name}_dop853.c": unit},
        input_hash=ctx["input_hash"],
    )
