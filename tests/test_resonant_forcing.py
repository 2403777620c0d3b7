"""The resonant forcing's harmonics (`symbolic.resonant_forcing`), each by an independent route:
the frozen pendulum against the base normal form's series, the first order in delta against
the Hansen form, the quadrature in E against a spectral route in the mean anomaly with
Kepler's equation solved by Newton, the J-derivatives against finite differences, and the
SymPy form against the float form."""

from __future__ import annotations

import cmath
import math

import numpy as np
import sympy as sp

from lieavg.symbolic.averaged import frequency, observable_in_mean_variables, psi
from lieavg.symbolic.orbit_forcing import hansen_numeric
from lieavg.symbolic.resonant_forcing import forcing_nodes, remainder_harmonics
from lieavg.symbolic.resonant_model import attitude_harmonic, unit_pendulum
from lieavg.symbolic.symbols import J, delta, phi, theta

# the sail's orbit at alpha = 45 deg (docs/results.md): e = 0.25, a = 0.45, J of run j = 342
EPS, C2 = 0.036214394267882706, 1.8111843773776313
E_ORB, A_ORB, J0 = 0.25, 0.45, 0.176
WINDOW = tuple(range(7, 16))


def harmonics(k, K, W, e=E_ORB, a=A_ORB, c2=C2, Jv=J0, nodes=None, order=8):
    h = remainder_harmonics(Jv, e, a, math.cos(2 * W), math.sin(2 * W), EPS, c2, k, K, WINDOW,
                            unit_pendulum(k, order, "math"), math, nodes=nodes)  # fmt: skip
    return {j: complex(cr, ci) for j, cr, ci in zip(h.js, h.Cr, h.Ci, strict=True)}, h


def test_the_frozen_pendulum_is_the_base_normal_forms() -> None:
    """e^{2 i phi}'s harmonics k = 1, 2 in the mean variables of the order-N gg normal form
    (delta, theta frozen) against e^{-i beta} c_k(J / sqrt s) of the shifted, strengthened
    pendulum. The series' truncation error is bounded a posteriori by its change from order 6
    to order 8 (its terms fall geometrically in J and delta)."""
    Jv = 0.176
    for k in (1, 2):
        series = {}
        for order in (6, 8):
            f = sum(observable_in_mean_variables(trig(2 * phi), order, gg=True) * w
                    for trig, w in ((sp.cos, 1), (sp.sin, 1j)))  # fmt: skip
            f = sp.expand(f)
            a, b = f.coeff(sp.cos(k * psi)), f.coeff(sp.sin(k * psi))
            series[order] = (a - sp.I * b) / 2
        c_k = sp.lambdify(J, attitude_harmonic(k, 8), "math")
        for dv, th in ((0.03, 0.3), (0.06, 1.0), (0.06, 2.0)):
            one = 1 + dv * cmath.exp(-2j * th)
            exact = one.conjugate() / abs(one) * c_k(Jv / math.sqrt(abs(one)))
            got, lower = (complex(series[o].subs({J: Jv, delta: dv, theta: th}).evalf(20))
                          for o in (8, 6))  # fmt: skip
            assert abs(got - exact) <= abs(got - lower), (k, dv, th, got, exact)
            assert abs(got - exact) <= 1e-6 * abs(exact)
            # and delta's effect is not within the tolerance: the check is not vacuous
            assert abs(exact - c_k(Jv)) > 100 * abs(got - exact)


def hansen_first_order(k, K, W, c2):
    """-(D0/4) E_k r^{K+1} [X_j e^{-2iW} + (-1)^k X_-j e^{2iW}] with r = j n / (k omega)."""
    n = EPS * A_ORB**-1.5
    D0 = EPS**2 * c2 / A_ORB**3
    E_k = float(attitude_harmonic(k, 8).subs(J, J0))
    omega = float(frequency(8).subs(J, J0))
    out = {}
    for j in WINDOW:
        r = j * n / (k * omega)
        out[j] = (
            -D0
            / 4
            * E_k
            * r ** (K + 1)
            * (
                hansen_numeric(j, E_ORB) * cmath.exp(-2j * W)
                + (-1) ** k * hansen_numeric(-j, E_ORB) * cmath.exp(2j * W)
            )
        )
    return out


def test_first_order_in_delta_is_the_hansen_form() -> None:
    """As D0 -> 0 the harmonics tend to the Hansen form (the first-order model), and the
    difference falls as D0 itself: the nonlinearity in delta is all the difference. At the
    sail's D0 they differ by O(1) (the reason for the exact form)."""
    for k in (1, 2):
        for K in (0, 1, 2):
            devs = []
            for scale in (1e-5, 1e-6):
                got, _ = harmonics(k, K, 0.7, c2=C2 * scale)
                ref = hansen_first_order(k, K, 0.7, C2 * scale)
                devs.append(max(abs(got[j] - ref[j]) / abs(ref[j]) for j in (10, 11, 12)))
            assert devs[1] < 1e-4, (k, K, devs)
            assert 8 < devs[0] / devs[1] < 12.5, (k, K, devs)  # linear in D0
    got, _ = harmonics(1, 0, 0.7)
    ref = hansen_first_order(1, 0, 0.7, C2)
    assert abs(got[11] - ref[11]) > 0.3 * abs(ref[11])


def kepler_E(M, e):
    E = M + e * np.sin(M)
    for _ in range(60):
        E = E - (E - e * np.sin(E) - M) / (1 - e * np.cos(E))
    return E


def spectral_route(k, K, W, points=1024):
    """The same harmonics by another route: the frozen pendulum's Q on points equally spaced
    in the mean anomaly (Kepler's equation by Newton), d/dt = n d/dM by the FFT, the harmonics
    by the FFT."""
    n = EPS * A_ORB**-1.5
    D0 = EPS**2 * C2 / A_ORB**3
    M = 2 * np.pi * np.arange(points) / points
    E = kepler_E(M, E_ORB)
    ra = 1 - E_ORB * np.cos(E)
    f = np.arctan2(np.sqrt(1 - E_ORB**2) * np.sin(E), np.cos(E) - E_ORB)
    d = D0 / ra**3 * np.exp(-2j * (f + W))
    freq = np.fft.fftfreq(points, 1 / points)

    def ddt(values):
        return n * np.fft.ifft(1j * freq * np.fft.fft(values))

    pend = unit_pendulum(k, 8, "math")
    c = np.vectorize(pend.c)
    w_hat = np.vectorize(pend.omega)
    s = np.abs(1 + d)
    eib = (1 + d) / s
    Jh = J0 / np.sqrt(s)
    omega = np.sqrt(s) * w_hat(Jh)
    dd = ddt(d)
    Q = c(Jh) * (dd * np.conj(eib) + (-1) ** k * np.conj(dd) * eib) / (4j * k * omega)
    for _ in range(K):
        Q = -ddt(Q / (1j * k * omega))
    coef = np.fft.ifft(Q)  # 1/N sum Q e^{+i j M}: the coefficient of e^{-i j M}, at index j
    return {j: coef[j] for j in WINDOW}


def test_the_quadrature_in_E_against_the_spectral_route_in_M() -> None:
    """Both routes converge geometrically (analytic periodic integrands); the route in M on
    1024 points is at rounding, so the difference is the E-quadrature's own error, which the
    node count keeps within 1e-7 relative at j <= 15, e = 0.25 (2e-8 at j = 15, K = 2)."""
    for k, K, W in ((1, 0, 0.7), (1, 2, 0.7), (2, 1, 2.1)):
        got, _ = harmonics(k, K, W)
        ref = spectral_route(k, K, W)
        for j in WINDOW:
            assert abs(got[j] - ref[j]) <= 1e-7 * abs(ref[j]), (k, K, j, got[j], ref[j])


def test_the_node_count_converges() -> None:
    """forcing_nodes(15) = 48 against 128 nodes, at the limit e = 0.4 and at the sail's e:
    within 1e-5 relative at every harmonic of the window, eps order <= 2."""
    assert forcing_nodes(15) == 48 and forcing_nodes(17) == 64
    for e, a in ((0.25, 0.45), (0.4, 0.5625)):
        for K in (0, 2):
            got, _ = harmonics(1, K, 0.7, e=e, a=a)
            ref, _ = harmonics(1, K, 0.7, e=e, a=a, nodes=128)
            for j in WINDOW:
                assert abs(got[j] - ref[j]) <= 1e-5 * abs(ref[j]), (e, K, j)


def test_the_J_derivatives_are_the_harmonics_slopes() -> None:
    """dC_j/dJ against central differences with h = 1e-5: truncation h^2 |C'''| / 6 and
    rounding ~1e-16 |C| / h, both below 1e-8 of |dC|."""
    h = 1e-5
    for k, K in ((1, 0), (1, 2), (2, 1)):
        _, mid = harmonics(k, K, 0.7)
        _, up = harmonics(k, K, 0.7, Jv=J0 + h)
        _, down = harmonics(k, K, 0.7, Jv=J0 - h)
        for i in range(len(WINDOW)):
            for d, hi, lo in ((mid.dCr[i], up.Cr[i], down.Cr[i]),
                              (mid.dCi[i], up.Ci[i], down.Ci[i])):  # fmt: skip
                fd = (hi - lo) / (2 * h)
                scale = math.hypot(mid.dCr[i], mid.dCi[i])
                assert abs(d - fd) <= 1e-6 * scale, (k, K, i, d, fd)


def test_the_sympy_form_is_the_float_form() -> None:
    """The definitions the model is built from, evaluated in order, give the float values."""
    defs = []

    def define(name, value):
        defs.append((sym := sp.Symbol(f"rf_{name}", real=True), value))
        return sym

    Js, es, as_, cW, sW = sp.symbols("J e a cW sW", real=True)
    W = 1.3
    h = remainder_harmonics(Js, es, as_, cW, sW, EPS, C2, 1, 2, WINDOW, unit_pendulum(1, 4), sp,
                            define, nodes=16)  # fmt: skip
    values = {Js: J0, es: E_ORB, as_: A_ORB, cW: math.cos(2 * W), sW: math.sin(2 * W)}
    for sym, expr in defs:
        values[sym] = complex(sp.sympify(expr).xreplace(values).evalf(20))
    ref = remainder_harmonics(J0, E_ORB, A_ORB, math.cos(2 * W), math.sin(2 * W), EPS, C2, 1, 2,
                              WINDOW, unit_pendulum(1, 4, "math"), math, nodes=16)  # fmt: skip
    for a_, b_ in ((h.Cr, ref.Cr), (h.Ci, ref.Ci), (h.dCr, ref.dCr), (h.dCi, ref.dCi)):
        for s_, v in zip(a_, b_, strict=True):
            assert abs(values[s_] - v) <= 1e-12 * (abs(v) + 1e-3 * max(map(abs, b_)))
