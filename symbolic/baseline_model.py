"""The paper's own averaged model (Eq. 38): a constant area factor A_eff along -u, no transverse
term. Used as the baseline of the order study, fed with A_eff* of a full run or with Eq. 34."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import sympy as sp

from .averaged_model import J, averaged_model
from .model import OdeModel

A_eff = sp.Symbol("A_eff", positive=True)


@cache
def constant_area_model() -> OdeModel:
    """Eq. 38: states (x, y, vx, vy, lam), params (alpha, eta, eps, c2, c3, c4, nsun, A_eff)."""
    m = averaged_model(1, factors=lambda order, gg: (J, sp.S.Zero), frequency=sp.S.Zero)
    return replace(
        m,
        name="averaged_const",
        description="Eq. 38: averaged orbit with a constant area factor A_eff, slow time",
        params=m.params[:-1] + (A_eff,),
        rhs=tuple(e.subs(J, A_eff) for e in m.rhs),
        observables={},
    )
