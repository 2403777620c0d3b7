"""Argument helpers shared by the subcommands: parsing that fails with a clear message."""

from __future__ import annotations

import argparse
import json
import math
import sys

from lieavg.runtime.errors import UsageError


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def nonnegative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is negative; must be >= 0")
    return value


def comma_list(text: str, convert, what: str) -> list:
    """Parse "a,b,c" with ``convert``; a clear argparse error names ``what`` was expected."""
    try:
        values = [convert(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of {what}") \
            from None  # fmt: skip
    if not values:
        raise argparse.ArgumentTypeError(f"{text!r}: give at least one of {what}")
    return values


def alpha_degrees(value: float) -> float:
    if not 0.0 < value < 90.0:
        raise UsageError(f"--alpha {value!r} deg is outside the allowed range (0, 90) deg")
    return value


def _strict(obj: object) -> object:
    """``obj`` with every non-finite number as None: NaN and Infinity are not JSON, and tools
    other than Python's json (jq, JavaScript, most JSON libraries) refuse them."""
    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_strict(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def json_text(obj: object) -> str:
    """The JSON every command prints or writes for other tools: strict (non-finite -> null)."""
    return json.dumps(_strict(obj), indent=2, allow_nan=False)


def print_json(obj: object) -> None:
    sys.stdout.write(json_text(obj))
    sys.stdout.write("\n")


# --- the case (sail and orbit) of a command: --case FILE, overridden by the sail flags --------

SAIL_FLAGS = {"alpha": "alpha_deg", "eta": "eta", "d": "d"}


def add_case_arguments(p: argparse.ArgumentParser, flags: tuple[str, ...] = ("alpha",)) -> None:
    """--case FILE and the sail flags that override it (each default: the case's value)."""
    from pathlib import Path

    p.add_argument(
        "--case",
        type=Path,
        metavar="FILE",
        help="case TOML: sail and orbit (lieavg case --template); flags override it",
    )
    helps = {
        "alpha": "aperture angle [deg] (default: the case's, 45)",
        "eta": "reflectance (default: the case's, 0.8)",
        "d": "bus offset d [m] (default: the case's, 0)",
    }
    for flag in flags:
        p.add_argument(f"--{flag}", type=finite_float, default=None, help=helps[flag])


def case_from_args(args: argparse.Namespace, warn: bool = True):
    """The case a command runs: the --case file (or the paper's), with the sail flags applied;
    prints the case's warnings (a weak fast-slow separation) on stderr."""
    from lieavg.runtime.case import Case, paper

    if getattr(args, "alpha", None) is not None:
        alpha_degrees(args.alpha)
    case = Case.from_toml(args.case) if getattr(args, "case", None) else paper()
    overrides = {
        key: getattr(args, flag)
        for flag, key in SAIL_FLAGS.items()
        if getattr(args, flag, None) is not None
    }
    if overrides:
        from lieavg.runtime.case import CaseError

        try:
            case = case.replace(**overrides)
        except CaseError as exc:  # name the flag the value came from
            flags = {f"sail.{key}": flag for flag, key in SAIL_FLAGS.items() if key in overrides}
            if exc.name in flags:
                raise CaseError(f"--{flags[exc.name]} ({exc.name})", exc.value, exc.allowed) \
                    from None  # fmt: skip
            raise
    if warn:
        case.warn()
    return case


def warn_slow_emission(eps_order: int) -> None:
    """The C and CasADi of a slow-rate corrected model take long to emit: say so up front."""
    if eps_order:
        print("lieavg: note: the C emission of a model with --eps-order takes seconds at low "
              "orders and minutes at order 8 (docs/results.md)", file=sys.stderr)  # fmt: skip
