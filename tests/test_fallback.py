"""Without a C compiler the runtime integrates with the CasADi backend (clear message, same
events and results)."""

import numpy as np
import pytest

from lieavg.runtime import ccompile, integrate
from lieavg.runtime import experiment as xp
from lieavg.runtime.fallback import FallbackIntegrator
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants


def _no_compiler(cc=None):
    raise ccompile.CompilerError("no C compiler found (tried $CC, cc, gcc, clang)")


def test_full_model_falls_back_to_casadi_and_agrees(monkeypatch, capsys, tmp_path):
    p = SailParameters.from_degrees(45)
    c = constants(p)
    pars = xp.model_parameters(p, c)
    y0 = xp.full_initial_state(p, 0.3)
    span = 0.001 * xp.year_fast(c)
    compiled = integrate.integrator("full_g").run(y0, pars, span)
    monkeypatch.setattr(ccompile, "find_compiler", _no_compiler)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))  # an empty cache
    fallback = integrate.integrator.__wrapped__("full_g")
    assert isinstance(fallback, FallbackIntegrator)
    assert "no C compiler" in capsys.readouterr().err
    tr = fallback.run(y0, pars, span)
    assert tr.stop_reason == "done"
    assert len(tr.records) == len(compiled.records) >= 3
    assert np.abs(tr.y_end[:7] - compiled.y_end[:7]).max() < 1e-9
    assert np.abs(tr.records[:, :8] - compiled.records[:, :8]).max() < 1e-8
    assert tr.quad_average("a_u") == pytest.approx(compiled.quad_average("a_u"), rel=1e-10)
    assert tr.omega_measured == pytest.approx(compiled.omega_measured, rel=1e-9)


def test_fallback_guard_stop(monkeypatch, tmp_path):
    p = SailParameters.from_degrees(45)
    c = constants(p)
    monkeypatch.setattr(ccompile, "find_compiler", _no_compiler)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    fb = integrate.integrator.__wrapped__("full_g")
    tr = fb.run(xp.full_initial_state(p, 0.0, Phi0=1.2), xp.model_parameters(p, c), 100.0)
    assert tr.stop_reason == "guard"
    assert abs(tr.y_end[0]) == pytest.approx(p.alpha, abs=1e-9)


def test_auto_integrator_without_compiler_is_the_casadi_fallback(monkeypatch):
    from lieavg.runtime.simulate import resolve_integrator

    assert resolve_integrator("auto", "full_g", batch=True) == "taylor"
    monkeypatch.setattr(ccompile, "find_compiler", _no_compiler)
    assert resolve_integrator("auto", "full_g", batch=True) == "dop853"
    assert resolve_integrator("auto", "averaged", batch=False) == "dop853"
