"""The harmonics of the orbit's gravity-gradient forcing that the averaged sail leaves behind,
exact in delta: the frozen pendulum's adiabatic remainder on a quadrature in the eccentric
anomaly (docs/averaging.md, "The sail at a commensurability").

With the orbit frozen, the attitude's Hamiltonian Phi^2/2 - Re[(1 + d) e^{2 i phi}]/2,
d = delta e^{-2 i theta}, is a pendulum of strength s = |1 + d| about phi_c = -arg(1 + d)/2:
in its action-angle variables e^{2 i phi} = e^{-i beta} sum_l c_l(J/sqrt s) e^{i l psi},
e^{i beta} = (1 + d)/s, and omega = sqrt(s) omega_hat(J/sqrt s), with c_l and omega_hat those
of the unit pendulum (delta = 0). The base normal form's mean variables are these to its order
(tests/test_resonant_forcing.py). As the orbit moves d, the transformation's time dependence
adds to the Hamiltonian, to first order in the rate, the e^{i k psi} coefficient

    Q_0 = (1 / (4 i k omega)) c_k [d' e^{-i beta} + (-1)^k conj(d') e^{i beta}],   d' = dd/dt,

and each further step of the adiabatic series (eps order K) leaves Q_{l+1} = -d/dt [Q_l /
(i k omega)] of the one before: the base model at eps order K leaves Q_K. Its harmonics take
the last d/dt by parts, <Q_K e^{i j M}> = (j n / k) <Q_{K-1} / omega e^{i j M}>, so eps order
K needs K - 1 derivatives on the nodes. Along the frozen
Kepler ellipse d/dt = n d/dM = n (a/r) d/dE, so the whole of it is a function of the
eccentric anomaly E at the state's elements. Its harmonics e^{-i j M} near the resonance,

    C_j = 1/(2 pi) int Q_K e^{i j M} dM = 1/N sum_i Q_K(E_i) (r_i/a) e^{i j M_i},

are taken on N equally spaced nodes E_i: the integrand is periodic and analytic in
|Im E| < acosh(1/e), so the rule converges geometrically, and d/dE is the nodes' spectral
derivative. No expansion in delta or e is made. To first order in delta, C_j is the Hansen
form -(D0/4) E_k r^{K+1} [X_j e^{-2 i W} + (-1)^k X_-j e^{2 i W}] (tests): at the sail's
orbits the orders in delta that it drops are larger than it at the harmonic of a resonance
(docs/averaging.md).

What it neglects: d/dt beyond the Kepler motion at the state's elements (J2 and the SRP move
them at ~1e-3 of n, the Sun's longitude at ~5e-5 of j n, a relative error of that size times
K + 1), and the terms of second order in the rates that two harmonics of the forcing make
together (the linear response above is exact only to first order in the kept terms'
amplitude).

`remainder_harmonics` is written once for floats (the runtime's choice of a resonance and the
tests) and for SymPy (the model): ``define`` names each intermediate (a definition of the
model) or returns its value.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass


def forcing_nodes(highest: int) -> int:
    """Nodes in E for harmonics up to ``highest``: about three per harmonic, a multiple of 16
    (48 up to j = 16, which holds them to 1e-9 relative for e <= 0.4 at eps order <= 2:
    tests/test_resonant_forcing.py)."""
    return 16 * max(3, math.ceil(3 * highest / 16))


def differentiation_matrix(nodes: int) -> list[list[float]]:
    """The spectral derivative on ``nodes`` (even) equally spaced points of a period:
    D_il = (-1)^(i - l) cot((i - l) pi / N) / 2, zero on the diagonal."""
    if nodes < 4 or nodes % 2:
        raise ValueError(f"the spectral derivative needs an even number >= 4 of nodes, not {nodes}")
    return [[0.0 if i == l else 0.5 * (-1) ** (i - l) / math.tan((i - l) * math.pi / nodes)
             for l in range(nodes)] for i in range(nodes)]  # fmt: skip


@dataclass(frozen=True)
class Pendulum:
    """The unit pendulum's harmonic c_k(J) and frequency omega_hat(J), with their derivatives
    in J, as callables of the library in use."""

    c: Callable
    dc: Callable
    omega: Callable
    domega: Callable


@dataclass(frozen=True)
class Harmonics:
    """C_j = Cr_j + i Ci_j for each j of the window, and their derivatives in J."""

    js: tuple[int, ...]
    Cr: tuple
    Ci: tuple
    dCr: tuple
    dCi: tuple


def remainder_harmonics(
    J,
    e,
    a,
    cos2W,
    sin2W,
    eps,
    c2,
    k: int,
    eps_order: int,
    js: Sequence[int],
    pendulum: Pendulum,
    lib,
    define: Callable[[str, object], object] = lambda name, value: value,
    nodes: int | None = None,
) -> Harmonics:
    """The harmonics C_j of the eps-order-K remainder (module docstring) at the orbit's
    elements a, e and W = varpi - lam (by cos 2W, sin 2W), in the fast time; ``lib`` supplies
    sqrt, cos and sin. ``nodes``: `forcing_nodes` of the window's highest harmonic unless
    given."""
    nodes = nodes or forcing_nodes(max(js))
    n = define("n_orb", eps / (a * lib.sqrt(a)))
    D0 = define("D0_orb", eps**2 * c2 / a**3)
    sq = define("sqe_orb", lib.sqrt(1 - e * e))
    # per node: Q as i^p q with q real (the operator -d/dt (. / (i k omega)) turns p by -1)
    q, dq, om, dom, ra, M = [], [], [], [], [], []
    p = 0 if k % 2 else -1
    for i in range(nodes):
        cE, sE = math.cos(2 * math.pi * i / nodes), math.sin(2 * math.pi * i / nodes)
        r = define(f"ra{i}", 1 - e * cE)  # r / a
        cf, sf = define(f"cf{i}", (cE - e) / r), define(f"sf{i}", sq * sE / r)
        c2f, s2f = cf * cf - sf * sf, 2 * cf * sf
        # e^{-2 i (f + W)}
        hr = define(f"hr{i}", c2f * cos2W - s2f * sin2W)
        hi = define(f"hi{i}", -(s2f * cos2W + c2f * sin2W))
        g = define(f"g{i}", D0 / r**3)
        dr, di = g * hr, g * hi  # d
        # dd/dM = -D0 (a/r)^5 e^{-2 i (f + W)} (3 e sin E + 2 i sqrt(1 - e^2))
        u, v = 3 * e * sE, 2 * sq
        h = define(f"h{i}", -g / r**2)
        ddr, ddi = (
            define(f"ddr{i}", h * (hr * u - hi * v)),
            define(f"ddi{i}", h * (hr * v + hi * u)),
        )
        s = define(f"s{i}", lib.sqrt((1 + dr) ** 2 + di**2))
        root_s = define(f"rs{i}", lib.sqrt(s))
        Jh = define(f"Jh{i}", J / root_s)
        c, dc = define(f"c{i}", pendulum.c(Jh)), define(f"dc{i}", pendulum.dc(Jh) / root_s)
        w = define(f"om{i}", root_s * pendulum.omega(Jh))
        dw = define(f"dom{i}", pendulum.domega(Jh))
        # z = d' e^{-i beta} / n: k odd takes Im z, k even Re z
        z = (ddi * (1 + dr) - ddr * di) / s if k % 2 else (ddr * (1 + dr) + ddi * di) / s
        zk = define(f"z{i}", z)
        q.append(define(f"q0_{i}", n * c * zk / (2 * k * w)))
        dq.append(define(f"dq0_{i}", n * zk / (2 * k) * (dc / w - c * dw / w**2)))
        om.append(w)
        dom.append(dw)
        ra.append(r)
        M.append(define(f"Mn{i}", 2 * math.pi * i / nodes - e * sE))
    Dm = differentiation_matrix(nodes) if eps_order > 1 else []
    for level in range(1, eps_order):
        # q_{l+1} = -(n a/r) d/dE [q_l / (k omega)]
        P = [define(f"P{level}_{i}", q[i] / (k * om[i])) for i in range(nodes)]
        dP = [define(f"dP{level}_{i}", dq[i] / (k * om[i]) - q[i] * dom[i] / (k * om[i] ** 2))
              for i in range(nodes)]  # fmt: skip
        q = [define(f"q{level}_{i}", -n / ra[i] * _row(Dm[i], P)) for i in range(nodes)]
        dq = [define(f"dq{level}_{i}", -n / ra[i] * _row(Dm[i], dP)) for i in range(nodes)]
        p -= 1
    # the last step by parts: <-d/dt [Q / (i k omega)] e^{i j M}> = (j n / k) <Q / omega e^{i j M}>
    if eps_order:
        wq = [define(f"wq{i}", q[i] * ra[i] / (nodes * k * om[i])) for i in range(nodes)]
        wdq = [define(f"wdq{i}", (dq[i] / om[i] - q[i] * dom[i] / om[i] ** 2) * ra[i]
                      / (nodes * k)) for i in range(nodes)]  # fmt: skip
    else:
        wq = [define(f"wq{i}", q[i] * ra[i] / nodes) for i in range(nodes)]
        wdq = [define(f"wdq{i}", dq[i] * ra[i] / nodes) for i in range(nodes)]
    out: dict[str, list] = {"Cr": [], "Ci": [], "dCr": [], "dCi": []}
    for j in js:
        rate = j * n if eps_order else 1
        cosj = [lib.cos(j * M[i]) for i in range(nodes)]
        sinj = [lib.sin(j * M[i]) for i in range(nodes)]
        for name, wts in (("", wq), ("d", wdq)):
            A = rate * sum(wts[i] * cosj[i] for i in range(nodes))
            B = rate * sum(wts[i] * sinj[i] for i in range(nodes))
            re, im = _times_i_power(p, A, B)
            out[name + "Cr"].append(define(f"{name}Cr{j}", re))
            out[name + "Ci"].append(define(f"{name}Ci{j}", im))
    return Harmonics(tuple(js), *(tuple(out[key]) for key in ("Cr", "Ci", "dCr", "dCi")))


def _row(weights: list[float], values: list) -> object:
    return sum(w * v for w, v in zip(weights, values, strict=True) if w != 0.0)


def _times_i_power(p: int, A, B) -> tuple:
    """i^p (A + i B) as (real, imaginary)."""
    return [(A, B), (-B, A), (-A, -B), (B, -A)][p % 4]


def kept_hamiltonian(h: Harmonics, k: int, psi, M, lib) -> tuple:
    """(H, dH/dpsi, dH/dJ) of the kept terms H = 2 Re sum_j C_j e^{i (k psi - j M)}."""
    H = dpsi = dJ = 0
    for j, cr, ci, dcr, dci in zip(h.js, h.Cr, h.Ci, h.dCr, h.dCi, strict=True):
        c, s = lib.cos(k * psi - j * M), lib.sin(k * psi - j * M)
        H += 2 * (cr * c - ci * s)
        dpsi += -2 * k * (cr * s + ci * c)
        dJ += 2 * (dcr * c - dci * s)
    return H, dpsi, dJ
