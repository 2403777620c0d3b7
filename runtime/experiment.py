"""The paper's experiment (§4.2): parameters, initial conditions, time spans, elements."""

from __future__ import annotations

import numpy as np

from lieavg.runtime.case import Orbit
from lieavg.symbolic.parameters import YEAR_S, SailParameters
from lieavg.symbolic.scaling import Constants, constants

# §4.2: perigee of a0 = 9000 km, e0 = 0.25, omega0 = Omega0 = 0 (the default Orbit)
A0_M, E0 = Orbit().a_km * 1e3, Orbit().e
N_PAPER_ICS = 480


def model_parameters(p: SailParameters, c: Constants | None = None, *, gravity_gradient=True):
    """Values of every model parameter by name (c2 = 0 switches the gravity gradient off)."""
    c = c or constants(p)
    return {
        "alpha": p.alpha, "eta": p.eta, "eps": c.eps, "c2": c.c2 if gravity_gradient else 0.0,
        "c3": c.c3, "c4": c.c4, "nsun": c.nsun, "k20_k11": c.k20 / c.k11,
        "k02_k11": c.k02 / c.k11,
    }  # fmt: skip


def orbit_initial_state(p: SailParameters, case=None) -> np.ndarray:
    """(x, y, vx, vy) of the case's initial orbit (default: the perigee of the §4.2 orbit),
    adimensional (mu = 1, length p.L)."""
    orbit = case.orbit if case is not None else Orbit()
    return orbit.state(p.L)


def phi0_of_index(j: int, alpha: float) -> float:
    """Eq. 36: phi0 = 0.9 (j + 1) / 480 alpha."""
    if not 0 <= j < N_PAPER_ICS:
        raise ValueError(f"j = {j} outside 0..{N_PAPER_ICS - 1}")
    return 0.9 * (j + 1) / N_PAPER_ICS * alpha


def full_initial_state(p: SailParameters, phi0: float, Phi0: float = 0.0, case=None) -> np.ndarray:
    """(phi, Phi, x, y, vx, vy, lam) at t = 0; ``case`` gives the orbit (default: §4.2)."""
    return np.array([phi0, Phi0, *orbit_initial_state(p, case), p.lambda0])


def year_fast(c: Constants) -> float:
    """One year in fast-time units."""
    return YEAR_S / c.time_unit_s


def year_slow(c: Constants) -> float:
    """One year in slow-time units."""
    return YEAR_S / c.T_s


def osculating_elements(states: np.ndarray) -> np.ndarray:
    """(a, e, gamma = omega + Omega) of planar Keplerian orbits (mu = 1), rows (x, y, vx, vy)."""
    s = np.atleast_2d(states)
    x, y, vx, vy = s[:, 0], s[:, 1], s[:, 2], s[:, 3]
    r = np.hypot(x, y)
    v2 = vx**2 + vy**2
    a = 1.0 / (2.0 / r - v2)
    h = x * vy - y * vx
    ex = vy * h - x / r
    ey = -vx * h - y / r
    return np.column_stack([a, np.hypot(ex, ey), np.arctan2(ey, ex)])
