"""The full integration against the analytic series (gravity gradient off): the measured
attitude frequency and area factor A_eff* equal omega^(N)(J) and A_eff^(N)(J) at the run's J."""

import pytest

from lieavg.runtime.ensemble import Task
from lieavg.runtime.experiment import phi0_of_index
from lieavg.runtime.simulate import simulate


def _run(j, order, integrator="auto"):
    import math

    phi0 = phi0_of_index(j, math.radians(45))
    summary, _ = simulate(Task(model="full_g", alpha_deg=45.0, phi0=phi0, years=0.01,
                               order=order, gravity_gradient=False,
                               integrator=integrator))  # fmt: skip
    return summary


@pytest.mark.parametrize("integrator", ["dop853", "taylor"])
@pytest.mark.parametrize(("j", "tol"), [(0, 1e-10), (100, 1e-10), (300, 1e-8)])
def test_order8_series_matches_full_run(j, tol, integrator):
    s = _run(j, 8, integrator)
    assert s["integrator"] == integrator
    assert s["stop_reason"] == "done"
    # over whole attitude periods the time average has no windowing error
    assert s["A_eff_star_periods"] == pytest.approx(s["A_eff_series"], rel=tol)
    assert s["omega_measured"] == pytest.approx(s["omega_series"], rel=tol)
    # the plain time average over the span carries the windowing error (~1 / periods)
    assert abs(s["A_eff_star"] / s["A_eff_series"] - 1) < 1e-3


def test_order1_is_measurably_worse_at_large_amplitude():
    s1, s8 = _run(300, 1), _run(300, 8)
    e1 = abs(s1["A_eff_star_periods"] - s1["A_eff_series"])
    e8 = abs(s8["A_eff_star_periods"] - s8["A_eff_series"])
    assert e1 > 100 * e8
