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


TIME_UNITS = {"s": 1.0, "min": 60.0, "h": 3600.0, "d": 86400.0, "yr": 365.25 * 86400.0}


def duration(text: str) -> float:
    """A time in seconds: a number, or a number with a unit (s, min, h, d, yr: Julian)."""
    t = text.strip()
    for unit in sorted(TIME_UNITS, key=len, reverse=True):
        if t.endswith(unit) and t[: -len(unit)].strip():
            return finite_float(t[: -len(unit)]) * TIME_UNITS[unit]
    try:
        return finite_float(t)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a time: a number of seconds, or with a unit "
            f"({', '.join(TIME_UNITS)}), e.g. 3600 or 1h") from None  # fmt: skip


def duration_list(text: str) -> list[float]:
    return comma_list(text, duration, "times (seconds, or with a unit: 1h, 2d)")


def radians(degree_flag: str | None = None):
    """An angle flag in radians: a finite number of magnitude at most 2 pi; a larger one is
    most likely degrees, and the error names the degree flag."""

    def parse(text: str) -> float:
        value = finite_float(text)
        if abs(value) > math.tau:
            hint = f"; for degrees use {degree_flag}" if degree_flag else ""
            raise argparse.ArgumentTypeError(
                f"{value:g} rad is more than 2 pi: an angle in radians{hint}"
            )
        return value

    return parse


def comma_list(text: str, convert, what: str) -> list:
    """Parse "a,b,c" with ``convert``; a clear argparse error names ``what`` was expected."""
    try:
        values = [convert(v) for v in text.split(",") if v.strip()]
    except (ValueError, argparse.ArgumentTypeError):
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


def json_text(obj: object, indent: int | None = 2) -> str:
    """The JSON every command prints or writes for other tools: strict (non-finite -> null);
    ``indent`` None: on one line."""
    return json.dumps(_strict(obj), indent=indent, allow_nan=False)


def print_json(obj: object) -> None:
    sys.stdout.write(json_text(obj))
    sys.stdout.write("\n")


# --- flags that several commands share: one name, one help, defaults from the code ---------


def add_attitude_arguments(p: argparse.ArgumentParser, required: bool, what: str = "") -> None:
    """The initial attitude, Phi0 = 0: --j (the Eq. 36 index), --phi0 [rad] or --phi0-deg."""
    from lieavg.runtime.experiment import N_PAPER_ICS

    ic = p.add_mutually_exclusive_group(required=required)
    ic.add_argument("--j", type=int, metavar="J",
                    help=f"{what}initial attitude by the Eq. 36 index 0..{N_PAPER_ICS - 1}: "
                    f"phi0 = 0.9 (j + 1) / {N_PAPER_ICS} alpha")  # fmt: skip
    ic.add_argument(
        "--phi0",
        type=radians(degree_flag="--phi0-deg"),
        metavar="RAD",
        help=f"{what}initial phi [rad], Phi0 = 0",
    )
    ic.add_argument(
        "--phi0-deg", type=finite_float, metavar="DEG", help=f"{what}initial phi [deg], Phi0 = 0"
    )


def attitude_from_args(args: argparse.Namespace) -> float | None:
    """--phi0 or --phi0-deg in radians (None: neither given)."""
    if getattr(args, "phi0_deg", None) is not None:
        return math.radians(args.phi0_deg)
    return args.phi0


def add_span_arguments(p: argparse.ArgumentParser, years: float, tol: float = 1e-12) -> None:
    """--years (the span) and --tol, their defaults this command's."""
    p.add_argument(
        "--years",
        type=finite_float,
        default=years,
        help="span [years of 365.25 d] (default: %(default)g)",
    )
    p.add_argument(
        "--tol",
        type=finite_float,
        default=tol,
        help="integration tolerance, rtol = atol (default: %(default)g)",
    )


def add_alias(p: argparse.ArgumentParser, flag: str, dest: str, **kw) -> None:
    """An old flag name kept working, hidden from the help (its new name is documented)."""
    p.add_argument(flag, dest=dest, help=argparse.SUPPRESS, **kw)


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
    from lieavg.runtime.case import paper

    base = paper()
    helps = {
        "alpha": f"aperture angle [deg] (default: the case's; the paper's {base.alpha_deg:g})",
        "eta": f"reflectance (default: the case's; the paper's {base.sail.eta:g})",
        "d": f"bus offset d [m] (default: the case's; the paper's {base.sail.d:g})",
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
