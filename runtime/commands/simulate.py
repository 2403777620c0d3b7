"""``lieavg simulate``: one trajectory, full or averaged, checked against the series."""

from __future__ import annotations

import argparse
import math

from lieavg.runtime.commands._common import (
    alpha_degrees,
    finite_float,
    nonnegative_int,
    print_json,
)
from lieavg.runtime.errors import UsageError

NAME = "simulate"
HELP = "integrate one trajectory (full or averaged) and compare it with the series"
ORDER = 40


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", choices=["full", "piecewise", "averaged"], required=True)
    p.add_argument("--order", type=nonnegative_int, default=8, help="series order (default 8)")
    p.add_argument("--alpha", type=finite_float, required=True, help="aperture [deg]")
    ic = p.add_mutually_exclusive_group(required=True)
    ic.add_argument("--j", type=int, help="Eq. 36 index 0..479: phi0 = 0.9 (j+1)/480 alpha")
    ic.add_argument("--phi0", type=finite_float, help="initial phi [rad], Phi0 = 0")
    p.add_argument("--years", type=finite_float, default=1.0, help="span in years (default 1)")
    p.add_argument("--tol", type=finite_float, default=1e-12, help="rtol = atol (default 1e-12)")
    p.add_argument("--no-gravity-gradient", action="store_true", help="set c2 = 0")
    p.add_argument(
        "--integrator",
        choices=["auto", "dop853", "taylor"],
        default="auto",
        help="auto (default): the faster one for this model, as the benchmarks show",
    )
    p.add_argument("--out", help="write the trajectory (.npz) and a manifest into this folder")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def task_from_args(args: argparse.Namespace):
    from lieavg.runtime.ensemble import Task
    from lieavg.runtime.experiment import N_PAPER_ICS, phi0_of_index

    alpha = math.radians(alpha_degrees(args.alpha))
    if args.j is not None:
        if not 0 <= args.j < N_PAPER_ICS:
            raise UsageError(f"--j {args.j} is outside 0..{N_PAPER_ICS - 1}")
        phi0 = phi0_of_index(args.j, alpha)
    else:
        phi0 = args.phi0
        if args.model != "piecewise" and not abs(phi0) < alpha:
            raise UsageError(f"--phi0 {phi0} is outside region G: |phi0| < alpha = {alpha:.6g}")
    if not args.years > 0:
        raise UsageError(f"--years {args.years} must be positive")
    if not 1e-15 <= args.tol <= 1e-3:
        raise UsageError(f"--tol {args.tol} must be in [1e-15, 1e-3]")
    model = {"full": "full_g", "piecewise": "full_piecewise", "averaged": "averaged"}[args.model]
    return Task(model=model, alpha_deg=args.alpha, phi0=phi0, years=args.years, tol=args.tol,
                order=args.order, gravity_gradient=not args.no_gravity_gradient,
                integrator=args.integrator,
                key=f"{model}_a{args.alpha:g}_phi{phi0:.12g}")  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from lieavg.runtime.simulate import simulate

    task = task_from_args(args)
    summary, arrays = simulate(task)
    if args.out:
        from lieavg.runtime.rundir import RunDir

        rd = RunDir(args.out, {"command": "simulate", "task": task.as_dict()})
        rd.save(task.key, arrays, summary)
    if args.json:
        print_json(summary)
    else:
        for k, v in summary.items():
            print(f"{k:<18} {v}")
    return 0
