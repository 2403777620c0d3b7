"""``lieavg simulate``: one trajectory, full or averaged, checked against the series."""

from __future__ import annotations

import argparse

from lieavg.runtime.commands._common import (
    add_case_arguments,
    case_from_args,
    finite_float,
    nonnegative_int,
    print_json,
)
from lieavg.symbolic.registry import USER_NAMES

NAME = "simulate"
HELP = "integrate one trajectory (full or averaged) and compare it with the series"
ORDER = 40


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", choices=list(USER_NAMES), required=True)
    p.add_argument(
        "--order",
        type=nonnegative_int,
        default=8,
        help="averaging order of the series (and of the averaged model), default 8",
    )
    add_case_arguments(p, ("alpha", "eta", "d"))
    ic = p.add_mutually_exclusive_group(required=True)
    ic.add_argument("--j", type=int, help="Eq. 36 index 0..479: phi0 = 0.9 (j+1)/480 alpha")
    ic.add_argument("--phi0", type=finite_float, help="initial phi [rad], Phi0 = 0")
    p.add_argument("--years", type=finite_float, default=1.0, help="span in years (default 1)")
    p.add_argument("--tol", type=finite_float, default=1e-12, help="rtol = atol (default 1e-12)")
    p.add_argument("--no-gravity-gradient", action="store_true", help="set c2 = 0")
    p.add_argument(
        "--gg", action="store_true", help="averaged model with the series' gravity-gradient terms"
    )
    p.add_argument("--eps-order", type=nonnegative_int, default=0,
                   help="slow-rate corrections of the gravity-gradient terms to this order in "
                   "eps (0: frozen orbit, default); for a full run, the order of the mean-action "
                   "map of J_mean_drift")  # fmt: skip
    p.add_argument(
        "--integrator",
        choices=["auto", "dop853", "taylor"],
        default="auto",
        help="auto (default): the faster one for this model, as the benchmarks show",
    )
    p.add_argument("--out", help="write the trajectory (.npz) and a manifest into this folder")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def task_from_args(args: argparse.Namespace):
    from lieavg.runtime.api import make_task

    return make_task(case_from_args(args), args.model, order=args.order, phi0=args.phi0,
                     j=args.j, years=args.years, tol=args.tol,
                     gravity_gradient=not args.no_gravity_gradient,
                     integrator=args.integrator, gg=args.gg,
                     eps_order=args.eps_order)  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from lieavg.runtime.ccompile import refuse_an_untrusted_cache

    refuse_an_untrusted_cache()  # a one-line error now, not after the derivation
    from lieavg.runtime import validate
    from lieavg.runtime.simulate import simulate, with_mean_action_drift

    task = task_from_args(args)
    if args.out is not None:
        validate.out_folder(args.out, marker="manifest.json")
    summary, arrays = with_mean_action_drift(task, *simulate(task))
    if args.out is not None:
        from lieavg.runtime.rundir import RunDir

        rd = RunDir(args.out, {"command": "simulate", "task": task.as_dict()})
        rd.save(task.key, arrays, summary)
    if args.json:
        print_json(summary)
    else:
        for k, v in summary.items():
            print(f"{k:<18} {v}")
    return 0
