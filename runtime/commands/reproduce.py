"""``lieavg reproduce``: the paper's Tables 2-3 and Figures 6, 8-11 from the toolkit's runs."""

from __future__ import annotations

import argparse
from pathlib import Path

from lieavg.runtime.commands._common import comma_list, finite_float
from lieavg.runtime.errors import UsageError
from lieavg.runtime.reproduce import ENSEMBLE_TOL, TIGHT_TOL
from lieavg.runtime.reproduce import MARKER as REPRODUCE_MARKER

NAME = "reproduce"
HELP = "reproduce the paper's tables and figures (PNG + CSV) from lieavg's own runs"
ORDER = 50
ITEMS = ("table2", "table3", "fig6", "fig8", "fig9", "fig10", "fig11", "all")


def alpha_list(text: str) -> list[float]:
    vals = comma_list(text, float, "degrees")
    if any(not 0 < v < 90 for v in vals):
        raise argparse.ArgumentTypeError(f"apertures {text!r} must be in (0, 90) deg")
    return vals


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("what", choices=ITEMS, help="which table or figure (or all)")
    p.add_argument("--out", required=True, help="output folder (resumable)")
    p.add_argument(
        "--ics",
        type=int,
        default=8,
        help="initial conditions per aperture, spread over j = 0..479 (default: %(default)s; "
        "the paper: 480)",
    )
    p.add_argument(
        "--years",
        type=finite_float,
        default=1.0,
        help="span [years of 365.25 d] (default: %(default)g)",
    )
    p.add_argument("--tol", type=finite_float, default=ENSEMBLE_TOL,
                   help=f"tolerance (rtol = atol) of the Fig. 10 ensemble (default: "
                        f"{ENSEMBLE_TOL:g}); Figs. 8 and 11 run at "
                        f"min(tol, {TIGHT_TOL:g})")  # fmt: skip
    p.add_argument(
        "--alphas",
        type=alpha_list,
        default=[35.0, 40.0, 45.0, 60.0],
        help="apertures [deg] (default: 35,40,45,60)",
    )
    p.add_argument("--scheduler", help="Dask scheduler address (default: local threads)")
    p.add_argument(
        "--force",
        action="store_true",
        help="write into a non-empty folder that holds no lieavg output",
    )
    p.add_argument(
        "--integrator",
        choices=["auto", "dop853", "taylor"],
        default="auto",
        help="auto: Taylor lanes for ensembles, as the benchmarks show (default: %(default)s)",
    )


def run(args: argparse.Namespace) -> int:
    from lieavg.runtime.ccompile import refuse_an_untrusted_cache

    refuse_an_untrusted_cache()  # a one-line error now, not after the derivation
    from lieavg.runtime import validate
    from lieavg.runtime.reproduce import reproduce

    if not 1 <= args.ics <= 480:
        raise UsageError(f"--ics {args.ics} must be in 1..480")
    validate.years(args.years, maximum=10)
    validate.tolerance(args.tol)
    validate.scheduler(args.scheduler)
    validate.out_folder(args.out, marker=(REPRODUCE_MARKER, "runs-*/manifest.json"),
                        force=args.force)  # fmt: skip
    paths = reproduce(args.what, Path(args.out), ics=args.ics, years=args.years,
                      alphas=args.alphas, scheduler=args.scheduler,
                      integrator=args.integrator, tol=args.tol)  # fmt: skip
    for path in paths:
        print(path)
    return 0
