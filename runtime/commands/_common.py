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


def print_json(obj: object) -> None:
    json.dump(obj, sys.stdout, indent=2, allow_nan=True)
    sys.stdout.write("\n")
