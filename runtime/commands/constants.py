"""``lieavg constants``: the derived physical constants of one sail (Tables 2-3)."""

from __future__ import annotations

import argparse

from lieavg.runtime.commands._common import alpha_degrees, finite_float, print_json

NAME = "constants"
HELP = "derived constants k11, k20, k02, C, D, c1..c4, eps, T, time unit, d_min of one sail"
ORDER = 10


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--alpha", type=finite_float, required=True, help="aperture angle [deg]")
    p.add_argument("--d", type=finite_float, default=0.0, help="bus offset d [m] (default 0)")
    p.add_argument("--eta", type=finite_float, default=0.8, help="reflectance (default 0.8)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def compute(alpha_deg: float, d: float, eta: float) -> dict:
    from lieavg.symbolic.parameters import SailParameters
    from lieavg.symbolic.scaling import constants

    params = SailParameters.from_degrees(alpha_degrees(alpha_deg), d=d, eta=eta)
    values = constants(params).as_dict()
    values["alpha_deg"] = float(alpha_deg)  # as given, not round-tripped through radians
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
    values = compute(args.alpha, args.d, args.eta)
    if args.json:
        print_json(values)
    else:
        print(format_table(values))
    return 0
