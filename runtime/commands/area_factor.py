"""``lieavg area-factor``: the averaged SRP area factors A_eff, A_perp at a mean action J.

Averaged acceleration (Eq. 34 convention): <a> = c4 (-A_eff u + A_perp u_perp). JSON keys:
``A_eff``, ``A_perp``, ``A_eff_paper`` (Eq. 34 summed, at Phibar = J), ``omega`` (the frequency
dK~/dJ of the order-N normal form), and the inputs. The action must lie in the libration
domain of G: 0 <= J < J_max(alpha), the action of the pendulum orbit that reaches |phi| = alpha.
"""

from __future__ import annotations

import argparse
import math
import time

from lieavg.runtime.commands._common import (
    alpha_degrees,
    finite_float,
    nonnegative_int,
    print_json,
)
from lieavg.runtime.commands.series import MAX_ORDER, delta_weight
from lieavg.runtime.errors import UsageError

NAME = "area-factor"
HELP = "averaged area factors A_eff, A_perp and frequency omega at mean action J, order N"
ORDER = 31


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--alpha", type=finite_float, required=True, help="aperture angle [deg]")
    p.add_argument("--order", type=nonnegative_int, required=True, help="averaging order N >= 0")
    p.add_argument("--action", type=finite_float, required=True, help="mean action J >= 0")
    p.add_argument("--eta", type=finite_float, default=0.8, help="reflectance (default 0.8)")
    p.add_argument("--delta", type=finite_float, default=0.0, help="gravity-gradient delta >= 0")
    p.add_argument("--theta", type=finite_float, default=0.0, help="theta [rad] (with --delta)")
    p.add_argument("--delta-weight", default="1", help="grade weight of delta (default 1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def compute(
    alpha_deg: float,
    order: int,
    action: float,
    eta: float = 0.8,
    delta: float = 0.0,
    theta: float = 0.0,
    weight: str = "1",
) -> dict:
    from lieavg.symbolic import averaged

    alpha_degrees(alpha_deg)
    if order > MAX_ORDER:
        raise UsageError(f"--order {order} is too large; allowed 0..{MAX_ORDER}")
    if not 0.0 <= eta <= 1.0:
        raise UsageError(f"--eta {eta} is outside the allowed range [0, 1]")
    if delta < 0:
        raise UsageError(f"--delta {delta} is negative; delta = eps^2 c2 / r^3 >= 0")
    w = delta_weight(weight)
    a = math.radians(alpha_deg)
    jmax = averaged.libration_action_limit(a)
    if not 0.0 <= action < jmax:
        raise UsageError(
            f"--action {action} is outside the libration domain of G for alpha = {alpha_deg} deg: "
            f"allowed 0 <= J < {jmax:.10g} (the pendulum orbit reaching |phi| = alpha)"
        )
    t0 = time.perf_counter()
    A_eff, A_perp, omega = averaged.area_factors_numeric(action, a, eta, order, delta, theta, w)
    return {
        "alpha_deg": alpha_deg,
        "eta": eta,
        "order": order,
        "action": action,
        "delta": delta,
        "theta": theta,
        "A_eff": A_eff,
        "A_perp": A_perp,
        "A_eff_paper": averaged.area_factor_paper(action, a, eta),
        "omega": omega,
        "J_max": jmax,
        "seconds": time.perf_counter() - t0,
    }


def run(args: argparse.Namespace) -> int:
    r = compute(
        args.alpha, args.order, args.action, args.eta, args.delta, args.theta, args.delta_weight
    )
    if args.json:
        print_json(r)
        return 0
    for k in ("A_eff", "A_perp", "A_eff_paper", "omega", "J_max"):
        print(f"{k:12s} {r[k]:.16g}")
    return 0
