"""``lieavg simulate``: one trajectory, full or averaged, checked against the series."""

from __future__ import annotations

import argparse

import numpy as np

from lieavg.runtime.commands._common import (
    add_attitude_arguments,
    add_case_arguments,
    add_span_arguments,
    attitude_from_args,
    case_from_args,
    duration,
    duration_list,
    nonnegative_int,
    print_json,
)
from lieavg.runtime.errors import UsageError
from lieavg.runtime.tables import FORMATS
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
        help="averaging order of the series (and of the averaged model) (default: %(default)s)",
    )
    add_case_arguments(p, ("alpha", "eta", "d"))
    add_attitude_arguments(p, required=True)
    add_span_arguments(p, years=1.0)
    p.add_argument("--no-gravity-gradient", action="store_true", help="set c2 = 0")
    p.add_argument(
        "--gg", action="store_true", help="averaged model with the series' gravity-gradient terms"
    )
    p.add_argument("--eps-order", type=nonnegative_int, default=0,
                   help="slow-rate corrections of the gravity-gradient terms to this order in "
                   "eps (default: %(default)s, the frozen orbit); for a full run, the order "
                   "of the mean-action map of J_mean_drift")  # fmt: skip
    p.add_argument("--resonance", default="off", metavar="auto|K:M|off",
                   help="with --gg: keep the terms of the attitude's K:M commensurability with "
                   "the orbit (auto: the resonance zone each initial state lies in, if any; "
                   "default: %(default)s, the non-resonant form)")  # fmt: skip
    p.add_argument(
        "--integrator",
        choices=["auto", "dop853", "taylor"],
        default="auto",
        help="auto: the faster one for this model, as the benchmarks show (default: %(default)s)",
    )
    times = p.add_mutually_exclusive_group()
    times.add_argument("--t-eval", type=duration_list, metavar="T1,T2,...",
                       help="output times from the start [s, or with a unit: 1h, 2d, 0.5yr]: "
                       "the state there (dense output), in the samples table")  # fmt: skip
    times.add_argument(
        "--every",
        type=duration,
        metavar="DT",
        help="output every DT [s, or with a unit] from 0 to the span's end",
    )
    p.add_argument("--out", help="write the trajectory (.npz) and a manifest into this folder")
    p.add_argument("--format", choices=FORMATS, action="append",
                   help="with --out: also write the named tables (records and, with output "
                   "times, samples) as csv, json or netcdf, in SI units (repeatable)")  # fmt: skip
    p.add_argument("--force", action="store_true",
                   help="with --out: write into a non-empty folder that holds no lieavg run, or "
                   "replace the run a folder holds")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object")


def output_times(args: argparse.Namespace, years: float):
    """The requested output times [s] (None: none), checked against the span."""
    from lieavg.runtime import validate
    from lieavg.symbolic.parameters import YEAR_S

    span = years * YEAR_S
    if args.every is not None:
        if not args.every > 0:
            raise UsageError(f"--every {args.every:g}: a positive time step")
        # the last step at the span's end even where span / DT rounds just below an integer
        n = int(span / args.every * (1 + 1e-12)) + 1
        if n > validate.MAX_OUTPUT_TIMES:
            raise UsageError(f"--every {args.every:g} s gives {n} output times over the span; "
                             f"at most {validate.MAX_OUTPUT_TIMES}")  # fmt: skip
        ts = np.minimum(np.arange(n) * args.every, span)
        return validate.output_times(ts, span, "--every")
    if args.t_eval is not None:
        return validate.output_times(args.t_eval, span, "--t-eval")
    return None


def task_from_args(args: argparse.Namespace):
    from lieavg.runtime.api import make_task

    return make_task(case_from_args(args), args.model, order=args.order,
                     phi0=attitude_from_args(args), j=args.j, years=args.years, tol=args.tol,
                     gravity_gradient=not args.no_gravity_gradient,
                     integrator=args.integrator, gg=args.gg,
                     eps_order=args.eps_order, resonance=args.resonance)  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from lieavg.runtime.ccompile import refuse_an_untrusted_cache

    refuse_an_untrusted_cache()  # a one-line error now, not after the derivation
    from lieavg.runtime import validate
    from lieavg.runtime.simulate import simulate, with_mean_action_drift

    task = task_from_args(args)
    t_eval = output_times(args, task.years)
    if args.format and args.out is None:
        raise UsageError("--format writes the tables into the --out folder: give --out")
    identity = {"command": "simulate", "task": task.as_dict()}
    if t_eval is not None:
        identity["t_eval"] = t_eval.tolist()
    if args.out is not None:  # refused now, not after the run; written only after it
        from lieavg.runtime.rundir import RunDir

        validate.out_folder(args.out, marker="manifest.json", force=args.force)
        RunDir.check(args.out, identity, force=args.force)
    summary, arrays = with_mean_action_drift(task, *simulate(task, t_eval=t_eval))
    if args.resonance == "auto" and task.averaged_gg:  # before anything is written
        from lieavg.runtime.studies import refuse_a_resonance_reached

        refuse_a_resonance_reached(task, summary, arrays["records"])
    if args.out is not None:
        rd = RunDir(args.out, identity, force=args.force)
        rd.save(task.key, arrays, summary)
        if args.format:
            from lieavg.runtime.run_tables import sail_tables
            from lieavg.runtime.tables import SUFFIXES

            for name, table in sail_tables(summary, arrays, task).items():
                for fmt in dict.fromkeys(args.format):
                    table.write(rd.path / f"{task.key}.{name}{SUFFIXES[fmt]}", fmt)
    if args.json:
        print_json(summary)
    else:
        for k, v in summary.items():
            if k == "A_eff_note":
                continue
            note = f"  ({summary['A_eff_note']})" if k == "A_eff" and "A_eff_note" in summary \
                else ""  # fmt: skip
            print(f"{k:<18} {v}{note}")
    return 0
