"""A System whose slow states move on their own: the normal form to eps order K.

The pendulum whose length grows, H = p^2 / (2 l^2) + g l (1 - cos q), l' = eps l. Along a full
integration over t = 0.5 / eps (l grows by e^(1/2)), the mean action of `to_mean` at eps order
K varies by C_K eps^(K+1): halving eps divides its variation by 2^(K+1), and each order gains
about three orders of magnitude at eps = 1e-3. The averaged model's angle follows the full
one's to a phase error that falls with K too.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lieavg
from lieavg.symbolic.system import SystemDefinitionError

q, p, l = sp.symbols("q p l", real=True)
eps, g = sp.symbols("eps g", positive=True)
START = {"q": 0.4, "p": 0.0, "l": 1.0}
ORDER = 6


def lengthening(eps_value: float):
    H = p**2 / (2 * l**2) + g * l * (1 - sp.cos(q))
    return lieavg.System(fast=(q, p), hamiltonian=H, slow=(l,), slow_rhs=(eps * l,),
                         parameters={eps: eps_value, g: 1.0}, small=eps,
                         name="lengthening")  # fmt: skip


def _run(eps_value: float, orders=(0, 1, 2)):
    """{K: (variation of J_K along the full run, max phase error of the averaged model)}."""
    S = lengthening(eps_value)
    t_end = 0.5 / eps_value
    ts = np.linspace(0, t_end, 401)
    full = S.simulate("full", initial=START, t_end=t_end, tol=1e-13, t_eval=ts)
    out = {}
    for K in orders:
        A = S.averaged(ORDER, eps_order=K)
        mean = np.array([A.to_mean(a, b, l=c) for a, b, c in full.states])
        avg = S.simulate("averaged", order=ORDER, eps_order=K, initial=START, t_end=t_end,
                         tol=1e-13, t_eval=ts)  # fmt: skip
        phase = np.angle(np.exp(1j * (mean[:, 1] - avg.states[:, 2])))
        out[K] = (float(np.ptp(mean[:, 0])), float(np.max(np.abs(phase))))
        assert avg.eps_order == K and np.all(avg.states[:, 1] == avg.states[0, 1])
    return out


@pytest.mark.slow  # a convergence study (two eps, three K); the quick eps tests stay below
def test_the_mean_action_is_invariant_to_eps_order_k_plus_one():
    coarse, fine = _run(2e-3), _run(1e-3)
    for K in (0, 1, 2):
        # C_K eps^(K+1): the ratio 2^(K+1), up to the next order's share (eps times C_(K+1) /
        # C_K, a few per cent here) and the rounding of to_mean (1e-16 of J ~ 0.08)
        ratio = coarse[K][0] / fine[K][0]
        assert 2 ** (K + 1) * 0.8 <= ratio <= 2 ** (K + 1) * 1.25, (K, ratio)
    for K in (1, 2):  # each order: the next power of eps ~ 1e-3 times a modest constant
        assert fine[K][0] < 1e-2 * fine[K - 1][0]
    # the averaged model's angle: the frequency's eps^2 term is K = 2's
    assert fine[2][1] < 1e-3 * fine[0][1]


def test_eps_order_is_refused_where_it_does_not_apply():
    S = lengthening(1e-3)
    with pytest.raises(SystemDefinitionError, match="eps_order must be an integer in 0..4"):
        S.averaged(2, eps_order=5)
    with pytest.raises(SystemDefinitionError, match="eps_order must be an integer"):
        S.averaged(4, eps_order=1.0)
    H = p**2 / (2 * l**2) + g * l * (1 - sp.cos(q))
    unnamed = lieavg.System(fast=(q, p), hamiltonian=H, slow=(l,), slow_rhs=(eps * l,),
                            parameters={eps: 1e-3, g: 1.0}, name="unnamed")  # fmt: skip
    with pytest.raises(SystemDefinitionError, match="name it, System"):
        unnamed.averaged(4, eps_order=1)
    coupled = lieavg.System(fast=(q, p), hamiltonian=H, slow=(l,), slow_rhs=(eps * p**2,),
                            parameters={eps: 1e-3, g: 1.0}, small=eps, name="coupled")  # fmt: skip
    with pytest.raises(SystemDefinitionError, match="the rate of l depends on q, p"):
        coupled.averaged(4, eps_order=1)
    with pytest.raises(SystemDefinitionError, match="does not vanish at eps = 0"):
        lieavg.System(fast=(q, p), hamiltonian=H, slow=(l,), slow_rhs=(eps * l + 1,),
                      parameters={eps: 1e-3, g: 1.0}, small=eps)  # fmt: skip
    with pytest.raises(SystemDefinitionError, match="small must be one of the parameters"):
        lieavg.System(fast=(q, p), hamiltonian=H, slow=(l,), slow_rhs=(eps * l,),
                      parameters={eps: 1e-3, g: 1.0}, small=g * eps)  # fmt: skip
    with pytest.raises(SystemDefinitionError, match="the full model takes neither"):
        S.simulate("full", initial=START, t_end=1.0, eps_order=1)


def test_eps_order_zero_is_the_frozen_normal_form_and_k_2_corrects_the_frequency():
    """K = 0 is the frozen form. The first rate enters the normal form only through averages
    that vanish (its terms are odd in the angle), so K = 1 keeps the frozen frequency; K = 2
    adds the eps^2 term, which vanishes with eps."""
    S = lengthening(1e-3)
    assert S.averaged(4).normal_form() == S.averaged(4, eps_order=0).normal_form()
    K1, K2 = S.averaged(4, eps_order=1), S.averaged(4, eps_order=2)
    assert K1.model.name == "lengthening_averaged_n4_k1"
    frozen = S.averaged(4).frequency_expr
    assert sp.simplify(K1.frequency_expr - frozen) == 0
    assert K2.frequency_expr.has(eps)
    assert sp.simplify(K2.frequency_expr.subs(eps, 0) - frozen) == 0


def test_at_eps_order_k_the_unfollowed_part_of_the_rates_still_moves_j():
    """z' = eps z (1 + q^2) with drift eps z: the normalization follows the drift; the rest,
    eps z q^2, makes J drift as at eps order 0 (its first-order term, eps J^2 / (4 sqrt z)).
    It is averaged to first order: the K = 1 map's slow derivatives (z' / omega0, of eps
    order 1) would add eps^2 terms, as many as the second-order averaging it leaves out, so
    they are left out too (`Averaged._action_gradient`) and K = 1 gives the same drift."""
    z = sp.Symbol("z", real=True)
    S = lieavg.System(fast=(q, p), hamiltonian=p**2 / 2 + z * q**2 / 2, slow=(z,),
                      slow_rhs=(eps * z * (1 + q**2),), drift=(eps * z,),
                      parameters={eps: 1e-3}, small=eps, name="partly_driven")  # fmt: skip
    J = sp.Symbol("J", real=True)
    first = eps * J**2 / (4 * sp.sqrt(z))
    assert sp.simplify(S.averaged(4).action_rate_expr - first) == 0
    k1 = S.averaged(4, eps_order=1).action_rate_expr
    assert sp.simplify(k1 - first) == 0
