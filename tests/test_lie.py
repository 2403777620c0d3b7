"""Lie-series normalization: the homological step, the paper's Eq. 32 and the generator choices."""

from __future__ import annotations

import functools
import random
from fractions import Fraction

import pytest
import sympy as sp

from lieavg.symbolic import lie, model
from lieavg.symbolic.series import SeriesRing
from lieavg.symbolic.series_convert import to_rational_series
from lieavg.symbolic.symbols import delta, theta


@functools.cache
def k_g() -> sp.Expr:
    """The fast Hamiltonian with the gravity gradient: derived when first asked, not at
    collection (each test worker collects every module)."""
    return model.fast_hamiltonian_g()


def k0() -> sp.Expr:
    """The pendulum: k_g at delta = 0."""
    return k_g().subs(delta, 0)


HAMILTONIANS = {"pendulum": k0, "gravity-gradient": k_g}
Js = sp.Symbol("J", positive=True)
I_s, psi_s = sp.symbols("I psi", positive=True)


def eq32_pendulum(j: int) -> sp.Expr:
    """Eq. 32 as printed: coefficient of Phibar^j in <K_eps> (pendulum part)."""
    if j == 1:
        return sp.sqrt(2)
    return (-1) ** (j + 1) * sp.sqrt(2) ** j / 2 / sp.factorial(j) ** 2


def eq32_delta(j: int) -> sp.Expr:
    """Eq. 32's delta part per unit eps^2 c2/r^3 cos 2theta: (-1)^j 2^(j/2) / (j!)^2."""
    return (-1) ** j * sp.sqrt(2) ** j / sp.factorial(j) ** 2


def test_order1_reproduces_eq32_where_right_and_differs_from_third_power():
    b = lie.coefficients_in_J(lie.normalize(k0(), 1).normal_form)
    assert b[0] == sp.Rational(-1, 2)  # the constant Eq. 32 drops
    assert b[1] == eq32_pendulum(1) and b[2] == eq32_pendulum(2)  # sqrt2 J - J^2/4
    high = lie.coefficients_in_J(lie.normalize(k0(), 6).normal_form)
    assert high[2] == eq32_pendulum(2)
    for j in range(3, 8):
        assert sp.simplify(high[j] - eq32_pendulum(j)) != 0, j  # Eq. 32 is wrong from J^3 on
    # the exact values (checked against the elliptic period in test_pendulum_convergence)
    assert high[3] == -sp.sqrt(2) / 32 and high[4] == sp.Rational(-5, 256)
    assert eq32_pendulum(3) == sp.sqrt(2) / 36


def test_gravity_gradient_normal_form_first_order_vs_eq32():
    # K_eps has -(delta/2) cos(2theta - 2phi) (ERRATA 4): Eq. 32's delta series times -1/2
    nf = lie.normalize(k_g(), 3, delta_weight=1)
    b = lie.coefficients_in_J(nf.normal_form, [delta, sp.cos(2 * theta), sp.sin(2 * theta)])
    for j in (0, 1):
        lin = sp.expand(b[j]).coeff(delta, 1)
        assert sp.simplify(lin - (-eq32_delta(j) / 2) * sp.cos(2 * theta)) == 0
    # at J^2 the delta-linear coefficient is no longer the naive average
    lin2 = sp.expand(b[2]).coeff(delta, 1)
    assert sp.simplify(lin2 - (-eq32_delta(2) / 2) * sp.cos(2 * theta)) != 0


def test_normal_form_is_angle_free_and_generators_solve_homological_equation():
    nf = lie.normalize(k0(), 8)
    I = nf.ring.action()
    H = to_rational_series(k0(), nf.ring, 9)
    for n, chi in nf.generators:
        assert chi.average().is_zero()
        assert chi.min_grade() == n + 1 == chi.max_grade()
    # the first generator removes the angle from the J^2 term: {I, chi_1} = -osc(H_2)
    n1, chi1 = nf.generators[0]
    assert n1 == 1
    assert I.bracket(chi1) == -H.part(2).oscillating()
    # the chain applied to the Hamiltonian gives the normal form, and back again
    assert nf.to_mean(H, 9).average() == nf.normal_form
    assert nf.to_mean(H, 9).oscillating().is_zero()
    assert nf.to_osculating(nf.normal_form, 9) == H


def test_normalized_hamiltonian_is_constant_along_the_pendulum():
    # the osculating expression of the mean action is a first integral: {I_mean, K0} = 0
    N = 10
    nf = lie.normalize(k0(), N)
    H = to_rational_series(k0(), nf.ring, N + 1)
    I_mean = nf.to_osculating(nf.ring.action(), N + 1)
    assert I_mean.bracket(H, N + 1).is_zero()
    assert not I_mean.bracket(H, N + 2).is_zero()  # beyond the order it is not exact


def _generic_hamiltonian(seed: int):
    rng = random.Random(seed)
    R = SeriesRing()
    terms = {(1, 0, "cos", ()): 1}
    for p in (Fraction(3, 2), 2, Fraction(5, 2), 3):
        for m in range(int(2 * p) + 1):
            if (2 * p - m) % 2 == 0:
                terms[(p, m, "cos", ())] = Fraction(rng.randint(-5, 5), 7)
                if m:
                    terms[(p, m, "sin", ())] = Fraction(rng.randint(-5, 5), 7)
    return R.from_real_terms(terms)


def test_generator_choices_differ_only_by_an_angle_shift():
    H = _generic_hamiltonian(1)  # no time-reversal symmetry
    za = lie.normalize(H, 4, generator="zero_average")
    ma = lie.normalize(H, 4, generator="mean_angle")
    assert za.normal_form == ma.normal_form  # same normal form in 1 DOF
    assert not ma.angle_generator.is_zero()  # the generators differ ...
    assert ma.angle_generator.oscillating().is_zero()  # ... by a function of I only
    assert not za.angle_offset().average().is_zero()
    assert ma.angle_offset().average().is_zero()  # <psi_old - psi> = 0 for "mean_angle"
    # same mean action and same averages of an observable
    R = H.ring
    obs = R.from_real_terms({(1, 2, "cos", ()): 1, (Fraction(3, 2), 1, "sin", ()): 3})
    assert za.to_mean(obs, 4).average() == ma.to_mean(obs, 4).average()
    assert za.to_osculating(R.action(), 5) == ma.to_osculating(R.action(), 5)
    assert za.to_mean(obs, 4) != ma.to_mean(obs, 4)


@pytest.mark.parametrize("name", ["pendulum", "gravity-gradient"])
def test_generator_choices_coincide_for_the_reversible_K_eps(name):
    K = HAMILTONIANS[name]()
    # K_eps is even in Phi (time reversal psi -> pi - psi): the angle offset of the
    # zero-average chain already has zero average, so the two choices of Remark 2 agree.
    za = lie.normalize(K, 5)
    ma = lie.normalize(K, 5, generator="mean_angle")
    assert za.angle_offset().average().is_zero()
    assert ma.angle_generator.is_zero()


def test_frequency_of_the_normal_form():
    nf = lie.normalize(k0(), 3)
    # dK~/dI with K~ = I - I^2/8 - ...: 1 - I/4 = 1 - (sqrt2/4) J; omega = sqrt2 dK~/dI
    w = lie.coefficients_in_J(nf.frequency_series())
    assert w[0] == 1 and w[1] == -sp.sqrt(2) / 4
    b = lie.coefficients_in_J(nf.normal_form)
    for k in range(0, 4):
        assert sp.simplify(sp.sqrt(2) * w[k] - (k + 1) * b[k + 1]) == 0


def test_bad_requests():
    with pytest.raises(ValueError, match="order"):
        lie.normalize(k0(), -1)
    with pytest.raises(ValueError, match="generator"):
        lie.normalize(k0(), 2, generator="other")
    with pytest.raises(ValueError, match="weight"):
        lie.normalize(k_g(), 2, delta_weight=Fraction(1, 2))
    # a Hamiltonian whose grade-1 part is not I (frequency 2)
    R = SeriesRing()
    with pytest.raises(ValueError, match="grade <= 1"):
        lie.normalize(R.action().scale(2), 3)
    # order 0 is the identity transformation
    nf = lie.normalize(k0(), 0)
    assert nf.generators == [] and nf.normal_form == R.action() + R.constant(Fraction(-1, 2))


@pytest.mark.parametrize(("name", "w"), [("pendulum", 1), ("gravity-gradient", 1),
                                         ("gravity-gradient", Fraction(3, 4))])  # fmt: skip
def test_single_generator_reproduces_the_chain(name, w):
    K = HAMILTONIANS[name]()
    nf = lie.normalize(K, 6, delta_weight=w)
    W = nf.generator()
    H = nf.hamiltonian
    assert H.exp_lie(W, 7) == nf.normal_form
    assert nf.normal_form.exp_lie(W, 7, sign=-1) == H
    z = nf.ring.z()
    assert z.exp_lie(W, Fraction(13, 2)) == nf.to_mean(z, Fraction(13, 2))
    # to first order in each grade W is the chain's generator
    n1, chi1 = nf.generators[0]
    assert W.part(n1 + 1) == chi1
