"""The series' numbers at a point, without SymPy: the mean action of an initial attitude, the
maps between (phi, Phi) and the mean variables, the averaged area factors and frequency, the
averaged Phibar, and the libration domain of G.

What they evaluate is derived once (`averaged`, `lie`) and kept on disk (`derived_cache`): the
maps as exact series, the area factors and <Phibar> as Python code generated from their SymPy
expressions. A command that only evaluates them (``simulate`` checking a run against the
series) then never imports SymPy; a miss derives through `averaged` and stores the result.
"""

from __future__ import annotations

import cmath
import math
from fractions import Fraction
from functools import cache

import numpy as np

from .cache_codec import numeric_function
from .derived_cache import derived

SQRT2 = math.sqrt(2.0)
FACTOR_ARGS = ("J", "alpha", "eta", "delta", "theta")
# The highest eps order of the slow-rate corrections (`adiabatic`). It lives here, SymPy-free,
# so that a model's identity (`registry`) and the validation read it without the series engine.
MAX_EPS_ORDER = 4


def check_eps_order(eps_order: object, gg: bool = True) -> int:
    """An eps order 0..MAX_EPS_ORDER; above 0 it corrects the gravity-gradient terms, so it
    needs them (``gg``)."""
    if isinstance(eps_order, bool) or not isinstance(eps_order, int):
        raise ValueError(f"eps order must be an integer in 0..{MAX_EPS_ORDER}, got {eps_order!r}")
    if not 0 <= eps_order <= MAX_EPS_ORDER:
        raise ValueError(f"eps order {eps_order} outside 0..{MAX_EPS_ORDER}")
    if eps_order and not gg:
        raise ValueError("an eps order > 0 corrects the gravity-gradient terms: it needs gg")
    return eps_order


# Slow rates of delta and theta along the orbit, per order k (d^k/ds^k, s = sqrt(2) t): the
# parameters of the slowly varying normal form, as ((delta_s1, theta_s1), (delta_s2, ...), ...).
Rates = tuple[tuple[float, float], ...]


def rate_args(eps_order: int) -> tuple[str, ...]:
    return tuple(f"delta_s{k}" for k in range(1, eps_order + 1)) + tuple(
        f"theta_s{k}" for k in range(1, eps_order + 1)
    )


def _slow_key(eps_order: int) -> tuple[int, ...]:
    """The extra cache-key argument of a slowly varying result (none for the frozen one)."""
    return (eps_order,) if eps_order else ()


def check_order(order: int) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise ValueError(f"order must be an integer >= 0, got {order!r}")
    return int(order)


def weight_text(delta_weight: object) -> str:
    return str(Fraction(str(delta_weight)))


# --- maps between (phi, Phi) and the mean variables (J, psi) -----------------------------------


@cache
def maps(order: int, gg: bool, delta_weight: str, generator: str, eps_order: int = 0):
    """(z_old(y), z_new(x), I_new(x)) as exact series (`averaged._maps`, the same cache file);
    read once per process."""
    args = (order, gg, delta_weight, generator, *_slow_key(eps_order))
    return derived("averaged._maps", args)


def _maps_for(order, delta_value, delta_weight, generator, rates: Rates = ()):
    gg = bool(delta_value != 0.0) or bool(rates)  # a plain bool: it is part of the cache key
    return maps(check_order(order), gg, weight_text(delta_weight), generator, len(rates))


def ring_params(delta_value: float, theta_value: float, rates: Rates = ()) -> dict[str, float]:
    p = {
        "delta": delta_value,
        "c2t": math.cos(2 * theta_value),
        "s2t": math.sin(2 * theta_value),
    }
    for k, (d_k, t_k) in enumerate(rates, 1):
        p[f"d{k}"], p[f"t{k}"] = float(d_k), float(t_k)
    return p


def mean_to_osculating(
    action: float,
    angle: float,
    order: int,
    delta_value: float = 0.0,
    theta_value: float = 0.0,
    delta_weight: object = 1,
    generator: str = "zero_average",
    rates: Rates = (),
) -> tuple[float, float]:
    """(phi, Phi) of the mean point (J, psi); ``rates``: the slow rates of delta and theta
    (their number is the eps order of the map)."""
    if action < 0:
        raise ValueError("the action must be >= 0")
    zmap, _, _ = _maps_for(order, delta_value, delta_weight, generator, rates)
    zo = zmap.evaluate(SQRT2 * action, angle, ring_params(delta_value, theta_value, rates))
    return zo.imag, SQRT2 * zo.real


def osculating_to_mean(
    phi_value: float,
    Phi_value: float,
    order: int,
    delta_value: float = 0.0,
    theta_value: float = 0.0,
    delta_weight: object = 1,
    generator: str = "zero_average",
    rates: Rates = (),
) -> tuple[float, float]:
    """(J, psi) of the point (phi, Phi): J is the mean action (the adiabatic invariant)."""
    _, zinv, imap = _maps_for(order, delta_value, delta_weight, generator, rates)
    zo = complex(Phi_value / SQRT2, phi_value)
    p = ring_params(delta_value, theta_value, rates)
    zn = zinv.evaluate_z(zo, p)
    In = imap.evaluate_z(zo, p).real
    return In / SQRT2, cmath.phase(zn)


def evaluate_many(series, z: np.ndarray, params: dict[str, np.ndarray]) -> np.ndarray:
    """A series at many Birkhoff points z (zb = conj z) and parameter values at once."""
    terms = series._float_terms
    if not terms:
        return np.zeros(np.shape(z), dtype=complex)
    z = np.asarray(z, dtype=complex)
    names = series.ring.params

    def powers(v: np.ndarray, top: int) -> list[np.ndarray]:
        out = [np.ones_like(v)]
        for _ in range(top):
            out.append(out[-1] * v)
        return out

    zp = powers(z, max(max(a, b) for a, b, _, _ in terms))
    zbp = [np.conj(v) for v in zp]
    pp = [powers(np.asarray(params[n], dtype=float) if n in params else np.zeros(z.shape),
                 max(e[i] for _, _, e, _ in terms)) for i, n in enumerate(names)]  # fmt: skip
    total = np.zeros_like(z)
    for a, b, e, c in terms:
        v = c * zp[a] * zbp[b]
        for i, k in enumerate(e):
            if k:
                v = v * pp[i][k]
        total += v
    if series.shift:
        total /= (z * np.conj(z)).real ** series.shift
    return total


def mean_actions(
    phi_values: np.ndarray,
    Phi_values: np.ndarray,
    order: int,
    delta_values: np.ndarray,
    theta_values: np.ndarray,
    rates: np.ndarray | None = None,
) -> np.ndarray:
    """The mean action J of many points at once (`mean_action` vectorized); ``rates`` of shape
    (n, K, 2): the slow rates of delta and theta per point."""
    K = 0 if rates is None else rates.shape[1]
    gg = bool(np.any(delta_values != 0.0)) or K > 0
    _, _, imap = maps(check_order(order), gg, weight_text(1), "zero_average", K)
    p = {"delta": np.asarray(delta_values, float), "c2t": np.cos(2 * theta_values),
         "s2t": np.sin(2 * theta_values)}  # fmt: skip
    for k in range(1, K + 1):
        p[f"d{k}"], p[f"t{k}"] = rates[:, k - 1, 0], rates[:, k - 1, 1]
    zo = np.asarray(Phi_values) / SQRT2 + 1j * np.asarray(phi_values)
    return evaluate_many(imap, zo, p).real / SQRT2


def mean_action(
    phi_value: float,
    Phi_value: float,
    order: int,
    delta_value: float = 0.0,
    theta_value: float = 0.0,
    delta_weight: object = 1,
    rates: Rates = (),
) -> float:
    """J of an initial condition (phi, Phi)."""
    J, _ = osculating_to_mean(
        phi_value, Phi_value, order, delta_value, theta_value, delta_weight, rates=rates
    )
    return J


RATE_STATE_ARGS = ("x", "y", "vx", "vy", "lam", "eps", "c2", "c3", "nsun")


@cache
def _rate_functions(eps_order: int):
    def build(trees):
        return tuple(numeric_function(t, RATE_STATE_ARGS) for t in trees)

    return build(derived("model.slow_rate_trees", (eps_order,), check=build))


def slow_rates(
    orbit: tuple[float, ...], eps: float, c2: float, c3: float, nsun: float, eps_order: int
) -> Rates:
    """((d delta/ds, d theta/ds), (d^2 delta/ds^2, ...), ...) to order ``eps_order`` at the orbit
    state (x, y, vx, vy, lam), along gravity and J2 (`model.slow_rate_substitution`)."""
    if not eps_order:
        return ()
    vals = tuple(float(v) for v in orbit[:5]) + (float(eps), float(c2), float(c3), float(nsun))
    out = [float(f(*vals)) for f in _rate_functions(int(eps_order))]
    return tuple(zip(out[:eps_order], out[eps_order:], strict=True))


# --- area factors, frequency, <Phibar>: generated code -----------------------------------------


@cache
def _factor_functions(order: int, gg: bool, delta_weight: str, eps_order: int = 0):
    args = (order, gg, delta_weight, *_slow_key(eps_order))

    def build(trees):
        names = FACTOR_ARGS + rate_args(eps_order)
        return tuple(numeric_function(t, names) for t in trees)

    return build(derived("averaged.factor_trees", args, check=build))


def area_factors_numeric(
    action: float,
    alpha_rad: float,
    eta_value: float,
    order: int,
    delta_value: float = 0.0,
    theta_value: float = 0.0,
    delta_weight: object = 1,
    rates: Rates = (),
) -> tuple[float, float, float]:
    """(A_eff, A_perp, omega) at mean action J; the gravity-gradient terms are used when
    delta_value != 0, their slow-rate corrections to eps order len(rates)."""
    gg = bool(delta_value != 0.0) or bool(rates)
    fns = _factor_functions(check_order(order), gg, weight_text(delta_weight), len(rates))
    vals = (action, alpha_rad, eta_value, delta_value, theta_value)
    vals += tuple(float(d) for d, _ in rates) + tuple(float(t) for _, t in rates)
    return tuple(float(f(*vals)) for f in fns)  # type: ignore[return-value]


@cache
def mean_phibar_function(order: int):
    """J -> <Phibar>^(N)(J), the averaged Phibar of the frozen pendulum (no gravity gradient)."""

    def build(t):
        return numeric_function(t, ("J",))

    return build(derived("averaged.mean_phibar_tree", (order,), check=build))


def area_factor_paper(action: float, alpha_rad: float, eta_value: float) -> float:
    """Eq. 34 summed (a Bessel series): (2+eta) sin a J0(A) - eta sin 3a J0(3A), A = 2^(1/4)
    sqrt(J)."""
    from scipy.special import j0

    A = 2**0.25 * math.sqrt(action)
    return (2 + eta_value) * math.sin(alpha_rad) * j0(A) - eta_value * math.sin(3 * alpha_rad) * j0(
        3 * A
    )


# --- the libration domain of G (frozen pendulum, delta = 0) ------------------------------------


def pendulum_action(phi_max: float) -> float:
    """Exact action J = (1/2pi) closed integral of Phi dphi of the orbit of K_0 =
    Phi^2/2 - cos(2 phi)/2 with amplitude phi_max (< pi/2).

    With sin(phi) = k sin(xi), m = k^2: J = (2 sqrt2 m / pi) I(m), I = int_0^{pi/2} cos^2 xi /
    sqrt(1 - m sin^2 xi) dxi, summed as its hypergeometric series (pi/4) sum c_n m^n,
    c_n = ((1/2)_n)^2 / (n! (n+1)!), for m <= 1/2, and as (E(m) - (1 - m) K(m)) / m with E, K
    from the arithmetic-geometric mean above (where that difference loses at most a factor 2)."""
    if not 0 <= phi_max < math.pi / 2:
        raise ValueError("phi_max must be in [0, pi/2)")
    m = math.sin(phi_max) ** 2
    if m <= 0.5:
        total, term, n = 0.0, 1.0, 0
        while term > 1e-18 * total or n == 0:
            total += term
            term *= (n + 0.5) ** 2 / ((n + 1) * (n + 2)) * m
            n += 1
        integral = math.pi / 4 * total
    else:
        mc = math.cos(phi_max) ** 2  # 1 - m, exact near phi_max = pi/2 where m rounds to 1
        K, E = _elliptic_KE(m, math.cos(phi_max))
        integral = (E - mc * K) / m
    return 2 * SQRT2 * m / math.pi * integral


def _elliptic_KE(m: float, kc: float) -> tuple[float, float]:
    """Complete elliptic integrals K(m), E(m) by the arithmetic-geometric mean; kc =
    sqrt(1 - m) given separately (it is not 1 - m's root where m rounds to 1)."""
    a, b = 1.0, kc
    s, power = 0.5 * m, 0.5
    for _ in range(64):  # quadratic convergence: fewer than 10 steps reach the ulp
        a, b, c = 0.5 * (a + b), math.sqrt(a * b), 0.5 * (a - b)
        power *= 2
        s += power * c * c
        if c <= 2.0**-53 * a:
            break
    K = math.pi / (2 * a)
    return K, K * (1 - s)


def libration_action_limit(alpha_rad: float) -> float:
    """The largest mean action whose pendulum orbit stays in G (|phi| < alpha)."""
    return pendulum_action(min(alpha_rad, math.pi / 2 - 1e-12))
