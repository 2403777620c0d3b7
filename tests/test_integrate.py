"""The generated DOP853 integrator: accuracy against an independent reference, events,
dense output and quadratures."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from lieavg.runtime import experiment as xp
from lieavg.runtime.integrate import integrator
from lieavg.symbolic import model
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants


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
    assert np.all(np.abs(xs) < 1e-12) and np.all(ys < 0)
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
    assert err <= 1e-10, err
    # a loose run is measurably worse, so the comparison can fail
    loose = integ.run(y0, pars, T, rtol=1e-7, atol=1e-7)
    assert np.abs(loose.y_end[2:4] - ref.y[2:4, -1]).max() > 10 * err


def test_guard_stops_on_alpha(setup45):
    p, c, integ, pars = setup45
    y0 = xp.full_initial_state(p, 0.0, Phi0=1.2)  # energy above the G boundary at 45 deg
    tr = integ.run(y0, pars, 100.0)
    assert tr.stop_reason == "guard"
    assert abs(tr.state("phi")) == pytest.approx(p.alpha, abs=1e-12)
    assert tr.t_end < 100.0


def test_dense_output_matches_stopping_there(setup45):
    p, c, integ, pars = setup45
    y0 = xp.full_initial_state(p, 0.3)
    ts = np.array([1.0, 7.25, 19.5])
    tr = integ.run(y0, pars, 20.0, t_out=ts, rtol=1e-13, atol=1e-13)
    for t, row in zip(ts, tr.samples, strict=True):
        direct = integ.run(y0, pars, t, rtol=1e-13, atol=1e-13)
        assert np.abs(row[:7] - direct.y_end[:7]).max() < 1e-10


def test_quadratures_are_time_averages(setup45):
    """Without gravity gradient and at tiny amplitude, A_eff* -> 2 sin a (1 - eta + 2 eta sin^2 a)
    and the measured frequency -> sqrt 2 (the linearised pendulum)."""
    p, c, integ, _ = setup45
    pars = xp.model_parameters(p, c, gravity_gradient=False)
    tr = integ.run(xp.full_initial_state(p, 1e-4), pars, 500.0)
    a = p.alpha
    assert -tr.quad_average("a_u") == pytest.approx(
        2 * math.sin(a) * (1 - p.eta + 2 * p.eta * math.sin(a) ** 2), rel=1e-7
    )
    assert tr.quad_average("Phibar") == pytest.approx(2 * 1e-8 / (2 * math.sqrt(2)), rel=1e-6)
    assert tr.omega_measured == pytest.approx(math.sqrt(2), rel=1e-7)


def test_crossings_per_year(setup45):
    """3724 crossings of Sigma in 365.25 days (the paper prints 3728; see docs/runtime.md)."""
    p, c, integ, pars = setup45
    y0 = xp.full_initial_state(p, xp.phi0_of_index(0, p.alpha))
    tr = integ.run(y0, pars, xp.year_fast(c))
    assert tr.stop_reason == "done"
    assert len(tr.records) == 3724


def test_integrator_source_cache_reuses_and_keys_on_inputs(tmp_path, monkeypatch):
    from dataclasses import replace

    from lieavg.runtime import integrate
    from lieavg.symbolic.averaged_model import averaged_model

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    m = averaged_model(1)
    first = integrate.cached_source(m)
    files = list((tmp_path / "lieavg" / "sources").glob("*.json"))
    assert len(files) == 1
    again = integrate.cached_source(m)
    assert again == first
    # another right-hand side is another key, never the stale source
    other = replace(m, rhs=m.rhs[:4] + (2 * m.rhs[4],))
    assert integrate.cached_source(other).sources != first.sources
    assert len(list((tmp_path / "lieavg" / "sources").glob("*.json"))) == 2
    # an emitter changed in place is another key too (its output may differ)
    code = dict(integrate._generator_code())
    code["emit_taylor.py"] += "\n# changed\n"
    monkeypatch.setattr(integrate, "_generator_code", lambda: code)
    built = []
    integrate.cached_source(m, build=lambda mm: built.append(1) or first)
    assert built == [1]
    assert len(list((tmp_path / "lieavg" / "sources").glob("*.json"))) == 3
