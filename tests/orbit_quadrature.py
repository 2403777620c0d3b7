"""Exact references for a one-degree-of-freedom Hamiltonian: one closed orbit integrated to
rounding (scipy's DOP853 at rtol 3e-14, atol 1e-15), its action (1/2 pi) oint p dq, its
frequency 2 pi / T and the time average of any function over it."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp


def orbit_through(
    H,
    q,
    p,
    start: tuple[float, float],
    section_p: float,
    observables=(),
    values: dict | None = None,
) -> dict:
    """The orbit of H through ``start`` (a point with p = section_p): J, omega and the
    averages of ``observables`` over one period (expressions in q, p)."""
    values = values or {}
    Hn = sp.sympify(H).subs(values)
    fs = [sp.sympify(f).subs(values) for f in observables]
    rhs = sp.lambdify((q, p), [sp.diff(Hn, p), -sp.diff(Hn, q), p * sp.diff(Hn, p), *fs], "math")

    def f(t, y):
        return rhs(y[0], y[1])

    dp0 = f(0, [start[0], start[1]])[1]

    direction = 1 if dp0 > 0 else -1

    def back(t, y):  # the start itself lies on the section: not counted as the return
        return y[1] - section_p if t > 1e-6 else direction

    back.direction = direction
    back.terminal = True
    y0 = [start[0], start[1], 0.0] + [0.0] * len(fs)
    sol = solve_ivp(f, (0, 1e4), y0, method="DOP853", rtol=3e-14, atol=1e-15, events=back)
    T = sol.t_events[0][0]
    yT = sol.y_events[0][0]
    if abs(yT[0] - start[0]) > 1e-8:
        raise AssertionError("the orbit did not close where expected")
    return {
        "J": yT[2] / (2 * math.pi),
        "omega": 2 * math.pi / T,
        "averages": [v / T for v in yT[3:]],
        "period": T,
    }


__all__ = ["np", "orbit_through"]
