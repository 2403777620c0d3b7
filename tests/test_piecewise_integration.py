"""The piecewise model's event-switching integration: switching manifolds located on the dense
output, the region changed there and the step sequence restarted."""

import numpy as np
import pytest
import sympy as sp
from bounds import agree, gamma

from lieavg.runtime import experiment as xp
from lieavg.runtime.integrate import integrator
from lieavg.symbolic import model
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants
from lieavg.symbolic.symbols import Phi, alpha, delta, k02_k11, k20_k11, phi, theta


@pytest.fixture(scope="module")
def sail():
    p = SailParameters.from_degrees(45, d=0.2)  # d != 0: single-panel torque has k20, k02
    return p, constants(p)


def test_frozen_attitude_energy_conserved_across_switches(sail):
    """eps = 0 freezes the orbit: the attitude is the 1-DOF system K_0 (C^1, piecewise)."""
    p, c = sail
    pars = xp.model_parameters(p, c) | {"eps": 0.0}
    y0 = xp.full_initial_state(p, 0.0, Phi0=1.2)
    integ = integrator("full_piecewise")
    tr = integ.run(y0, pars, 300.0, rtol=1e-13, atol=1e-13)
    assert tr.stop_reason == "done" and tr.region_switches > 50
    K = model.fast_hamiltonian_piecewise().subs({delta: 0, theta: 0})
    vals = {alpha: p.alpha, k20_k11: c.k20 / c.k11, k02_k11: c.k02 / c.k11}
    energy = sp.lambdify((phi, Phi), K.subs(vals))
    grad = sp.lambdify((phi, Phi), [sp.diff(K.subs(vals), v) for v in (phi, Phi)])

    def end_energy(t):
        return energy((t.y_end[0] + np.pi) % (2 * np.pi) - np.pi, t.y_end[1])

    # bound: the run's energy error against itself at tol / 100, plus |grad K| x that run's
    # rounding floor (gamma_4 per step at the state's size) and the rounding of K (gamma_16)
    tight = integ.run(y0, pars, 300.0, rtol=1e-15, atol=1e-15)
    wrapped = (tight.y_end[0] + np.pi) % (2 * np.pi) - np.pi
    g = np.abs(grad(wrapped, tight.y_end[1])).max()
    bound = abs(end_energy(tr) - end_energy(tight))
    bound += g * tight.steps * gamma(4) * np.abs(tight.y_end[:2]).max()
    bound += gamma(16) * (abs(energy(0.0, 1.2)) + 1)
    agree(
        end_energy(tr) - energy(0.0, 1.2),
        10 * bound,
        bound=bound,
        why="energy vs tol/100 run + |grad K| x rounding floor",
        label="K_0 after 300 time units",
    )


@pytest.mark.slow  # scipy on the lambdified rhs: 20 s; the switches stay covered by the others here
def test_piecewise_matches_brute_force_reference(sail):
    p, c = sail
    from scipy.integrate import solve_ivp

    pars = xp.model_parameters(p, c)
    y0 = xp.full_initial_state(p, 0.0, Phi0=1.2)
    tr = integrator("full_piecewise").run(y0, pars, 200.0)
    m = model.full_piecewise()
    f = sp.lambdify(m.states + m.params, list(m.rhs), "numpy")
    pv = [pars[n] for n in m.param_names]
    ref = solve_ivp(lambda t, y: np.array(f(*y, *pv), dtype=float), (0, 200), y0,
                    method="DOP853", rtol=1e-13, atol=1e-13)  # fmt: skip
    assert tr.region_switches > 50
    # scipy steps over the C^1 switching manifolds without locating them, so its tolerance does
    # not bound its error there (each unlocated switch costs a low-order local error): no
    # derived bound; 1e-6 is a margin, not a bound
    agree(
        ref.y[:, -1] - tr.y_end[:7],
        1e-6,
        bound=None,
        why="unlocated C^1 switches in the reference: no bound",
        label="piecewise vs brute-force scipy",
    )


def test_piecewise_equals_region_g_model_inside_g(sail):
    p, c = sail
    pars = xp.model_parameters(p, c)
    y0 = xp.full_initial_state(p, 0.3)
    a = integrator("full_piecewise").run(y0, pars, 300.0)
    b = integrator("full_g").run(y0, pars, 300.0)
    assert a.region_switches == 0 and a.final_region == 0
    assert np.array_equal(a.y_end, b.y_end)


def test_switching_located_in_steps_that_also_have_other_events(sail):
    """Dense output requested at many times (an event in almost every step) must not hide a
    switching manifold crossed in the same step."""
    p, c = sail
    pars = xp.model_parameters(p, c)
    y0 = xp.full_initial_state(p, 0.0, Phi0=1.2)
    integ = integrator("full_piecewise")
    plain = integ.run(y0, pars, 200.0)
    sampled = integ.run(y0, pars, 200.0, t_out=np.linspace(0.01, 199.99, 40000))
    assert sampled.region_switches == plain.region_switches > 50
    # dense output does not change the steps: at most each step's rounding differs
    bound = plain.steps * gamma(4) * np.abs(plain.y_end[:7]).max()
    agree(
        sampled.y_end[:7] - plain.y_end[:7],
        10 * bound,
        bound=bound,
        why="same steps: rounding floor steps x gamma_4 x |y|",
        label="sampled vs plain y_end",
    )
