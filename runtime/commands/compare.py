"""``lieavg compare``: what each averaging order buys, against the full system."""

from __future__ import annotations

import argparse
from pathlib import Path

from lieavg.runtime.commands._common import (
    add_case_arguments,
    add_span_arguments,
    case_from_args,
    comma_list,
    json_text,
    nonnegative_int,
    print_json,
)

NAME = "compare"
HELP = "order-truncation study: area factor and averaged-vs-full orbit errors for each order"
ORDER = 60


def order_list(text: str) -> list[int]:
    orders = comma_list(text, int, "integers")
    if any(o < 1 or o > 40 for o in orders):
        raise argparse.ArgumentTypeError(f"orders {text!r} must be integers in 1..40")
    return sorted(set(orders))


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_case_arguments(p, ("alpha", "eta", "d"))
    p.add_argument(
        "--orders",
        type=order_list,
        default=[1, 2, 4, 8],
        help="averaging orders 1..40 (default: 1,2,4,8)",
    )
    p.add_argument(
        "--ics",
        type=int,
        default=6,
        help="initial conditions spread over j = 0..479 (default: %(default)s)",
    )
    add_span_arguments(p, years=0.1)
    p.add_argument(
        "--gg", action="store_true", help="averaged models carry the series' gravity-gradient terms"
    )
    p.add_argument("--eps-order", type=nonnegative_int, default=0,
                   help="with --gg: add the rows of the slow-rate corrections to each eps order "
                   "1..K next to the frozen-orbit ones (default: %(default)s)")  # fmt: skip
    p.add_argument("--resonance", default="off", metavar="auto|K:M|off",
                   help="with --gg: keep the terms of the attitude's K:M commensurability with "
                   "the orbit (auto: the resonance zone each initial state lies in, if any; "
                   "default: %(default)s, the non-resonant form)")  # fmt: skip
    p.add_argument("--no-gravity-gradient", action="store_true", help="c2 = 0 everywhere")
    p.add_argument("--out", default="lieavg-compare", help="output folder (default: %(default)s)")
    p.add_argument("--force", action="store_true",
                   help="write into a non-empty folder that holds no compare output, or replace "
                   "the runs of another study there")  # fmt: skip
    p.add_argument("--scheduler", help="Dask scheduler address (default: local threads)")
    p.add_argument(
        "--integrator",
        choices=["auto", "dop853", "taylor"],
        default="auto",
        help="auto: Taylor lanes for ensembles, as the benchmarks show (default: %(default)s)",
    )
    p.add_argument("--json", action="store_true", help="print the JSON result")


def row_label(row: dict) -> str:
    k = row.get("eps_order", 0)
    return f"order {row['order']}" + (f" K={k}" if k else "")


def run(args: argparse.Namespace) -> int:
    from lieavg.runtime.ccompile import refuse_an_untrusted_cache

    refuse_an_untrusted_cache()  # a one-line error now, not after the derivation
    from lieavg.runtime import api, plots

    case = case_from_args(args)
    out = Path(args.out)
    result = api.compare(case, args.orders, ics=args.ics, years=args.years, tol=args.tol,
                         gg=args.gg, gravity_gradient=not args.no_gravity_gradient,
                         integrator=args.integrator, scheduler=args.scheduler,
                         out=out, eps_order=args.eps_order, resonance=args.resonance,
                         force=args.force).to_dict()  # fmt: skip
    from lieavg.runtime.rundir import write_atomic, write_csv_atomic

    write_atomic(out / "compare.json", json_text(result).encode())
    keys = ["area_factor_error", "max_da", "max_de", "max_dgamma"]
    keys += [f"{k}_nonresonant" for k in ("max_da", "max_de", "max_dgamma")]
    rows = [[row_label(r), *(r[k] for k in keys)] for r in result["orders"]]
    rows.append(["baseline A_eff*", *(result["baseline"][k] for k in keys)])
    rows.append(["baseline Eq. 34", *(result["baseline_eq34"][k] for k in keys)])
    write_csv_atomic(out / "compare.csv", ["row", *keys], rows)
    plots.order_study(result, out / "compare.png")
    if args.json:
        print_json(result)
    else:
        print(f"alpha = {case.alpha_deg:g} deg, {len(result['js'])} initial conditions, "
              f"{args.years:g} year(s); files in {out}/")  # fmt: skip
        print(f"{'row':<18}{'A_eff error':>14}{'max|da|':>12}{'max|de|':>12}{'max|dgam|':>12}")
        for label, r in [(row_label(r), r) for r in result["orders"]] + [
            ("Eq.38 + A_eff*", result["baseline"]),
            ("Eq.38 + Eq.34", result["baseline_eq34"]),
        ]:
            print(f"{label:<18}{r['area_factor_error']:>14.3e}{r['max_da']:>12.3e}"
                  f"{r['max_de']:>12.3e}{r['max_dgamma']:>12.3e}")  # fmt: skip
    return 0
