"""The averaged sail at a k:m commensurability of its attitude with its orbit: the order-N,
eps-order-K averaged model with the resonant terms kept (docs/averaging.md, "The sail at a
commensurability").

The attitude's fast Hamiltonian in region G is H = Phi^2/2 - cos(2 phi)/2 - Re[delta
e^{-2 i theta} e^{2 i phi}]/2. Today's model removes its time dependence, the orbit's, by the
adiabatic series to eps order K: each harmonic e^{i (k psi - j M)} by the truncated series of
1/(k omega - j n) in r = j n / (k omega). Near k omega = m n that is a small divisor, and what
the series leaves is nearly the whole harmonic for every K. The resonant model keeps it:

    H_kept = 2 Re sum_j C_j e^{i (k psi - j M)},   j = m - 4 .. m + 4,
    J' = -dH_kept/dpsi,   psi' = omega(J) + dH_kept/dJ   (fast time; the model runs in
    tau = eps t),

with C_j the harmonics of the series' remainder at eps order K, exact in delta
(`resonant_forcing`), omega the order-N frequency of today's model and the orbit driven by
A_eff(J), A_perp(J) at the moving J. Every other harmonic stays removed as today; away from
the resonance, dropping H_kept (the non-resonant model) is today's model exactly.

The orbit keeps the same harmonic of its force. Today's model drives the orbit by the
psi-average of the SRP factors a_u, a_perp; their harmonic e^{i k psi}, which it drops, turns
at k omega and the orbit's harmonic m at m n, so at the resonance the two make a slowly
turning force. It is the factors' harmonic k in the mean variables of the order-N, eps-order-K
normal form (`averaged.observable_harmonic`), a_k = A cos k psi + B sin k psi with A, B local
in J and the slow quantities: a_perp's is of order one (the attitude's swing), and at run
j = 342 it moves e by up to 5e-7 over a year (docs/averaging.md). It is kept whole, every
orbital harmonic of it; what is not resonant in it is the orbit's short-period answer to the
attitude's swing, which the full system has too (~5e-8 in e).

Why exact in delta: at the sail's orbits the forcing's harmonic m ~ 11 comes mostly from the
pendulum's nonlinear response to delta, not from delta's own harmonic. At e = 0.25 the
Hansen coefficient of delta^2 at j = 11 is 107 times that of delta, which D0 ~ 0.026 does not
make up (docs/averaging.md). The kept term's size then swings with W = varpi - lam over the
year, between 0.04 and 2.5 times its first-order value.

The states are the orbit, the Sun's longitude, J and the mean angle psi. psi turns at omega,
not slowly; the resonant angle k psi - m M - 2 W is the `resonant_angle` observable.
Integrating psi instead of it keeps the orbit's anomaly out of the derivatives: the phase of
the forcing is that of the integrated orbit itself, J2 and the SRP included, which the
resonance is sensitive to (11 n differs from its Kepler value by about the detuning at
j = 342, alpha = 45 deg).
"""

from __future__ import annotations

import dataclasses

import sympy as sp

from .model import OdeModel, slow_definitions, srp_factors_g
from .orbit_forcing import kepler_elements
from .resonant_forcing import Pendulum, kept_hamiltonian, remainder_harmonics
from .symbols import AVERAGED_STATES, FULL_G_PARAMS, J, c2, c4, eps, lam, phi, vx, vy, x, y

psi = sp.Symbol("psi", real=True)
RESONANT_STATES = (*AVERAGED_STATES, J, psi)
RESONANT_PARAMS = FULL_G_PARAMS  # J is a state


def check_resonance(resonance: object) -> tuple[int, int]:
    """(k, m) of a resonance k:m: k (the attitude's harmonic) 1 or 2, m (the orbit's) >= 1."""
    pair = isinstance(resonance, tuple) and len(resonance) == 2
    if not pair or not all(isinstance(v, int) and not isinstance(v, bool) for v in resonance):
        raise ValueError(f"a resonance is a pair of integers (k, m), not {resonance!r}")
    k, m = resonance
    if k not in (1, 2) or m < 1:
        raise ValueError(f"resonance {k}:{m}: the attitude's harmonic k is 1 or 2 (the gravity "
                         "gradient's cos 2 phi, sin 2 phi), the orbit's m >= 1")  # fmt: skip
    return k, m


def attitude_harmonic(k: int, order: int) -> sp.Expr:
    """E_k(J): the coefficient of e^{i k psi} in e^{2 i phi} written in the mean variables of
    the order-N normal form without the gravity gradient (cos 2 phi = sum_l 2 E_l cos l psi
    over even l > 0, sin 2 phi = sum_l 2 E_l sin l psi over odd l)."""
    from .averaged import observable_in_mean_variables
    from .averaged import psi as series_psi

    f = sp.sin(2 * phi) if k % 2 else sp.cos(2 * phi)
    series = sp.expand(observable_in_mean_variables(f, order))
    trig = (sp.sin if k % 2 else sp.cos)(k * series_psi)
    coeff = series.coeff(trig)
    if coeff.has(series_psi) or coeff == 0:
        raise AssertionError(f"internal: no harmonic {k} of the attitude at order {order}")
    return coeff / 2


# the orbit harmonics kept beside m: the mean angle's rate carries delta cos 2 theta, whose
# harmonics 1..4 of M modulate its phase, so the harmonics m - 4 .. m + 4 of the forcing reach
# the resonance through those sidebands
SIDEBANDS = 4


def window(m: int) -> tuple[int, ...]:
    """The orbit harmonics j of the kept terms e^{i (k psi - j M)} of a k:m resonance."""
    return tuple(j for j in range(m - SIDEBANDS, m + SIDEBANDS + 1) if j >= 1)


def unit_pendulum(k: int, order: int, lib: str | None = None) -> Pendulum:
    """c_k, omega_hat and their J-derivatives of the unit pendulum at order N: SymPy
    callables (lib None) or lambdified in ``lib``."""
    from .averaged import frequency

    c, w = attitude_harmonic(k, order), frequency(order)
    exprs = (c, sp.diff(c, J), w, sp.diff(w, J))
    if lib is None:
        return Pendulum(*(sp.Lambda(J, ex) for ex in exprs))
    return Pendulum(*(sp.lambdify(J, ex, lib) for ex in exprs))


def resonant_model(
    order: int, eps_order: int, resonance: tuple[int, int], nodes: int | None = None
) -> OdeModel:
    """The order-N, eps-order-K averaged gg model with the k:m resonant terms kept (module
    docstring). ``nodes``: the forcing's quadrature nodes, `forcing_nodes` unless given (a
    model with other nodes is named with a suffix _q<nodes>)."""
    from .averaged_model import averaged_model, model_name

    k, m = check_resonance(resonance)
    base = averaged_model(order, gg=True, eps_order=eps_order)
    el = kepler_elements(x, y, vx, vy)
    a_o, e_o, M_o, w_o = sp.symbols("a_orb e_orb M_orb varpi_orb", real=True)
    # the arguments of the anomaly's and the pericentre's atan2, as values of their own
    esE, ecE, ex, ey = sp.symbols("esE_orb ecE_orb ex_orb ey_orb", real=True)
    c2W, s2W = sp.symbols("c2W_orb s2W_orb", real=True)
    E_args, w_args = el["E"].args, el["varpi"].args
    omega = sp.Symbol("omega_res", real=True)
    kept: list[tuple[sp.Symbol, sp.Expr]] = []

    def define(name: str, value: sp.Expr) -> sp.Symbol:
        kept.append((sym := sp.Symbol(f"rf_{name}", real=True), value))
        return sym

    # cos 2W, sin 2W of W = varpi - lam, from the eccentricity vector (ex, ey) = e (cos varpi,
    # sin varpi)
    c2w, s2w = (ex**2 - ey**2) / e_o**2, 2 * ex * ey / e_o**2
    harmonics = remainder_harmonics(J, e_o, a_o, c2W, s2W, eps, c2, k, eps_order, window(m),
                                    unit_pendulum(k, order), sp, define, nodes)  # fmt: skip
    H, dH_dpsi, dH_dJ = kept_hamiltonian(harmonics, k, psi, M_o, sp)
    (a_uc, a_us, a_pc, a_ps), force = force_harmonic(k, order, eps_order)
    a_u = a_uc * sp.cos(k * psi) + a_us * sp.sin(k * psi)
    a_p = a_pc * sp.cos(k * psi) + a_ps * sp.sin(k * psi)
    definitions = (
        *(base.definitions if eps_order else slow_definitions(0)),
        *force,
        (a_o, el["a"]), (esE, E_args[0]), (ecE, E_args[1]), (e_o, sp.sqrt(esE**2 + ecE**2)),
        (M_o, sp.atan2(esE, ecE) - esE), (ex, w_args[1]), (ey, w_args[0]),
        (w_o, sp.atan2(ey, ex)),
        (c2W, c2w * sp.cos(2 * lam) + s2w * sp.sin(2 * lam)),
        (s2W, s2w * sp.cos(2 * lam) - c2w * sp.sin(2 * lam)),
        *kept,
        (omega, base.observables["frequency"]),
    )  # fmt: skip
    vx_dot, vy_dot = base.rhs[2:4]
    rhs = (*base.rhs[:2], vx_dot + c4 * (a_u * sp.cos(lam) - a_p * sp.sin(lam)),
           vy_dot + c4 * (a_u * sp.sin(lam) + a_p * sp.cos(lam)), base.rhs[4],
           -dH_dpsi / eps, (omega + dH_dJ) / eps)  # fmt: skip
    s1 = k * psi - m * M_o - 2 * (w_o - lam)
    observables = dict(base.observables) | {
        "J": J,
        "resonant_angle": sp.atan2(sp.sin(s1), sp.cos(s1)),
        "resonant_term": H,
    }
    # today's model with J and psi as states and the kept terms: its events, orbit states and
    # every other declaration carry over
    return dataclasses.replace(
        base,
        name=model_name(order, True, eps_order) + f"_res{k}_{m}" + (f"_q{nodes}" if nodes else ""),
        description=base.description.replace(", slow time", "")
        + f", with the {k}:{m} resonant terms of the orbit's forcing kept, slow time",
        states=RESONANT_STATES,
        params=RESONANT_PARAMS,
        rhs=rhs,
        observables=observables,
        definitions=definitions,
        header_note=(
            "Slow time tau. J and the mean angle psi are states: the harmonics near k:m of the "
            "orbit's gravity-gradient forcing drive them (the resonant normal form)."
        ),
    )


def force_harmonic(k: int, order: int, eps_order: int):
    """The harmonic k of the SRP factors a_u, a_perp in the mean variables (module docstring):
    the symbols (a_u cos, a_u sin, a_perp cos, a_perp sin) of its coefficients, and their
    definitions in J and the slow quantities of `model.slow_definitions`."""
    from .averaged import observable_harmonic
    from .averaged_model import by_slow_monomial, in_slow_symbols

    slow = tuple(s for s, _ in slow_definitions(eps_order))
    names = sp.symbols("au_res_c au_res_s ap_res_c ap_res_s", real=True)
    values = [by_slow_monomial(in_slow_symbols(c), slow) for f in srp_factors_g()
              for c in observable_harmonic(f, k, order, True, eps_order)]  # fmt: skip
    return names, tuple(zip(names, values, strict=True))
