"""``lieavg area-factor``: the averaged SRP area factors A_eff, A_perp at a mean action J.

Averaged acceleration (Eq. 34 convention): <a> = c4 (-A_eff u + A_perp u_perp). JSON keys:
``A_eff``, ``A_perp``, ``A_eff_paper`` (Eq. 34 summed, at Phibar = J), ``omega`` (the frequency
dK~/dJ of the order-N normal form), and the inputs. The action must lie in the libration
domain of G: 0 <= J < J_max(alpha), the action of the pendulum orbit that reaches |phi| = alpha.
With ``--eps-order K`` (and --delta) the factors carry the slow-rate corrections to eps order K,
at the rates ``--delta-rates`` and ``--theta-rates`` (K values each, d^k/ds^k with s = sqrt(2) t;
default 0); the JSON gains ``eps_order``, ``delta_rates`` and ``theta_rates``.
"""

from __future__ import annotations

import argparse
import math

from lieavg.runtime.commands._common import (
    add_case_arguments,
    case_from_args,
    comma_list,
    finite_float,
    nonnegative_int,
    print_json,
    radians,
)

NAME = "area-factor"
HELP = "averaged area factors A_eff, A_perp and frequency omega at mean action J, order N"
ORDER = 31


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_case_arguments(p, ("alpha", "eta"))
    p.add_argument("--order", type=nonnegative_int, required=True, help="averaging order N >= 0")
    p.add_argument("--action", type=finite_float, required=True, help="mean action J >= 0")
    p.add_argument(
        "--delta",
        type=finite_float,
        default=0.0,
        help="gravity-gradient delta >= 0 (default: %(default)g)",
    )
    angle = p.add_mutually_exclusive_group()
    angle.add_argument(
        "--theta",
        type=radians(degree_flag="--theta-deg"),
        default=None,
        metavar="RAD",
        help="theta [rad] (with --delta; default 0)",
    )
    angle.add_argument(
        "--theta-deg",
        type=finite_float,
        default=None,
        metavar="DEG",
        help="theta [deg] (with --delta)",
    )
    p.add_argument(
        "--delta-weight", default="1", help="grade weight of delta (default: %(default)s)"
    )
    p.add_argument(
        "--eps-order",
        type=nonnegative_int,
        default=0,
        help="slow-rate corrections to this order in eps (default: %(default)s)",
    )
    p.add_argument(
        "--delta-rates",
        type=float_list,
        default=None,
        help="d^k delta/ds^k, k = 1..K, comma-separated (default zeros)",
    )
    p.add_argument(
        "--theta-rates",
        type=float_list,
        default=None,
        help="d^k theta/ds^k, k = 1..K, comma-separated (default zeros)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")


def float_list(text: str) -> list[float]:
    return comma_list(text, finite_float, "finite numbers")


def theta_from_args(args: argparse.Namespace) -> float:
    if args.theta_deg is not None:
        return math.radians(args.theta_deg)
    return 0.0 if args.theta is None else args.theta


def run(args: argparse.Namespace) -> int:
    from lieavg.runtime.api import area_factors

    r = area_factors(case_from_args(args), args.order, args.action, delta=args.delta,
                     theta=theta_from_args(args), delta_weight=args.delta_weight,
                     eps_order=args.eps_order, delta_rates=args.delta_rates,
                     theta_rates=args.theta_rates).to_dict()  # fmt: skip
    if args.json:
        print_json(r)
        return 0
    for k in ("A_eff", "A_perp", "A_eff_paper", "omega", "J_max"):
        print(f"{k:12s} {r[k]:.16g}")
    return 0
