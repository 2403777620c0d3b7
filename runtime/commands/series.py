"""``lieavg series``: the order-N normal form K~(J) and frequency omega(J) of the attitude.

JSON keys: ``order``, ``gg``, ``delta_weight``, ``normal_form`` and ``frequency`` (each a list
of ``{"power": k, "exact": "...", "value": float | null}`` for the coefficient of J^k), and
``seconds``. With ``--gg`` a coefficient depends on delta, cos(2*theta), sin(2*theta): "exact"
is then a SymPy string in those and "value" is null; without --gg every "value" is the float of
"exact". Read it back with the project's symbols, whose assumptions SymPy compares:
``sympify(s, locals={"delta": symbols.delta, "theta": symbols.theta})``. With ``--eps-order K``
(and --gg) the coefficients also hold the slow rates ``delta_s1..delta_sK``,
``theta_s1..theta_sK`` (d^k delta/ds^k, d^k theta/ds^k along the orbit, s = sqrt(2) t), and the
JSON gains ``eps_order``.
"""

from __future__ import annotations

import argparse
import time
from fractions import Fraction

from lieavg.runtime.commands._common import nonnegative_int, print_json
from lieavg.runtime.errors import UsageError

NAME = "series"
HELP = "Lie-series normal form K~(J) = sum b_k J^k and frequency omega(J) = dK~/dJ to order N"
ORDER = 30

from lieavg.runtime.validate import MAX_ORDER  # noqa: E402,F401  (one bound for every command)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--order", type=nonnegative_int, required=True, help="averaging order N >= 0")
    p.add_argument(
        "--gg", action="store_true", help="keep the gravity-gradient term (delta, theta symbolic)"
    )
    p.add_argument(
        "--delta-weight", default="1",
        help="grade weight of delta, a rational > 1/2 (default: %(default)s: delta counts as "
        "one power of J)",
    )  # fmt: skip
    p.add_argument(
        "--eps-order", type=nonnegative_int, default=0,
        help="with --gg: slow-rate corrections of delta, theta to this order in eps "
        "(default: %(default)s)",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object")


def delta_weight(text: str) -> Fraction:
    try:
        w = Fraction(text)
    except (ValueError, ZeroDivisionError):
        raise UsageError(
            f"--delta-weight {text!r} is not a rational number (e.g. 1, 3/2)"
        ) from None
    if w <= Fraction(1, 2):
        raise UsageError(f"--delta-weight {text} must be > 1/2")
    return w


def _entries(coeffs: dict) -> list[dict]:
    import sympy as sp

    out = []
    for k in sorted(coeffs):
        c = coeffs[k]
        value = float(c) if not c.free_symbols else None
        out.append({"power": int(k), "exact": sp.sstr(c), "value": value})
    return out


def compute(
    order: int, gg: bool = False, weight: Fraction = Fraction(1), eps_order: int = 0
) -> dict:
    if order > MAX_ORDER:
        raise UsageError(f"--order {order} is too large; allowed 0..{MAX_ORDER}")
    from lieavg.runtime import validate
    from lieavg.symbolic import averaged

    validate.eps_order(eps_order, gg=gg)
    t0 = time.perf_counter()
    b = averaged.normal_form_coefficients(order, gg, weight, eps_order)
    w = averaged.frequency_coefficients(order, gg, weight, eps_order)
    seconds = time.perf_counter() - t0
    out = {
        "order": order,
        "gg": gg,
        "delta_weight": str(weight),
        "normal_form": _entries(b),
        "frequency": _entries(w),
        "seconds": seconds,
    }
    return out | ({"eps_order": eps_order} if eps_order else {})


def run(args: argparse.Namespace) -> int:
    result = compute(args.order, args.gg, delta_weight(args.delta_weight), args.eps_order)
    if args.json:
        print_json(result)
        return 0
    print(f"order {result['order']}  (gravity gradient: {'yes' if args.gg else 'no'})")
    for key, label in (("normal_form", "K~(J)"), ("frequency", "omega(J)")):
        print(f"{label} = sum_k c_k J^k:")
        for e in result[key]:
            val = "" if e["value"] is None else f"  = {e['value']:.17g}"
            print(f"  k={e['power']:3d}  {e['exact']}{val}")
    return 0
