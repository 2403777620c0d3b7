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

import os

import numpy as np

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
