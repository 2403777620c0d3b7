"""The generated DOP853 integrator: accuracy against an independent reference, events,
dense output and quadratures."""

import math

import numpy as np
import pytest
import sympy as sp
from bounds import agree, gamma
from scipy.integrate import solve_ivp

from lieavg.runtime import experiment as xp
from lieavg.runtime.integrate import integrator
from lieavg.symbolic import model
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants

THETA_TOL = 1e-15  # the C event root finder stops when its bracket in theta = (t - t_n)/h is this


def _floor(tr):
    """Rounding floor of a run: gamma_4 (y + h sum b_i k_i) per step, at the state's size."""
    return tr.steps * gamma(4) * np.abs(tr.y_end[:7]).max()


@pytest.fixture(scope="module")
def setup45():
    p = SailParameters.from_degrees(45)
    c = constants(p)
    return p, c, integrator("full_g"), xp.model_parameters(p, c)


def test_sigma_crossings_in_a_hundredth_of_a_year(setup45):
    p, c, integ, pars = setup45
    y0 = xp.full_initial_state(p, xp.phi0_of_index(0, p.alpha))
    tr = integ.run(y0, pars, 0.01 * xp.year_fast(c))
    assert tr.stop_reason == "done"
    assert len(tr.records) == 37
    xs, ys = tr.records[:, 3], tr.records[:, 4]
    # x at the located root: the theta bracket times the step's change of x (<= the orbit's
    # diameter 2 r) plus the rounding of the 7-term dense output (gamma_16 x terms <= 3 r)
    r = np.hypot(xs, ys).max()
    bound = THETA_TOL * 2 * r + gamma(16) * 3 * r
    agree(xs, 10 * bound, bound=bound, why="root bracket x step + dense-output rounding",
          label="x at Sigma records")  # fmt: skip
    assert np.all(ys < 0)
    assert np.all(np.diff(tr.records[:, 0]) > 0)


def test_matches_independent_reference_to_1e10_in_position(setup45):
    """Default tolerance vs scipy's DOP853 on the lambdified model at rtol 2.2e-14."""
    p, c, integ, pars = setup45
    m = model.full_g()
    f = sp.lambdify(m.states + m.params, list(m.rhs), "math")
    pv = [pars[n] for n in m.param_names]
    y0 = xp.full_initial_state(p, xp.phi0_of_index(0, p.alpha))
    T = 0.01 * xp.year_fast(c)
    ref = solve_ivp(lambda t, y: f(*y, *pv), (0, T), y0, method="DOP853", rtol=2.3e-14,
                    atol=1e-14)  # fmt: skip
    tr = integ.run(y0, pars, T)
    err = np.abs(tr.y_end[2:4] - ref.y[2:4, -1]).max()
    # bound: the run's own error (against itself at tol / 100) plus the rounding floors of that
    # run and of the reference (the reference's truncation error at 2.3e-14 is below its floor)
    tight = integ.run(y0, pars, T, rtol=1e-14, atol=1e-14)
    ref_floor = (len(ref.t) - 1) * gamma(4) * np.abs(ref.y[:7, -1]).max()
    bound = np.abs(tr.y_end[2:4] - tight.y_end[2:4]).max() + _floor(tight) + ref_floor
    agree(err, 10 * bound, bound=bound, why="run vs tol/100 run + rounding floors of both refs",
          label="position vs scipy DOP853 reference")  # fmt: skip
    # a loose run is measurably worse, so the comparison can fail
    loose = integ.run(y0, pars, T, rtol=1e-7, atol=1e-7)
    assert np.abs(loose.y_end[2:4] - ref.y[2:4, -1]).max() > 10 * err


def test_guard_stops_on_alpha(setup45):
    p, c, integ, pars = setup45
    y0 = xp.full_initial_state(p, 0.0, Phi0=1.2)  # energy above the G boundary at 45 deg
    tr = integ.run(y0, pars, 100.0)
    assert tr.stop_reason == "guard"
    # the theta bracket x the step (<= t_end) x |phi'| = |Phi|, plus the rounding of the 7-term
    # dense output (gamma_16, terms <= alpha + t |Phi|)
    Phi_end = abs(tr.state("Phi"))
    bound = THETA_TOL * tr.t_end * Phi_end + gamma(16) * (p.alpha + tr.t_end * Phi_end)
    agree(
        abs(abs(tr.state("phi")) - p.alpha),
        10 * bound,
        bound=bound,
        why="root bracket x step x |phi'| + dense-output rounding",
        label="|phi| at guard vs alpha",
    )
    assert tr.t_end < 100.0


def test_dense_output_matches_stopping_there(setup45):
    p, c, integ, pars = setup45
    y0 = xp.full_initial_state(p, 0.3)
    ts = np.array([1.0, 7.25, 19.5])
    tr = integ.run(y0, pars, 20.0, t_out=ts, rtol=1e-13, atol=1e-13)
    for t, row in zip(ts, tr.samples, strict=True):
        direct = integ.run(y0, pars, t, rtol=1e-13, atol=1e-13)
        # the two share their steps up to the last: the cut last step's local error and the
        # interpolant's, each within the control sqrt(n) (atol + rtol |y|) (RMS norm, n = 10)
        bound = 2 * math.sqrt(10) * 1e-13 * (1 + np.abs(direct.y_end[:7]).max())
        agree(
            row[:7] - direct.y_end[:7],
            10 * bound,
            bound=bound,
            why="2 local errors at the step control",
            label=f"dense output vs stop at t={t}",
        )


def test_quadratures_are_time_averages(setup45):
    """Without gravity gradient and at tiny amplitude, A_eff* -> 2 sin a (1 - eta + 2 eta sin^2 a)
    and the measured frequency -> sqrt 2 (the linearised pendulum)."""
    p, c, integ, _ = setup45
    pars = xp.model_parameters(p, c, gravity_gradient=False)
    tr = integ.run(xp.full_initial_state(p, 1e-4), pars, 500.0)
    a, phi0 = p.alpha, 1e-4
    # bound: the small-amplitude limit's next term, O(phi0^2) with a coefficient < 1 (the
    # pendulum's), plus the run's own error against itself at tol / 100
    tight = integ.run(xp.full_initial_state(p, phi0), pars, 500.0, rtol=1e-14, atol=1e-14)
    limits = (
        ("A_eff*", lambda x: -x.quad_average("a_u"),
         2 * math.sin(a) * (1 - p.eta + 2 * p.eta * math.sin(a) ** 2)),
        ("Phibar average", lambda x: x.quad_average("Phibar"), 2 * phi0**2 / (2 * math.sqrt(2))),
        ("omega_measured", lambda x: x.omega_measured, math.sqrt(2)),
    )  # fmt: skip
    for name, q, limit in limits:
        bound = phi0**2 + abs(q(tr) / q(tight) - 1) + tight.steps * gamma(4)
        agree(
            abs(q(tr) / limit - 1),
            10 * bound,
            bound=bound,
            why="next term O(phi0^2) + run vs tol/100 run",
            label=f"{name} vs linear limit",
        )


def test_crossings_per_year(setup45):
    """3724 crossings of Sigma in 365.25 days (the paper prints 3728; see docs/runtime.md)."""
    p, c, integ, pars = setup45
    y0 = xp.full_initial_state(p, xp.phi0_of_index(0, p.alpha))
    tr = integ.run(y0, pars, xp.year_fast(c))
    assert tr.stop_reason == "done"
    assert len(tr.records) == 3724


def test_integrator_source_cache_reuses_and_keys_on_inputs(tmp_path, monkeypatch):
    from dataclasses import replace

    from lieavg.runtime import source_cache
    from lieavg.symbolic.averaged_model import averaged_model

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    m = averaged_model(1)
    first = source_cache.cached_source(m)
    files = list((tmp_path / "lieavg" / "sources").glob("*.json"))
    assert len(files) == 1
    again = source_cache.cached_source(m)
    assert again == first
    # another right-hand side is another key, never the stale source
    other = replace(m, rhs=m.rhs[:4] + (2 * m.rhs[4],))
    assert source_cache.cached_source(other).sources != first.sources
    assert len(list((tmp_path / "lieavg" / "sources").glob("*.json"))) == 2
    # an emitter changed in place is another key too (its output may differ)
    from lieavg.symbolic import derived_cache

    changed = derived_cache.code_hash() + "-emit_taylor.py changed"
    monkeypatch.setattr(derived_cache, "code_hash", lambda: changed)
    built = []
    source_cache.cached_source(m, build=lambda mm: built.append(1) or first)
    assert built == [1]
    assert len(list((tmp_path / "lieavg" / "sources").glob("*.json"))) == 3
