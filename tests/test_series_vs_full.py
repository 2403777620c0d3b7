"""The full integration against the analytic series (gravity gradient off): the measured
attitude frequency and area factor A_eff* equal omega^(N)(J) and A_eff^(N)(J) at the run's J."""

import math

import pytest
from bounds import agree, gamma

from lieavg.runtime.ensemble import Task
from lieavg.runtime.experiment import phi0_of_index
from lieavg.runtime.simulate import simulate
from lieavg.symbolic import averaged
from lieavg.symbolic.parameters import SailParameters


def _run(j, order, integrator="auto", tol=1e-12):
    phi0 = phi0_of_index(j, math.radians(45))
    summary, _ = simulate(Task(model="full_g", phi0=phi0, years=0.01,
                               order=order, gravity_gradient=False, tol=tol,
                               integrator=integrator))  # fmt: skip
    return summary


def _series_tail(phi0, order):
    """Relative truncation error of the order-N series (A_eff, omega): the next term
    t = |S_{N+1} / S_N - 1| summed as a geometric tail at twice the observed ratio
    r = t / |S_N / S_{N-1} - 1| (the ratios grow slowly with the order)."""
    p = SailParameters.from_degrees(45)
    alpha, eta = p.alpha, p.eta
    vals = []
    for n in (order - 1, order, order + 1):
        A, _, om = averaged.area_factors_numeric(averaged.mean_action(phi0, 0.0, n), alpha, eta, n)
        vals.append((A, om))
    tails = []
    for k in (0, 1):
        t_prev = abs(vals[1][k] / vals[0][k] - 1)
        t_next = abs(vals[2][k] / vals[1][k] - 1)
        r = 2 * t_next / t_prev if t_prev > 0 else 0.0
        tails.append(t_next / (1 - r) if r < 1 else math.inf)
    return tails


@pytest.mark.parametrize("integrator", ["dop853", "taylor"])
@pytest.mark.parametrize("j", [0, 100, 300])
def test_order8_series_matches_full_run(j, integrator):
    s = _run(j, 8, integrator)
    tight = _run(j, 8, integrator, tol=1e-14)  # the run's own error: against tol / 100
    assert s["integrator"] == integrator
    assert s["stop_reason"] == "done"
    tail_A, tail_om = _series_tail(s["phi0"], 8)
    floor = tight["steps"] * gamma(4)  # rounding floor of the tight run (relative)
    # over whole attitude periods the time average has no windowing error
    for key, series, tail in (("A_eff_star_periods", "A_eff_series", tail_A),
                              ("omega_measured", "omega_series", tail_om)):  # fmt: skip
        e_int = abs(s[key] / tight[key] - 1) + floor
        bound = tail + e_int
        agree(
            abs(s[key] / s[series] - 1), 10 * bound, bound=bound,
            why="series tail (next term, geometric) + run vs tol/100 run + rounding floor",
            label=f"{key} vs order-8 series, j={j}",
        )  # fmt: skip
    # the plain time average over the span carries the windowing error (~ swing / periods: a
    # physical estimate; the strict envelope, 2 partial periods x |a_u| <= 2 over the span, is
    # 9e-3 and would not test anything)
    agree(
        abs(s["A_eff_star"] / s["A_eff_series"] - 1), 1e-3, bound=None,
        why="windowing ~ swing / periods (estimate)", label=f"A_eff_star windowed, j={j}",
    )  # fmt: skip


def test_order1_is_measurably_worse_at_large_amplitude():
    s1, s8 = _run(300, 1), _run(300, 8)
    e1 = abs(s1["A_eff_star_periods"] - s1["A_eff_series"])
    e8 = abs(s8["A_eff_star_periods"] - s8["A_eff_series"])
    assert e1 > 100 * e8
