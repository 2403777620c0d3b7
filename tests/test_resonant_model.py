"""The averaged sail at a commensurability (`symbolic.resonant_model`): the attitude's
harmonic against the exact pendulum, the choice of the resonance from an initial state, the
refusals, and (slow) the C of a resonant model against SymPy and CasADi. The resonant run
j = 342 at alpha = 45 deg against the full system is a measurement (docs/results.md): its
48-node model takes minutes to build."""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from lieavg.runtime import api
from lieavg.runtime.case import paper
from lieavg.runtime.errors import UsageError
from lieavg.runtime.experiment import full_initial_state, model_parameters, phi0_of_index
from lieavg.symbolic.registry import model_key
from lieavg.symbolic.resonance_zones import choose_resonance
from lieavg.symbolic.resonant_model import attitude_harmonic, check_resonance
from lieavg.symbolic.scaling import constants
from lieavg.symbolic.symbols import J


def exact_pendulum_harmonic(phi_max: float) -> tuple[float, float]:
    """(J, E_1) of the pendulum H = Phi^2/2 - cos(2 phi)/2 with amplitude phi_max: its action
    1/(2 pi) oint Phi dphi and half the first sine coefficient of sin 2 phi in its angle
    psi = 2 pi t / T, from phi = 0, Phi > 0 at t = 0 (the series' convention)."""
    Phi0 = math.sqrt(1 - math.cos(2 * phi_max))  # H(0, Phi0) = H(phi_max, 0)

    def f(t, s):
        return [s[1], -math.sin(2 * s[0]), s[1] ** 2, 0.0]

    def up(t, s):  # phi back to 0 going upward: one period
        return s[0]

    up.direction = 1
    T_guess = 2 * math.pi / math.sqrt(2)
    sol = solve_ivp(f, (0, 2 * T_guess), [0.0, Phi0, 0.0, 0.0], method="DOP853", rtol=1e-13,
                    atol=1e-14, events=up, dense_output=True)  # fmt: skip
    T = float(sol.t_events[0][-1] if sol.t_events[0][0] < 1e-9 else sol.t_events[0][0])
    action = float(sol.sol(T)[2]) / (2 * math.pi)  # oint Phi dphi = int Phi^2 dt
    ts = np.linspace(0, T, 4097)[:-1]
    phi = sol.sol(ts)[0]
    s1 = 2 * np.mean(np.sin(2 * phi) * np.sin(2 * np.pi * ts / T))
    return action, s1 / 2


def test_attitude_harmonic_is_the_exact_pendulums() -> None:
    """E_1^(8)(J) against the exact pendulum at amplitude 0.3 (J ~ 0.06): the series' truncation
    is O(J^(17/2)) ~ 1e-10 of the leading term, the trapezoid rule on a smooth periodic
    integrand is exact to rounding, so 1e-9 relative bounds both."""
    action, ref = exact_pendulum_harmonic(0.3)
    got = float(attitude_harmonic(1, 8).subs(J, action))
    assert abs(got - ref) <= 1e-9 * abs(ref), (got, ref)
    # the first order alone misses it by its J^(3/2) term: the comparison is not vacuous
    lead = float(attitude_harmonic(1, 1).subs(J, action))
    assert abs(lead - ref) > 1e-4 * abs(ref)


def test_choice_of_the_resonance_from_the_initial_state() -> None:
    """At alpha = 45 deg run j = 342 (10.99 attitude cycles per orbit, docs/results.md) lies in
    the 1:11 zone; its neighbours (>= 0.25 cycles from any commensurability) lie in none."""
    case = paper()
    p = case.sail
    pars = model_parameters(p, constants(p))
    p_g = [pars[n] for n in ("alpha", "eta", "eps", "c2", "c3", "c4", "nsun")]
    picks = {j: choose_resonance(full_initial_state(p, phi0_of_index(j, p.alpha), case=case),
                                 p_g, 8, 0) for j in (274, 342, 411)}  # fmt: skip
    assert picks == {274: None, 342: (1, 11), 411: None}


def test_resonances_are_refused_where_they_do_not_apply() -> None:
    with pytest.raises(ValueError, match="gravity-gradient"):
        model_key("averaged", 8, False, 0, (1, 11))
    for bad in ((3, 11), (1, 0), (1.0, 11), "1:11", (1, 11, 2)):
        with pytest.raises(ValueError):
            check_resonance(bad)  # type: ignore[arg-type]
    assert model_key("full_g", None, False, 0, (1, 11)).resonance is None
    assert model_key("averaged", 8, True, 2, (1, 11)).state_names[-2:] == ("J", "psi")
    with pytest.raises(UsageError, match="gravity-gradient"):
        api.make_task(paper(), "averaged", j=342, resonance="1:11")
    with pytest.raises(UsageError, match="allowed auto, off or K:M"):
        api.make_task(paper(), "averaged", j=342, gg=True, resonance="1-11")
    import dataclasses

    for e in (0.0, 0.5):  # no anomaly; beyond the tested quadrature
        orbit = dataclasses.replace(paper().orbit, e=e, a_km=9000.0 if e < 0.4 else 20000.0)
        case = dataclasses.replace(paper(), orbit=orbit)
        with pytest.raises(UsageError, match="0 < e <= 0.4"):
            api.make_task(case, "averaged", j=342, gg=True, resonance="1:11")
    task = api.make_task(paper(), "averaged", j=342, gg=True, resonance="1:11")
    assert task.resonance == (1, 11) and task.model_key.resonance == (1, 11)
    assert api.make_task(paper(), "averaged", j=342, gg=True).resonance is None


@pytest.mark.slow
def test_resonant_model_c_casadi_and_sympy_agree() -> None:
    """A resonant model's C against CasADi and against its definitions evaluated in order by
    SymPy (each one lambdified), at bound orbits with e <= 0.4, J in (0, 0.5) and delta below
    0.4 (the frozen pendulum of strength |1 + d| stays away from s = 0); its C Jacobian
    (forward through the definitions) against CasADi's algorithmic one. The forcing's
    quadrature on 4 nodes makes the program of 48 (each node the same steps), at eps order 2
    (one spectral step, the last by parts). The closed-form reference of tests/test_emit_c.py is out
    of reach here: differentiating the expanded chain of the nodes does not finish in 20 min.

    Tolerance: each output is a few thousand rounded double operations (~1e-13 of the terms'
    scale), and its terms exceed the output's own scale over the samples by the cancellation of
    the harmonics' sums, below ~1e3; 1e-8 of each output's scale over the samples covers both
    with a factor 10."""
    from test_emit_c import N_SAMPLES, build_lib, c_eval, casadi_eval

    from lieavg.symbolic.emit_casadi import casadi_functions
    from lieavg.symbolic.resonant_model import resonant_model

    model = resonant_model(2, 2, (1, 11), nodes=4)
    rng = np.random.default_rng(zlib.crc32(b"resonant"))
    n = N_SAMPLES
    a = rng.uniform(0.4, 2.0, n)
    e = rng.uniform(0.05, 0.4, n)
    E = rng.uniform(-np.pi, np.pi, n)
    w = rng.uniform(-np.pi, np.pi, n)
    r = a * (1 - e * np.cos(E))
    f = np.arctan2(np.sqrt(1 - e * e) * np.sin(E), np.cos(E) - e)
    p_ = a * (1 - e * e)
    rdot, rfdot = e * np.sin(f) / np.sqrt(p_), np.sqrt(p_) / r
    L = f + w
    states = {"x": r * np.cos(L), "y": r * np.sin(L),
              "vx": rdot * np.cos(L) - rfdot * np.sin(L),
              "vy": rdot * np.sin(L) + rfdot * np.cos(L),
              "lam": rng.uniform(-np.pi, np.pi, n), "J": rng.uniform(0.01, 0.5, n),
              "psi": rng.uniform(-np.pi, np.pi, n)}  # fmt: skip
    xs = np.column_stack([states[k] for k in model.state_names])
    params = {"alpha": rng.uniform(0.2, 1.5, n), "eta": rng.uniform(0.0, 1.0, n),
              "eps": rng.uniform(0.01, 0.04, n), "c2": rng.uniform(0.0, 3.0, n),
              "c3": rng.uniform(0.0, 1e-3, n), "c4": rng.uniform(0.0, 0.1, n),
              "nsun": rng.uniform(0.0, 0.1, n)}  # fmt: skip
    ps = np.column_stack([params[k] for k in model.param_names])
    n_s = len(model.states)
    lib = build_lib(model)
    fns = casadi_functions(model)
    c_rhs = c_eval(lib, f"lieavg_{model.name}_rhs", xs, ps, n_s)
    ca_rhs = casadi_eval(fns[f"{model.name}_rhs"], xs, ps)
    c_jac = c_eval(lib, f"lieavg_{model.name}_jac", xs, ps, n_s * n_s)
    ca_jac = casadi_eval(fns[f"{model.name}_jac"], xs, ps)
    ca_jac = ca_jac.reshape(len(xs), n_s, n_s).transpose(0, 2, 1).reshape(len(xs), n_s * n_s)
    values = dict(zip(model.states, xs.T, strict=True)) | dict(zip(model.params, ps.T,
                                                                    strict=True))  # fmt: skip
    for sym, expr in model.definitions:
        args = sorted(sp.sympify(expr).free_symbols, key=str)
        values[sym] = np.broadcast_to(sp.lambdify(args, expr, "numpy")(
            *[values[a] for a in args]), len(xs))  # fmt: skip
    ref = np.column_stack([np.broadcast_to(sp.lambdify(sorted(e.free_symbols, key=str), e,
                           "numpy")(*[values[a] for a in sorted(e.free_symbols, key=str)]),
                           len(xs)) for e in map(sp.sympify, model.rhs)])  # fmt: skip
    scale = np.max(np.abs(ref), axis=0)
    assert np.all(scale > 0) and np.all(np.isfinite(ref))
    for got, what in ((c_rhs, "C"), (ca_rhs, "CasADi")):
        assert np.all(np.abs(got - ref) <= 1e-8 * scale), (
            what,
            np.max(np.abs(got - ref) / scale, axis=0),
        )
    jscale = np.max(np.abs(ca_jac), axis=0) + 1e-300
    assert np.count_nonzero(jscale > 1e-200) >= 20  # of 49: lam's row is 0
    assert np.all(np.abs(c_jac - ca_jac) <= 1e-8 * jscale), np.max(np.abs(c_jac - ca_jac) / jscale)
    # not vacuous: the kept terms move J and psi at every sample
    i_J = model.state_names.index("J")
    assert np.all(np.abs(ref[:, i_J]) > 0)
