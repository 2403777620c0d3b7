"""``lieavg constants``: the derived physical constants of one sail (Tables 2-3)."""

from __future__ import annotations

import argparse

from lieavg.runtime.commands._common import add_case_arguments, case_from_args, print_json

NAME = "constants"
HELP = "derived constants k11, k20, k02, C, D, c1..c4, eps, T, time unit, d_min of one sail"
ORDER = 10


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_case_arguments(p, ("alpha", "d", "eta"))
    p.add_argument("--json", action="store_true", help="print one JSON object")


def compute(case) -> dict:
    """The constants of a case's sail (a `Case` is stable: an unstable sail is refused when
    the case is built, with d_min in the message)."""
    from lieavg.symbolic.scaling import constants

    values = constants(case.sail).as_dict()
    values["alpha_deg"] = case.alpha_deg  # as given, not round-tripped through radians
    return values


UNITS = {
    "alpha_deg": "deg", "d_m": "m", "k11": "m kg", "k20": "m kg", "k02": "m kg",
    "C": "kg m^2", "D": "kg m^2", "T_s": "s", "time_unit_s": "s", "d_min_m": "m",
    "nsun": "rad / slow-time unit",
}  # fmt: skip


def format_table(values: dict) -> str:
    width = max(len(k) for k in values)
    lines = []
    for key, value in values.items():
        text = str(value) if isinstance(value, bool) else f"{value:.15e}"
        lines.append(f"{key:<{width}}  {text}  {UNITS.get(key, '')}".rstrip())
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    values = compute(case_from_args(args))
    if args.json:
        print_json(values | {"case": case_from_args(args, warn=False).to_dict()})
    else:
        print(format_table(values))
    return 0
