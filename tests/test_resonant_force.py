"""The SRP factors' harmonic in the mean variables (`averaged.observable_harmonic`), which the
resonant model keeps in the orbit's force, against the frozen attitude integrated directly:
no series, no pendulum scaling."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from lieavg.symbolic.averaged import observable_harmonic
from lieavg.symbolic.model import srp_factors_g
from lieavg.symbolic.symbols import J, alpha, delta, eta, phi, theta

ALPHA, ETA = math.pi / 4, 0.8
SAMPLES = 128  # per period: the factors' harmonics fall geometrically, 1e-14 well before 64


def frozen_orbit(Phi0: float, dv: float, th: float):
    """One period of Phi' = -sin 2 phi - delta sin(2 phi - 2 theta) from its centre with Phi0 > 0:
    (period, action (1/2 pi) int Phi dphi, dense solution)."""
    beta = math.atan2(-dv * math.sin(2 * th), 1 + dv * math.cos(2 * th))
    centre = -beta / 2

    def rhs(t, z):
        return [z[1], -math.sin(2 * z[0]) - dv * math.sin(2 * z[0] - 2 * th), z[1] ** 2]

    def back(t, z):
        return z[0] - centre

    back.direction = 1  # the next upward passage through the centre closes the period (~4.8)
    sol = solve_ivp(rhs, [0, 8], [centre, Phi0, 0.0], rtol=1e-12, atol=1e-13, events=back,
                    dense_output=True)  # fmt: skip
    period = next(t for t in sol.t_events[0] if t > 1e-6)
    return period, sol.sol(period)[2] / (2 * math.pi), sol


def numeric_harmonic(f, Jv: float, dv: float, th: float) -> list[complex]:
    """A + i B of the harmonic 1 (A cos psi + B sin psi) of each factor, psi = 2 pi t / period
    from the centre."""
    Phi0 = brentq(lambda p: frozen_orbit(p, dv, th)[1] - Jv, 0.3, 0.8, xtol=1e-14)
    period, _, sol = frozen_orbit(Phi0, dv, th)
    t = period * np.arange(SAMPLES) / SAMPLES
    angle = 2 * np.pi * np.arange(SAMPLES) / SAMPLES
    out = []
    for g in f:
        values = g(sol.sol(t)[0])
        A, B = 2 * np.mean(values * np.cos(angle)), 2 * np.mean(values * np.sin(angle))
        out.append(complex(A, B))
    return out


def test_the_force_harmonic_is_the_frozen_attitudes() -> None:
    """Harmonic 1 of a_u and a_perp at the sail's J and delta (run j = 342: J = 0.176, delta
    up to 0.05 at periapsis). The series' truncation error is bounded a posteriori by its change
    from order 6 to order 8; the direct route is good to ~1e-10 (the integration's tolerance
    and the action's root)."""
    factors = [sp.lambdify(phi, f.subs({alpha: ALPHA, eta: ETA}), "numpy") for f in srp_factors_g()]
    series = {}
    for order in (6, 8):
        series[order] = [[sp.lambdify((J, delta, theta), c.subs({alpha: ALPHA, eta: ETA}), "math")
                          for c in observable_harmonic(f, 1, order, gg=True)]
                         for f in srp_factors_g()]  # fmt: skip
    Jv = 0.176
    plain = numeric_harmonic(factors, Jv, 0.0, 0.0)
    for dv, th in ((0.0, 0.0), (0.026, 0.3), (0.05, 1.1), (0.05, 2.5)):
        exact = numeric_harmonic(factors, Jv, dv, th)
        for name, e, e0, s8, s6 in zip(("a_u", "a_perp"), exact, plain, series[8], series[6],
                                       strict=True):  # fmt: skip
            got = complex(s8[0](Jv, dv, th), s8[1](Jv, dv, th))
            lower = complex(s6[0](Jv, dv, th), s6[1](Jv, dv, th))
            assert abs(got - e) <= abs(got - lower) + 1e-9, (name, dv, th, got, e, lower)
            # delta's effect is far outside that bound: the check is not vacuous
            if dv:
                assert abs(e - e0) > 100 * abs(got - e), (name, dv, th)
