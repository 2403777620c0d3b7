"""``lieavg compare``: what each averaging order buys, against the full system."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from lieavg.runtime.commands._common import (
    alpha_degrees,
    comma_list,
    finite_float,
    print_json,
)
from lieavg.runtime.errors import UsageError

NAME = "compare"
HELP = "order-truncation study: area factor and averaged-vs-full orbit errors for each order"
ORDER = 60


def order_list(text: str) -> list[int]:
    orders = comma_list(text, int, "integers")
    if any(o < 1 or o > 40 for o in orders):
        raise argparse.ArgumentTypeError(f"orders {text!r} must be integers in 1..40")
    return sorted(set(orders))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--alpha", type=finite_float, required=True, help="aperture [deg]")
    p.add_argument("--orders", type=order_list, default=[1, 2, 4, 8], help="e.g. 1,2,4,8")
    p.add_argument("--ics", type=int, default=6, help="initial conditions spread over j (6)")
    p.add_argument("--years", type=finite_float, default=0.1, help="span in years (0.1)")
    p.add_argument("--tol", type=finite_float, default=1e-12, help="integration tolerance")
    p.add_argument(
        "--gg", action="store_true", help="averaged models carry the series' gravity-gradient terms"
    )
    p.add_argument("--no-gravity-gradient", action="store_true", help="c2 = 0 everywhere")
    p.add_argument("--out", default="lieavg-compare", help="output folder (lieavg-compare)")
    p.add_argument("--scheduler", help="Dask scheduler address (default: local threads)")
    p.add_argument(
        "--integrator",
        choices=["auto", "dop853", "taylor"],
        default="auto",
        help="auto (default): Taylor lanes for ensembles, as the benchmarks show",
    )
    p.add_argument("--json", action="store_true", help="print the JSON result")


def run(args: argparse.Namespace) -> int:
    from lieavg.runtime import plots
    from lieavg.runtime.studies import Study, compare_orders, spread_indices

    alpha_degrees(args.alpha)
    if not 1 <= args.ics <= 480:
        raise UsageError(f"--ics {args.ics} must be in 1..480")
    if not 0 < args.years <= 10:
        raise UsageError(f"--years {args.years} must be in (0, 10]")
    if args.gg and args.no_gravity_gradient:
        raise UsageError("--gg and --no-gravity-gradient contradict each other")
    out = Path(args.out)
    study = Study(out, years=args.years, tol=args.tol,
                  gravity_gradient=not args.no_gravity_gradient,
                  scheduler=args.scheduler, integrator=args.integrator)  # fmt: skip
    result = compare_orders(study, args.alpha, args.orders, spread_indices(args.ics), args.gg)
    (out / "compare.json").write_text(json.dumps(result, indent=2))
    with open(out / "compare.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        keys = ["area_factor_error", "max_da", "max_de", "max_dgamma"]
        w.writerow(["row", *keys])
        for r in result["orders"]:
            w.writerow([f"order {r['order']}", *(r[k] for k in keys)])
        w.writerow(["baseline A_eff*", *(result["baseline"][k] for k in keys)])
        w.writerow(["baseline Eq. 34", *(result["baseline_eq34"][k] for k in keys)])
    plots.order_study(result, out / "compare.png")
    if args.json:
        print_json(result)
    else:
        print(f"alpha = {args.alpha:g} deg, {len(result['js'])} initial conditions, "
              f"{args.years:g} year(s); files in {out}/")  # fmt: skip
        print(f"{'row':<18}{'A_eff error':>14}{'max|da|':>12}{'max|de|':>12}{'max|dgam|':>12}")
        for label, r in [(f"order {r['order']}", r) for r in result["orders"]] + [
            ("Eq.38 + A_eff*", result["baseline"]),
            ("Eq.38 + Eq.34", result["baseline_eq34"]),
        ]:
            print(f"{label:<18}{r['area_factor_error']:>14.3e}{r['max_da']:>12.3e}"
                  f"{r['max_de']:>12.3e}{r['max_dgamma']:>12.3e}")  # fmt: skip
    return 0
