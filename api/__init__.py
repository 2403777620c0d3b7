"""lieavg: Lie-series averaging of a two-panel solar sail's attitude out of its orbit.

The public API (docs/api.md)::

    import lieavg
    case = lieavg.Case.from_keywords(alpha_deg=40, m_b=50, a_km=12000, e=0.1)
    run = lieavg.simulate(case, model="full", phi0=0.2, years=0.004)
    run.crossings, run.final_state, run.arrays["elements"]
    lieavg.area_factors(case, order=8, J=0.05).A_eff
    lieavg.compare(case, orders=[1, 4, 8], gravity_gradient=False).orders

Names resolve on first use, so ``import lieavg`` stays light.
"""

from __future__ import annotations

from lieavg.symbolic import __version__ as __version__  # one version string, no SymPy import

__all__ = [
    "Case",
    "CaseError",
    "Orbit",
    "Result",
    "System",
    "SystemDefinitionError",
    "SystemResult",
    "area_factors",
    "compare",
    "simulate",
    "systems",
]

_FROM = {
    "Case": "lieavg.runtime.case",
    "CaseError": "lieavg.runtime.case",
    "Orbit": "lieavg.runtime.case",
    "Result": "lieavg.runtime.api",
    "area_factors": "lieavg.runtime.api",
    "compare": "lieavg.runtime.api",
    "simulate": "lieavg.runtime.api",
    "System": "lieavg.runtime.system_run",
    "SystemResult": "lieavg.runtime.system_run",
    "SystemDefinitionError": "lieavg.symbolic.system",
}


def __getattr__(name: str):
    if name == "systems":
        import importlib

        value = importlib.import_module("lieavg.systems")
        globals()[name] = value
        return value
    if name in _FROM:
        import importlib

        value = getattr(importlib.import_module(_FROM[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'lieavg' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *__all__])
