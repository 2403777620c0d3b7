"""The mean action J whose averaged Phibar equals a measured time average.

With the gravity gradient on, the attitude of a run does not keep the mean action of its
initial condition (the torque pumps it), so comparing the run's A_eff* with A_eff^(N)(J_0) is
unfair. The paper compares with Eq. 34 at the run's <Phibar>; the series analogue is
A_eff^(N)(J*) with <Phibar>^(N)(J*) = <Phibar>_run, solved here.
"""

from __future__ import annotations

import math

from .series_numeric import libration_action_limit, mean_phibar_function


def action_of_mean_phibar(value: float, order: int, alpha_rad: float) -> float:
    """J* in [0, J_max(alpha)] with <Phibar>^(N)(J*) = value (nan if outside)."""
    if not math.isfinite(value) or value < 0:
        return math.nan
    f = mean_phibar_function(order)
    hi = libration_action_limit(alpha_rad)
    if value == 0:
        return 0.0
    if not f(hi) - value >= 0:  # below the value, or nan
        return math.nan
    return _bisect(lambda j: f(j) - value, 0.0, hi, xtol=1e-15, rtol=1e-14)


def _bisect(g, lo: float, hi: float, xtol: float, rtol: float) -> float:
    """A root of g in [lo, hi] with g(lo) <= 0 <= g(hi), to xtol + rtol |x| (bisection keeps
    scipy.optimize off the start-up path of the commands that report J*)."""
    while hi - lo > xtol + rtol * abs(hi):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if g(mid) <= 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
