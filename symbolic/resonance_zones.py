"""Which commensurability of the attitude with the orbit a sail run needs (`--resonance auto`):
the resonance zones at a state, and whether a run's path reaches one.

At a mean state (the orbit and the mean action J) the attitude turns at <omega>, the order-N
frequency averaged over the osculating Kepler orbit, and the orbit's harmonic m of the forcing
at m dM/dt + 2 dW/dt. The harmonic k of the attitude is resonant with it where the detuning
k <omega> - m dM/dt - 2 dW/dt lies within the half-width 2 k sqrt(R |d<omega>/dJ|) of the
pendulum H(J) + R cos phi_res that the kept term (size R, `kept_term_size`) makes of it. A run
that starts outside every zone gets the non-resonant form; one whose slow states carry it into
a zone, or across a commensurability between two looks, has left that form's domain
(`resonance_reached`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence

import sympy as sp

from .resonant_forcing import remainder_harmonics
from .resonant_model import unit_pendulum
from .symbols import J

# points in the mean anomaly over which the frequency is averaged along the orbit
ORBIT_SAMPLES = 64

# values of W = varpi - lam over which the kept term's size is maximised: W turns once a year
# (the Sun's longitude), and the term's size with it
W_SAMPLES = 16

# the attitude harmonics whose commensurabilities are looked for
HARMONICS = (1, 2)


@functools.cache
def _frequency_function(order: int, eps_order: int):
    """(omega, d omega/dJ) of the gg normal form as a float function of J and the slow
    quantities (`model.slow_definitions`' order: delta, c2t, s2t, the slow rates)."""
    from .averaged import frequency
    from .averaged_model import in_slow_symbols
    from .model import slow_definitions

    w = in_slow_symbols(frequency(order, gg=True, eps_order=eps_order))
    slow = [s for s, _ in slow_definitions(eps_order)]
    return sp.lambdify([J, *slow], [w, sp.diff(w, J)], "math")


def kept_term_size(J0, e, a, eps_v, c2_v, k, m, order, eps_order) -> float:
    """max over W of 2 |C_m|, the amplitude of the kept term e^{i (k psi - m M)}."""
    pendulum = unit_pendulum(k, order, "math")
    sizes = []
    for i in range(W_SAMPLES):
        W = math.pi * i / W_SAMPLES
        h = remainder_harmonics(J0, e, a, math.cos(2 * W), math.sin(2 * W), eps_v, c2_v, k,
                                eps_order, (m,), pendulum, math)  # fmt: skip
        sizes.append(2 * math.hypot(h.Cr[0], h.Ci[0]))
    return max(sizes)


def mean_rates(x_avg, J0: float, p_g, order: int, eps_order: int) -> dict:
    """At the mean orbit ``x_avg`` (x, y, vx, vy, lam) and mean action J0 (parameters p_g in
    FULL_G_PARAMS order): <omega> and d<omega>/dJ, averaged over the osculating Kepler orbit
    (delta, theta and the slow rates vary along it by a few per cent of omega, more than the
    detuning of a resonant run), and the secular rates dM/dt and dW/dt under J2 (planar:
    n (1 + c3 sqrt(1 - e^2)/p^2) and n c3/p^2 - nsun, the potential c3/(3 r^3) being
    J2 R^2 = 2 c3/3), with e and a. Rates in the fast time."""
    from .names import RESONANT_E_MAX
    from .series_numeric import slow_rates

    _, _, eps_v, c2_v, c3_v, _, nsun_v = (float(v) for v in p_g[:7])
    xx, yy, vvx, vvy, lam0 = (float(v) for v in x_avg)
    r = math.hypot(xx, yy)
    a = 1 / (2 / r - (vvx**2 + vvy**2))
    if not a > 0:
        raise ValueError("the orbit is not bound: no resonance with its period")
    rv = xx * vvx + yy * vvy
    e = math.hypot(1 - r / a, rv / math.sqrt(a))
    if e > RESONANT_E_MAX:
        raise ValueError(f"eccentricity {e:.3g} above {RESONANT_E_MAX}, where the resonant "
                         "forcing's quadrature is tested")  # fmt: skip
    v2 = vvx**2 + vvy**2
    ex, ey = (v2 - 1 / r) * xx - rv * vvx, (v2 - 1 / r) * yy - rv * vvy
    varpi = math.atan2(ey, ex)
    p = a * (1 - e * e)
    n = a**-1.5
    fn = _frequency_function(order, eps_order)
    omegas, slopes = [], []
    for i in range(ORBIT_SAMPLES):  # the Kepler ellipse of these elements, at M_i
        M = 2 * math.pi * i / ORBIT_SAMPLES
        E = M
        for _ in range(50):
            E -= (E - e * math.sin(E) - M) / (1 - e * math.cos(E))
        cf, sf = math.cos(E) - e, math.sqrt(1 - e * e) * math.sin(E)
        rr = a * (1 - e * math.cos(E))
        fdot = math.sqrt(p) / rr**2  # mu = 1: r^2 df/dt = sqrt(p)
        f = math.atan2(sf, cf)
        L = f + varpi
        rdot = e * math.sin(f) / math.sqrt(p)
        pos = (rr * math.cos(L), rr * math.sin(L))
        vel = (rdot * math.cos(L) - rr * fdot * math.sin(L),
               rdot * math.sin(L) + rr * fdot * math.cos(L))  # fmt: skip
        orbit = (*pos, *vel, lam0)
        delta = eps_v**2 * c2_v / rr**3
        theta = L - lam0
        rates = slow_rates(orbit, eps_v, c2_v, c3_v, nsun_v, eps_order)
        flat = [rate[0] for rate in rates] + [rate[1] for rate in rates]
        w, dw = fn(J0, delta, math.cos(2 * theta), math.sin(2 * theta), *flat)
        omegas.append(w)
        slopes.append(dw)
    return {"omega": sum(omegas) / len(omegas), "domega_dJ": sum(slopes) / len(slopes),
            "M_dot": eps_v * n * (1 + c3_v * math.sqrt(1 - e * e) / p**2),
            "W_dot": eps_v * (n * c3_v / p**2 - nsun_v), "e": e, "a": a}  # fmt: skip


def cycles_ratio(rates: dict, k: int) -> float:
    """(k <omega> - 2 dW/dt) / dM/dt: the orbit harmonic the attitude's harmonic k meets."""
    return (k * rates["omega"] - 2 * rates["W_dot"]) / rates["M_dot"]


def zone(rates: dict, J0: float, k: int, m: int, p_g, order: int, eps_order: int,
         size: float | None = None) -> dict:  # fmt: skip
    """The k:m zone at these rates: its detuning, the kept term's size R (given, or computed
    at the rates' e and a) and its half-width."""
    if size is None:
        eps_v, c2_v = float(p_g[2]), float(p_g[3])
        size = kept_term_size(J0, rates["e"], rates["a"], eps_v, c2_v, k, m, order, eps_order)
    return {"resonance": (k, m),
            "detuning": k * rates["omega"] - m * rates["M_dot"] - 2 * rates["W_dot"],
            "term": size, "half_width": 2 * k * math.sqrt(size * abs(rates["domega_dJ"])),
            "mean_motion": rates["M_dot"], "omega": rates["omega"], "J": J0,
            "e": rates["e"]}  # fmt: skip


def resonance_candidates(x_full, p_g, order: int, eps_order: int) -> list[dict]:
    """For the attitude harmonics k = 1, 2 at the full state ``x_full`` (parameters p_g in
    FULL_G_PARAMS order): the orbit harmonic m nearest to k <omega> = m dM/dt + 2 dW/dt, its
    detuning, the size R of its term and the half-width of its zone (`zone`)."""
    from .averaged_model import full_to_averaged

    x_avg, p_avg, _ = full_to_averaged(x_full, p_g, order, gg=True, eps_order=eps_order)
    J0 = p_avg[-1]
    rates = mean_rates(x_avg, J0, p_g, order, eps_order)
    return [zone(rates, J0, k, max(1, round(cycles_ratio(rates, k))), p_g, order, eps_order)
            for k in HARMONICS]  # fmt: skip


def _deepest_inside(zones: Iterable[dict]) -> tuple[int, int] | None:
    inside = [z for z in zones if abs(z["detuning"]) < z["half_width"]]
    if not inside:
        return None
    return min(inside, key=lambda z: abs(z["detuning"]) / z["half_width"])["resonance"]


def choose_resonance(x_full, p_g, order: int, eps_order: int) -> tuple[int, int] | None:
    """The resonance `auto` keeps for a run from its full initial state: the k:m whose zone
    holds the run (|detuning| below its half-width), the deepest one if both harmonics' do;
    None (the non-resonant form) outside every zone."""
    return _deepest_inside(resonance_candidates(x_full, p_g, order, eps_order))


def same_commensurability(a: tuple[int, int] | None, b: tuple[int, int] | None) -> bool:
    """Whether k:m and k':m' are one commensurability (k m' = k' m): 1:11 and 2:22 are."""
    if a is None or b is None:
        return a is b
    return a[0] * b[1] == b[0] * a[1]


def resonance_reached(
    times: Sequence[float],
    orbits: Sequence[Sequence[float]],
    actions: Sequence[float],
    p_g,
    order: int,
    eps_order: int,
    kept: tuple[int, int] | None,
) -> tuple[float, tuple[int, int]] | None:
    """The first (t, k:m) along a run's path (mean orbits x, y, vx, vy, lam and mean actions at
    ``times``, in order) where it needs a commensurability other than the ``kept`` one (None:
    the non-resonant form): where it lies in that zone, or where the ratio k <omega> / dM/dt
    crossed the integer m between two looks. None when the form it ran in holds throughout.
    Keeping a term outside its zone is harmless (the kept term just turns), so a resonant run
    that leaves its own zone is not flagged. The term's size is computed once per k:m on the
    path: it moves with e and a, which a year changes by a few 1e-4 at most."""
    sizes: dict[tuple[int, int], float] = {}
    previous: dict[int, float] = {}
    for t, orbit, J0 in zip(times, orbits, actions, strict=True):
        rates = mean_rates(orbit, float(J0), p_g, order, eps_order)
        zones = []
        for k in HARMONICS:
            ratio = cycles_ratio(rates, k)
            if k in previous and math.floor(previous[k]) != math.floor(ratio):
                crossed = (k, max(math.floor(previous[k]), math.floor(ratio)))
                if not same_commensurability(crossed, kept):
                    return float(t), crossed
            previous[k] = ratio
            km = (k, max(1, round(ratio)))
            z = zone(rates, float(J0), *km, p_g, order, eps_order, sizes.get(km))
            sizes[km] = z["term"]
            zones.append(z)
        needed = _deepest_inside(
            z for z in zones if not same_commensurability(z["resonance"], kept)
        )
        if needed is not None:
            return float(t), needed
    return None
