"""Without a C compiler the runtime integrates with the CasADi backend (clear message, same
events and results)."""

import numpy as np
from bounds import U, agree, gamma

from lieavg.runtime import ccompile, integrate
from lieavg.runtime import experiment as xp
from lieavg.runtime.fallback import FallbackIntegrator
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants


def _no_compiler(cc=None):
    raise ccompile.CompilerError("no C compiler found (tried $CC, cc, gcc, clang)")


def _floor(tr):
    """Rounding floor of a run: gamma_4 (y + h sum b_i k_i) per step, at the state's size."""
    return tr.steps * gamma(4) * np.abs(tr.y_end[:7]).max()


def _rel(a, b):
    return abs(a / b - 1)


def test_full_model_falls_back_to_casadi_and_agrees(monkeypatch, capsys,
                                                    cache_without_libraries):  # fmt: skip
    p = SailParameters.from_degrees(45)
    c = constants(p)
    pars = xp.model_parameters(p, c)
    y0 = xp.full_initial_state(p, 0.3)
    span = 0.001 * xp.year_fast(c)
    compiled = integrate.integrator("full_g").run(y0, pars, span)
    monkeypatch.setattr(ccompile, "find_compiler", _no_compiler)
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache_without_libraries))  # no compiled library
    fallback = integrate.integrator.__wrapped__("full_g")
    assert isinstance(fallback, FallbackIntegrator)
    assert "no C compiler" in capsys.readouterr().err
    tr = fallback.run(y0, pars, span)
    assert tr.stop_reason == "done"
    assert len(tr.records) == len(compiled.records) >= 3
    # Both are DOP853 at rtol = atol = 1e-12 with different step controllers. The bound on their
    # difference is the sum of each backend's own global error, measured against the same
    # backend at tol / 100 (2.3e-14: scipy's least), plus the rounding floor of those tight
    # runs. A wrong right-hand side in either backend moves it and its tight run together, so
    # the check can fail (the a priori tol x steps ~ 3e-9 would not test anything).
    c_t = integrate.integrator("full_g").run(y0, pars, span, rtol=1e-14, atol=1e-14)
    fb_t = fallback.run(y0, pars, span, rtol=2.3e-14, atol=1e-14)
    why = "each backend vs itself at tol/100 + rounding floor"
    floors = _floor(c_t) + _floor(fb_t)
    b_end = (np.abs(compiled.y_end[:7] - c_t.y_end[:7]).max()
             + np.abs(tr.y_end[:7] - fb_t.y_end[:7]).max() + floors)  # fmt: skip
    agree(np.abs(tr.y_end[:7] - compiled.y_end[:7]), 10 * b_end, bound=b_end, why=why,
          label="y_end CasADi vs C")  # fmt: skip
    b_rec = (np.abs(compiled.records[:, :8] - c_t.records[:, :8]).max()
             + np.abs(tr.records[:, :8] - fb_t.records[:, :8]).max() + floors)  # fmt: skip
    agree(np.abs(tr.records[:, :8] - compiled.records[:, :8]), 10 * b_rec, bound=b_rec, why=why,
          label="Sigma records CasADi vs C")  # fmt: skip
    rel_floor = (c_t.steps + fb_t.steps) * gamma(4)
    for name, q in (("a_u average", lambda x: x.quad_average("a_u")),
                    ("omega_measured", lambda x: x.omega_measured)):  # fmt: skip
        b = _rel(q(compiled), q(c_t)) + _rel(q(tr), q(fb_t)) + rel_floor
        agree(_rel(q(tr), q(compiled)), 10 * b, bound=b, why=why, label=f"{name} CasADi vs C")


def test_fallback_guard_stop(monkeypatch, cache_without_libraries):
    p = SailParameters.from_degrees(45)
    c = constants(p)
    monkeypatch.setattr(ccompile, "find_compiler", _no_compiler)
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache_without_libraries))
    fb = integrate.integrator.__wrapped__("full_g")
    tr = fb.run(xp.full_initial_state(p, 0.0, Phi0=1.2), xp.model_parameters(p, c), 100.0)
    assert tr.stop_reason == "guard"
    # scipy locates the event with brentq (xtol = 4 eps, rtol = 4 eps in t): |phi - alpha| <=
    # that times |phi'| = |Phi|, plus the rounding of the 7-term dense output (gamma_16, terms
    # <= alpha + t |Phi|)
    t, Phi_end = tr.t_end, abs(tr.y_end[1])
    bound = 8 * U * (1 + t) * Phi_end + gamma(16) * (p.alpha + t * Phi_end)
    agree(
        abs(abs(tr.y_end[0]) - p.alpha),
        10 * bound,
        bound=bound,
        why="brentq t-tolerance x |phi'| + dense-output rounding",
        label="|phi| at guard vs alpha",
    )


def test_auto_integrator_without_compiler_is_the_casadi_fallback(monkeypatch):
    from lieavg.runtime.simulate import resolve_integrator

    assert resolve_integrator("auto", "full_g", batch=True) == "taylor"
    monkeypatch.setattr(ccompile, "find_compiler", _no_compiler)
    assert resolve_integrator("auto", "full_g", batch=True) == "dop853"
    assert resolve_integrator("auto", "averaged", batch=False) == "dop853"
