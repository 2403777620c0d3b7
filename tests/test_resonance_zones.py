"""Whether an `auto` run's path reaches a commensurability (`symbolic.resonance_zones`): into a
zone, across one between two looks, or not at all, and the refusal a sail run gets for it.

The paths are the paper's orbit at alpha = 45 deg (a = 0.45, e = 0.25) with the mean action of
run j = 274 (11.28 attitude cycles per orbit, outside every zone), shrunk by a factor s: the
mean motion grows as s^-1.5 and the cycles per orbit fall through the 11:1 commensurability
that run j = 342 sits at (docs/results.md)."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from lieavg.runtime.case import paper
from lieavg.runtime.ensemble import Task
from lieavg.runtime.errors import UsageError
from lieavg.runtime.experiment import full_initial_state, model_parameters, phi0_of_index
from lieavg.runtime.studies import refuse_a_resonance_reached
from lieavg.symbolic.averaged_model import full_to_averaged
from lieavg.symbolic.resonance_zones import (
    cycles_ratio,
    mean_rates,
    resonance_reached,
    same_commensurability,
    zone,
)
from lieavg.symbolic.scaling import constants

ORDER = 8


@functools.cache
def _start() -> tuple[list[float], list[float], float]:
    """(parameters in FULL_G_PARAMS order, run j = 274's mean orbit, its mean action): when
    first asked, not at collection (each test worker collects every module)."""
    case = paper()
    pars = model_parameters(case.sail, constants(case.sail))
    p_g = [pars[n] for n in ("alpha", "eta", "eps", "c2", "c3", "c4", "nsun")]
    phi0 = phi0_of_index(274, case.sail.alpha)
    orbit, p_avg, _ = full_to_averaged(full_initial_state(case.sail, phi0, case=case), p_g,
                                       ORDER, gg=True, eps_order=0)  # fmt: skip
    return p_g, list(orbit), float(p_avg[-1])


def shrunk(s: float) -> list[float]:
    """The mean orbit with a scaled by s at the same e and phase (r s, v / sqrt(s))."""
    x, y, vx, vy, lam = _start()[1]
    return [x * s, y * s, vx / math.sqrt(s), vy / math.sqrt(s), lam]


def test_the_starting_orbit_lies_outside_every_zone_and_the_shrunk_one_across_11() -> None:
    p_g, _, j274 = _start()
    r0, r1 = (mean_rates(shrunk(s), j274, p_g, ORDER, 0) for s in (1.0, 0.97))
    assert 11.2 < cycles_ratio(r0, 1) < 11.4 and 10.6 < cycles_ratio(r1, 1) < 10.9
    for rates in (r0, r1):
        for k in (1, 2):
            z = zone(rates, j274, k, round(cycles_ratio(rates, k)), p_g, ORDER, 0)
            assert abs(z["detuning"]) > 2 * z["half_width"]


def test_a_path_into_the_zone_is_found_where_it_enters() -> None:
    p_g, _, j274 = _start()
    scales = np.linspace(1.0, 0.98, 13)
    times = list(range(len(scales)))
    orbits = [shrunk(s) for s in scales]
    found = resonance_reached(times, orbits, [j274] * len(times), p_g, ORDER, 0, None)
    assert found is not None and found[1] == (1, 11)
    t = found[0]
    assert 0 < t < times[-1]  # the path goes on past the entry: it is found where it enters
    inside = []
    for s in scales[: int(t) + 1]:
        rates = mean_rates(shrunk(s), j274, p_g, ORDER, 0)
        z = zone(rates, j274, 1, 11, p_g, ORDER, 0)
        inside.append(abs(z["detuning"]) < z["half_width"] or cycles_ratio(rates, 1) < 11)
    assert inside[-1] and not any(inside[:-1])
    # the 1:11 form holds on the same path: it keeps the term (and its 2:22 harmonic)
    assert resonance_reached(times, orbits, [j274] * len(times), p_g, ORDER, 0, (1, 11)) is None


def test_a_commensurability_crossed_between_two_looks_is_found() -> None:
    p_g, _, j274 = _start()
    orbits = [shrunk(1.0), shrunk(0.97)]  # neither in a zone (the test above)
    assert resonance_reached([0.0, 5.0], orbits, [j274] * 2, p_g, ORDER, 0, None) == (5.0, (1, 11))
    for orbit in orbits:
        assert resonance_reached([0.0], [orbit], [j274], p_g, ORDER, 0, None) is None


def test_a_path_that_stays_off_resonance_is_not_flagged() -> None:
    p_g, _, j274 = _start()
    orbits = [shrunk(s) for s in np.linspace(1.0, 0.995, 6)]  # 11.28 -> 11.20 cycles
    assert resonance_reached(range(6), orbits, [j274] * 6, p_g, ORDER, 0, None) is None


def test_same_commensurability() -> None:
    assert same_commensurability((1, 11), (2, 22)) and same_commensurability(None, None)
    assert not same_commensurability((1, 11), (2, 23)) and not same_commensurability((1, 11), None)


def _auto_run(scales) -> tuple[Task, dict, np.ndarray]:
    """A non-resonant averaged gg run's summary and records, as `simulate` writes them, along
    the shrinking orbit (times in the model's unit)."""
    p_g, _, j274 = _start()
    case = paper()
    task = Task(model="averaged", phi0=phi0_of_index(274, case.sail.alpha), case=case,
                order=ORDER, averaged_gg=True)  # fmt: skip
    columns = ["t", "x", "y", "vx", "vy", "lam"]
    records = np.array([[float(i), *shrunk(s)] for i, s in enumerate(scales)])
    summary = {"record_columns": columns, "t_end": float(len(scales)), "J": j274,
               "final_state": dict(zip(columns[1:], shrunk(scales[-1]), strict=True)),
               "time_unit_s": 3.15576e7}  # fmt: skip
    return task, summary, records


def test_an_auto_run_that_reaches_a_resonance_is_refused_with_the_form_to_use() -> None:
    task, summary, records = _auto_run(np.linspace(1.0, 0.98, 40))
    with pytest.raises(UsageError, match=r"nonresonant form .* 1:11 .* --resonance 1:11"):
        refuse_a_resonance_reached(task, summary, records)
    task, summary, records = _auto_run(np.linspace(1.0, 0.995, 40))
    refuse_a_resonance_reached(task, summary, records)  # stays outside: no refusal
    # a path whose orbit is no longer bound cannot be checked: refused, saying so
    task, summary, records = _auto_run(np.linspace(1.0, 0.995, 40))
    records[-1, 4] *= 10  # vy at the last look: an escape speed
    with pytest.raises(UsageError, match="could not be checked .* not bound"):
        refuse_a_resonance_reached(task, summary, records)


AUTO = ["simulate", "--model", "averaged", "--order", "2", "--gg", "--resonance", "auto",
        "--j", "0", "--years", "0.001", "--json"]  # fmt: skip


def test_simulate_auto_runs_the_form_it_chose_and_refuses_before_writing(capsys, tmp_path,
                                                                          monkeypatch):  # fmt: skip
    """End to end: an `auto` run off resonance runs and says so; one whose path reached a
    resonance (here made to by a stand-in for the path check) exits 2 and writes nothing."""
    import json

    from lieavg.runtime.cli import main
    from lieavg.symbolic import resonance_zones

    assert main(AUTO) == 0
    assert json.loads(capsys.readouterr().out)["normal_form"] == "nonresonant"
    monkeypatch.setattr(resonance_zones, "resonance_reached", lambda *a: (0.5, (1, 11)))
    out = tmp_path / "run"
    assert main([*AUTO, "--out", str(out)]) == 2
    assert "--resonance 1:11" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


def test_compare_auto_checks_every_run_before_it_writes(monkeypatch, tmp_path, capsys):
    """compare --resonance auto looks at each run's path (both runs start off resonance); a
    stand-in for a path that reached 1:11 stops the study with the form to use, before its
    compare.json is written."""
    from lieavg.runtime.cli import main
    from lieavg.symbolic import resonance_zones

    looked = []

    def reached(times, orbits, actions, p_g, order, eps_order, kept):
        looked.append(kept)
        return (times[-1], (1, 11))

    monkeypatch.setattr(resonance_zones, "resonance_reached", reached)
    out = tmp_path / "study"
    assert main(["compare", "--orders", "1", "--ics", "2", "--years", "0.003", "--gg",
                 "--resonance", "auto", "--integrator", "dop853", "--out", str(out),
                 "--quiet"]) == 2  # fmt: skip
    assert "run the study with --resonance 1:11" in capsys.readouterr().err
    assert looked == [None]  # the first run's path, in the form auto chose for it
    assert not (out / "compare.json").exists()
