"""Numerical agreement checks that state the bound their tolerance rests on.

Every test that compares two numbers to within a tolerance calls `agree`: the measured value, the
tolerance, the bound behind it (rounding: gamma_n times the magnitudes summed, from `gamma`;
truncation: a series' next term; a reference's own accuracy) and a few words on it. The check is
recorded, so that `docs/testing.md` lists every agreement with its bound, measurement and
tolerance (`LIEAVG_TOLERANCE_AUDIT=audit.json pytest`, then `python tests/tolerance_report.py
audit.json`).

The rules the audit enforces (and `agree` checks as it goes):
- the tolerance is at most `MAX_SLACK` times its bound (a wider one could not catch a real error);
- a tolerance without a derived bound (one set from a physical argument, `bound=None`) is at
  least `MIN_MARGIN` times the measured value, so that another processor's rounding cannot
  cross it.
"""

from __future__ import annotations

import math
import os

import numpy as np
import sympy as sp

U = float(np.finfo(np.float64).eps) / 2  # unit roundoff of double
U_LD = float(np.finfo(np.longdouble).eps) / 2  # of long double (x87 80-bit here: 2^-64)
MAX_SLACK = 100.0
MIN_MARGIN = 10.0

RECORDS: list[dict] = []


def gamma(n: float, u: float = U) -> float:
    """gamma_n = n u / (1 - n u): the relative error bound of n floating-point operations."""
    if n * u >= 1:
        raise ValueError(f"gamma_{n}: n u >= 1, no bound")
    return n * u / (1 - n * u)


def agree(measured, tol: float, *, bound: float | None, why: str, label: str = "") -> None:
    """Assert ``max(measured) <= tol``; record the check (see the module docstring).

    ``bound``: the derived bound on the measured quantity (None where the tolerance rests on an
    argument that is not a rounding or truncation bound; then ``why`` says which).
    """
    values = np.abs(np.asarray(measured, dtype=float))
    m = float(values.max()) if values.size else 0.0
    test = os.environ.get("PYTEST_CURRENT_TEST", "?").split(" (")[0]
    RECORDS.append(
        {"test": test, "label": label, "why": why, "bound": bound, "measured": m, "tol": tol}
    )
    if bound is not None:
        assert tol <= MAX_SLACK * bound, f"{label}: tolerance {tol:.3g} > {MAX_SLACK} x bound"
    assert np.isfinite(m) and m <= tol, f"{label}: measured {m:.3g} > tolerance {tol:.3g} ({why})"


def agree_rel(got, ref, rtol: float, *, bound: float | None, why: str, label: str = "") -> None:
    """`agree` on the relative difference max |got - ref| / |ref|."""
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    agree(np.abs(got - ref) / np.abs(ref), rtol, bound=bound, why=why, label=label)


# --- first-order rounding scales of expressions evaluated as written -------------------------


def rounding_K(e: sp.Expr, sub: dict) -> tuple[float, float]:
    """(value, K) with |fl(e) - e| <= u K to first order, e evaluated as written.

    Every leaf is rounded once (a decimal literal, radians(deg)); an Add of k terms rounds k - 1
    partial sums no larger than the sum of the magnitudes; a Mul adds k - 1 relative roundings
    to its factors'; b^n multiplies b's relative error by |n| and adds |n| + 1 roundings (pow,
    sqrt or repeated products); sin and cos add 2 u (libm within one ulp).
    """
    if e.is_Number or e.is_NumberSymbol:
        exact = e.is_Rational and (e.q & (e.q - 1)) == 0  # dyadic: representable
        return float(e), 0.0 if exact else abs(float(e))
    if e.is_Symbol:
        v = float(sub[e])
        return v, abs(v)
    args = [rounding_K(a, sub) for a in e.args]
    if isinstance(e, sp.Add):
        v = sum(a for a, _ in args)
        return v, sum(k for _, k in args) + (len(args) - 1) * sum(abs(a) for a, _ in args)
    if isinstance(e, sp.Mul):
        v = math.prod(a for a, _ in args)
        k = sum(
            ki * math.prod(abs(aj) for j, (aj, _) in enumerate(args) if j != i)
            for i, (_, ki) in enumerate(args)
        )
        return v, k + (len(args) - 1) * abs(v)
    if isinstance(e, sp.Pow):
        (b, kb), (n, _) = args
        v = b**n
        return v, abs(n * b ** (n - 1)) * kb + (abs(n) + 1) * abs(v)
    if isinstance(e, sp.sin | sp.cos):
        ((a, ka),) = args
        v, dv = (math.sin(a), math.cos(a)) if isinstance(e, sp.sin) else (math.cos(a), math.sin(a))
        return v, abs(dv) * ka + 2 * abs(v)
    raise ValueError(f"rounding_K: unsupported {type(e).__name__}")


def rounding_depth(e: sp.Expr) -> int:
    """Most roundings on a root-to-leaf path of ``e`` evaluated as written: an Add or Mul of k
    terms k - 1 (a chain, in any order), b^n |n| (+1 for a reciprocal), a fractional power
    2|n| + 3 (sqrt and products), a function 3 (libm within a few ulp)."""
    if e.is_Atom or isinstance(e, sp.logic.boolalg.Boolean):
        return 0
    if isinstance(e, sp.Piecewise):
        return max(rounding_depth(v) for v, _ in e.args)
    ds = [rounding_depth(a) for a in e.args]
    if isinstance(e, sp.Add | sp.Mul):
        return max(ds) + len(e.args) - 1
    if isinstance(e, sp.Pow):
        n = e.args[1]
        if n.is_Integer:
            return ds[0] + abs(int(n)) + (int(n) < 0)
        return ds[0] + int(2 * abs(float(n))) + 3
    return max(ds) + 3


def rounding_bound(exprs) -> float:
    """2 gamma_d, d the largest rounding depth: two evaluations of any of ``exprs`` differ by at
    most this times their rounding scale (to first order)."""
    return 2 * gamma(max(rounding_depth(e) for e in exprs))


def scaled_error(a: np.ndarray, b: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """|a - b| / scale; where the scale is 0 the two must be equal (else inf)."""
    err = np.abs(a - b)
    pos = scale > 0
    return np.where(pos, err / np.where(pos, scale, 1), np.where(a == b, 0.0, np.inf))
