"""The averaged system of order N as an `OdeModel` (Eq. 38 generalised), in slow time tau.

    x' = vx, y' = vy,
    vx' = -x/r^3 - c3 x/r^5 + c4 (-A_eff cos lam - A_perp sin lam),
    vy' = -y/r^3 - c3 y/r^5 + c4 (-A_eff sin lam + A_perp cos lam),
    lam' = nsun,

with the averaged area factors A_eff^(N)(J) (along -u) and A_perp^(N)(J) (along u_perp) from
the series engine (`averaged.averaged_factors`). With gg=True they also depend on
delta = eps^2 c2 / r^3 and theta = atan2(y, x) - lam, replaced here by those functions of the
averaged state. The adiabatic invariant J is a constant parameter.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import sympy as sp

from .model import OdeModel, radius, slow_substitution
from .symbols import (
    AVERAGED_STATES,
    FULL_G_PARAMS,
    J,
    alpha,
    c2,
    c3,
    c4,
    eps,
    eta,
    lam,
    nsun,
    tau,
    vx,
    vy,
    x,
    y,
)

AVERAGED_PARAMS = (alpha, eta, eps, c2, c3, c4, nsun, J)

FactorSource = Callable[[int, bool], tuple[sp.Expr, sp.Expr]]


def model_name(order: int, gg: bool = False) -> str:
    return f"averaged_n{order}" + ("_gg" if gg else "")


def _series_factors(order: int, gg: bool) -> tuple[sp.Expr, sp.Expr]:
    from . import averaged  # the series engine's averaged area factors

    return averaged.averaged_factors(order, gg=gg)


def _series_frequency(order: int, gg: bool) -> sp.Expr | None:
    """The averaged attitude frequency from the series engine, when it provides one."""
    from . import averaged

    for name in ("averaged_frequency", "frequency"):
        fn = getattr(averaged, name, None)
        if callable(fn):
            return fn(order, gg=gg)
    return None


def averaged_model(
    order: int,
    gg: bool = False,
    *,
    factors: FactorSource | None = None,
    frequency: sp.Expr | None = None,
) -> OdeModel:
    """The averaged model of order ``order``; ``factors`` overrides the series engine."""
    if not isinstance(order, int) or order < 1:
        raise ValueError(f"averaging order must be an integer >= 1, got {order!r}")
    A_eff, A_perp = (factors or _series_factors)(order, gg)
    if factors is None and frequency is None:
        frequency = _series_frequency(order, gg)
    sub = slow_substitution()
    allowed = {J, alpha, eta} | (set(sub) if gg else set())
    extra = {s for e in (A_eff, A_perp) for s in e.free_symbols} - allowed
    if extra:
        raise ValueError(f"averaged factors depend on unexpected symbols {sorted(map(str, extra))}")
    if gg:
        A_eff, A_perp = A_eff.subs(sub), A_perp.subs(sub)
    r = radius()
    rhs = (
        vx,
        vy,
        -x / r**3 - c3 * x / r**5 + c4 * (-A_eff * sp.cos(lam) - A_perp * sp.sin(lam)),
        -y / r**3 - c3 * y / r**5 + c4 * (-A_eff * sp.sin(lam) + A_perp * sp.cos(lam)),
        nsun,
    )
    observables: dict[str, sp.Expr] = {"J": J}
    if factors is None:  # <Phibar>^(N)(J): the fast-angle average of the Poincare action
        from . import averaged
        from .model import observables as full_observables

        mean_phibar = averaged.averaged_observable(full_observables()["Phibar"], order, gg)
        observables["Phibar"] = mean_phibar.subs(sub) if gg else mean_phibar
    if frequency is not None:
        observables["frequency"] = frequency.subs(sub) if gg else frequency
    return OdeModel(
        name=model_name(order, gg),
        description=(
            f"averaged orbit model of order {order}"
            + (" with gravity-gradient terms" if gg else "")
            + ", slow time"
        ),
        time=tau,
        states=AVERAGED_STATES,
        params=AVERAGED_PARAMS,
        rhs=rhs,
        observables=observables,
    )


# ---------------------------------------------------------------------------------------------
# Initial states: full <-> averaged (the attitude part is the series engine's map)


def slow_parameters(
    x_full: Sequence[float], eps_value: float, c2_value: float
) -> tuple[float, float]:
    """(delta, theta) = (eps^2 c2 / r^3, atan2(y, x) - lam) of a full state."""
    _, _, xx, yy, _, _, ll = x_full
    r = math.hypot(xx, yy)
    return eps_value**2 * c2_value / r**3, math.atan2(yy, xx) - ll


def full_to_averaged(
    x_full: Sequence[float],
    p_full: Sequence[float],
    order: int,
    gg: bool = False,
) -> tuple[tuple[float, ...], tuple[float, ...], float]:
    """(averaged state, averaged params, mean angle psi) of a full state in region G.

    x_full = (phi, Phi, x, y, vx, vy, lam) in fast time, p_full in `FULL_G_PARAMS` order (a
    piecewise parameter vector may carry the two extra ratios, ignored). J is the series
    engine's mean action (`averaged.osculating_to_mean`), the adiabatic invariant; with gg it
    uses delta and theta of this state. The mean orbit state is the osculating one (at this
    order the averaging transformation acts on the attitude pair only); the averaged model's
    time is tau = eps t and its velocities are already slow-time velocities.
    """
    from . import averaged

    if len(x_full) != 7:
        raise ValueError(f"a full state has 7 components, got {len(x_full)}")
    p_g = tuple(float(v) for v in p_full[: len(FULL_G_PARAMS)])
    eps_value, c2_value = p_g[2], p_g[3]
    dl, th = slow_parameters(x_full, eps_value, c2_value) if gg else (0.0, 0.0)
    J_value, psi_value = averaged.osculating_to_mean(
        float(x_full[0]), float(x_full[1]), order, dl, th
    )
    return tuple(float(v) for v in x_full[2:]), p_g + (J_value,), psi_value


def averaged_to_full(
    x_avg: Sequence[float],
    p_avg: Sequence[float],
    psi_value: float,
    order: int,
    gg: bool = False,
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(full state, full_g params) of the averaged state, its J (last of p_avg) and mean angle psi.

    The inverse of `full_to_averaged`: (phi, Phi) = `averaged.mean_to_osculating(J, psi)`.
    """
    from . import averaged

    if len(x_avg) != 5 or len(p_avg) != len(AVERAGED_PARAMS):
        raise ValueError("averaged state has 5 components and parameters 8")
    p_g = tuple(float(v) for v in p_avg[:-1])
    J_value = float(p_avg[-1])
    orbit = tuple(float(v) for v in x_avg)
    probe = (0.0, 0.0) + orbit
    dl, th = slow_parameters(probe, p_g[2], p_g[3]) if gg else (0.0, 0.0)
    phi_value, Phi_value = averaged.mean_to_osculating(J_value, psi_value, order, dl, th)
    return (phi_value, Phi_value) + orbit, p_g
