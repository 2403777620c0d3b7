"""The mean action J whose averaged Phibar equals a measured time average.

With the gravity gradient on, the attitude of a run does not keep the mean action of its
initial condition (the torque pumps it), so comparing the run's A_eff* with A_eff^(N)(J_0) is
unfair. The paper compares with Eq. 34 at the run's <Phibar>; the series analogue is
A_eff^(N)(J*) with <Phibar>^(N)(J*) = <Phibar>_run, solved here.
"""

from __future__ import annotations

import math
from functools import cache

import sympy as sp
from scipy.optimize import brentq

from . import averaged, model
from .averaged_model import J


@cache
def _mean_phibar(order: int):
    expr = averaged.averaged_observable(model.observables()["Phibar"], order)
    return sp.lambdify(J, expr, "math")


def action_of_mean_phibar(value: float, order: int, alpha_rad: float) -> float:
    """J* in [0, J_max(alpha)] with <Phibar>^(N)(J*) = value (nan if outside)."""
    if not math.isfinite(value) or value < 0:
        return math.nan
    f = _mean_phibar(order)
    hi = averaged.libration_action_limit(alpha_rad)
    if value == 0:
        return 0.0
    if (f(hi) - value) < 0:
        return math.nan
    return brentq(lambda j: f(j) - value, 0.0, hi, xtol=1e-15, rtol=1e-14)
