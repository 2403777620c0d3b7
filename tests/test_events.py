"""An event is declared once, in the model object (`model.OdeModel.crossings`), and every
integrator records it: the DOP853 and Taylor C (one lane and a batch of lanes) and the
no-compiler fallback. The test adds to full_g the other half of Sigma's line, x = 0 with y > 0
(the crossing, recorded, that the issue asks for as an example), and nothing else."""

from dataclasses import replace

import numpy as np
import pytest
from bounds import U, agree, gamma

from lieavg.runtime import experiment as xp
from lieavg.runtime.fallback import FallbackIntegrator
from lieavg.runtime.integrate import Integrator, cached_source
from lieavg.runtime.taylor import TaylorIntegrator
from lieavg.symbolic import emit_taylor
from lieavg.symbolic.model import Bound, Crossing, full_g
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants

UPPER = Crossing("upper", "x", 0, "y", 1)


@pytest.fixture(scope="module")
def setup():
    base = full_g()
    m = replace(base, crossings=base.crossings + (UPPER,))
    p = SailParameters.from_degrees(45)
    c = constants(p)
    pars = xp.model_parameters(p, c)
    y0s = np.array([xp.full_initial_state(p, j) for j in (0.3, -0.5)])
    span = 0.0013 * xp.year_fast(c)  # 4.5 orbits: five records of Sigma from each start
    return base, m, pars, y0s, span


def _rows(tr):
    return tr.event_records["upper"][:, :8]  # t and the 7 states


def _floor(tr):
    """Rounding floor of a run: gamma_4 (y + h sum b_i k_i) per step, at the state's size."""
    return tr.steps * gamma(4) * np.abs(tr.y_end[:7]).max()


def test_added_crossing_is_recorded_by_every_integrator(setup):
    base, m, pars, y0s, span = setup
    ix, iy = m.state_names.index("x"), m.state_names.index("y")
    dop = Integrator(cached_source(m))
    tay = TaylorIntegrator(emit_taylor.taylor_source(m, lanes=1),
                           emit_taylor.taylor_source(m, lanes=2))  # fmt: skip
    fb = FallbackIntegrator(m)
    assert dop.crossings == tay.crossings == fb.crossings == ("sigma", "upper")
    d, d_t = dop.run(y0s[0], pars, span), dop.run(y0s[0], pars, span, rtol=1e-14, atol=1e-14)
    t1 = tay.run(y0s[0], pars, span)
    t_t = tay.run(y0s[0], pars, span, rtol=1e-14, atol=1e-14)
    f, f_t = fb.run(y0s[0], pars, span), fb.run(y0s[0], pars, span, rtol=2.3e-14, atol=1e-14)
    lanes = tay.run_batch(y0s, pars, span, specialize=False)
    for tr in (d, t1, f, *lanes):
        rows = tr.event_records["upper"]
        assert rows.shape[1] == tr.records.shape[1] == 1 + 7 + 2 * 3
        assert len(rows) >= 3 and np.all(rows[:, 1 + iy] > 0)
        # one crossing of the upper half between two of Sigma
        ts, tx = tr.records[:, 0], rows[:, 0]
        assert abs(len(ts) - len(tx)) <= 1
        assert np.all(np.diff(np.sort(np.concatenate([ts, tx]))) > 0)
        between = np.searchsorted(ts, tx)
        assert np.all(np.diff(between) == 1)
    assert len(_rows(d)) == len(_rows(t1)) == len(_rows(f)) == len(_rows(lanes[0]))
    # the lane kernel is the one-lane kernel with more lanes: the same method, the same
    # steps, other rounding (vectorized)
    assert lanes[0].steps == t1.steps
    b_lane = _floor(t1) + _floor(lanes[0])
    agree(
        np.abs(_rows(lanes[0]) - _rows(t1)),
        10 * b_lane,
        bound=b_lane,
        why="the rounding floor of two runs of one method",
        label="upper records lanes vs one",
    )
    # The integrators agree to the sum of their global errors: each measured against the same
    # integrator at tol / 100 (2.3e-14 for scipy), plus the rounding floor of the tight runs.
    why = "each integrator vs itself at tol/100 + rounding floor"
    for label, a, a_t, b, b_t in (("DOP853 vs Taylor", d, d_t, t1, t_t),
                                  ("fallback vs DOP853", f, f_t, d, d_t)):  # fmt: skip
        bound = (np.abs(_rows(a) - _rows(a_t)).max() + np.abs(_rows(b) - _rows(b_t)).max()
                 + _floor(a_t) + _floor(b_t))  # fmt: skip
        agree(np.abs(_rows(a) - _rows(b)), 10 * bound, bound=bound, why=why,
              label=f"upper records {label}")  # fmt: skip
    ivx = m.state_names.index("vx")
    for name, tr in (("DOP853", d), ("Taylor", t1), ("fallback", f), ("lanes", lanes[0])):
        # x = 0 at each record to the root finder's accuracy: a time within 8 u (1 + t) (scipy's
        # brentq, 4 eps in t; the C finders stop within rounding or 1e-15 of a step) times
        # |x'| = |vx|, plus the rounding of the polynomial's evaluation (gamma_16, terms <= r)
        r = _rows(tr)
        root = 8 * U * (1 + r[:, 0]) * np.abs(r[:, 1 + ivx]) + gamma(16) * np.abs(r[:, 1 + iy])
        agree(np.abs(r[:, 1 + ix]) / root, 1.0, bound=1.0, why="root finder + rounding",
              label=f"x = 0 at upper, {name}")  # fmt: skip


def test_added_crossing_changes_nothing_else(setup):
    base, m, pars, y0s, span = setup
    for make in (lambda mm: Integrator(cached_source(mm)),
                 lambda mm: TaylorIntegrator(emit_taylor.taylor_source(mm, lanes=1))):  # fmt: skip
        a, b = make(base).run(y0s[1], pars, span), make(m).run(y0s[1], pars, span)
        assert a.event_records == {} and len(b.event_records["upper"]) >= 3
        assert np.array_equal(a.records, b.records) and np.array_equal(a.y_end, b.y_end)
        assert (a.steps, a.phi_upcrossings) == (b.steps, b.phi_upcrossings)


def test_bad_crossings_are_refused():
    base = full_g()
    for bad in ((Crossing("sigma", "x"), Crossing("sigma", "y")),  # same name twice
                (Crossing("z_axis", "z"),),  # no such state
                (Crossing("up", "x", 2),),  # direction
                (Crossing("c", "x", 0, "y", 0),)):  # a condition without a sign  # fmt: skip
        with pytest.raises(ValueError, match="crossing"):
            replace(base, crossings=bad).crossing_table()


def test_guard_and_period_are_declarations(setup):
    """The guard and the counted period are the model's too: full_g with the guard moved to
    |Phi| < alpha and no period stops where |Phi| reaches alpha and counts no upcrossing, in
    every integrator."""
    base, _, pars, _, _ = setup
    m = replace(base, guard=Bound("Phi", "alpha"), period="")
    p = SailParameters.from_degrees(45)
    # |phi| stays below alpha = 0.785; the libration's |Phi| (~ sqrt 2 |phi|) reaches it
    y0 = xp.full_initial_state(p, 0.7)
    ends, self_errors = [], []
    tay = TaylorIntegrator(emit_taylor.taylor_source(m, lanes=1))
    iP = m.state_names.index("Phi")
    for integ, tight in ((Integrator(cached_source(m)), 1e-14), (tay, 1e-14),
                         (FallbackIntegrator(m), 2.3e-14)):  # fmt: skip
        tr = integ.run(y0, pars, 50.0)
        assert tr.stop_reason == "guard" and tr.phi_upcrossings == 0
        # on the guard to its root finder's accuracy: a time within 8 u (1 + t) times |Phi'|
        # there, plus the dense output's rounding
        rate = abs(tay.rhs(tr.y_end, pars)[iP])
        bound = 8 * U * (1 + tr.t_end) * rate + gamma(16) * p.alpha
        agree(abs(abs(tr.y_end[iP]) - p.alpha), bound, bound=bound,
              why="root finder + rounding", label="|Phi| = alpha at the guard")  # fmt: skip
        assert abs(tr.y_end[m.state_names.index("phi")]) < p.alpha
        ends.append(tr.t_end)
        # each integrator's own error in the guard time: against itself at tol / 100
        self_errors.append(abs(tr.t_end - integ.run(y0, pars, 50.0, rtol=tight, atol=tight).t_end))
    # the same event in each: to the sum of the two largest self errors, plus the root finders'
    # time accuracy 8 u (1 + t) each
    errs = sorted(self_errors)
    bound = errs[-1] + errs[-2] + 16 * U * (1 + max(ends))
    agree(np.ptp(ends), 10 * bound, bound=bound, why="each integrator vs itself at tol/100",
          label="guard time across integrators")  # fmt: skip


def test_fingerprint_covers_every_declaration(setup):
    """The generated-code caches key on the model's fingerprint: equal models share it, and a
    change in any declaration (a crossing, the guard, the period, a quadrature) is a new key."""
    base, m, *_ = setup
    assert replace(base).fingerprint() == base.fingerprint()
    changed = [m, replace(base, guard=Bound("Phi", "alpha")), replace(base, period=""),
               replace(base, quadratures=dict(list(base.quadratures.items())[:-1])),
               replace(base, mean_action_order=2)]  # fmt: skip
    prints = {base.fingerprint(), *(c.fingerprint() for c in changed)}
    assert len(prints) == 1 + len(changed)
