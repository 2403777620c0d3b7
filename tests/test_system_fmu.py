"""The FMU of a user's `lieavg.System`: its variables, events and runs through FMPy.

A pendulum driving a slow state, with two declared crossings (one counted only where q > 0)
and a guard: FMPy validates both FMI versions; Co-Simulation and Model Exchange end where
`System.simulate` ends, each within its method's error; every crossing is counted; the guard
ends the run; the observable H is an output.
"""

from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest
import sympy as sp
from bounds import U, agree
from fmu_checks import DIRECTIONAL_RTOL, directional_errors

import lieavg
from lieavg.symbolic.model import Bound, Crossing
from lieavg.symbolic.system import SystemDefinitionError

pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.build import build_platform_binary  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

q, p, E = sp.symbols("q p E", real=True)
w2, eps, qmax = sp.symbols("w2 eps qmax", positive=True)
START = {"q": 0.6, "p": 0.0, "E": 0.0}
T_END = 40.0  # about 6 periods at w2 = 1
STATES = ("q", "p", "E")


def driven_pendulum(qmax_value: float = 2.0):
    """H = p^2 / 2 + w2 (1 - cos q), E' = eps q^2: crossings of q = 0 upward ("up") and of
    p = 0 downward where q > 0 ("top", the turning point on the right); the guard |q| < qmax."""
    H = p**2 / 2 + w2 * (1 - sp.cos(q))
    return lieavg.System(
        fast=(q, p), hamiltonian=H, slow=(E,), slow_rhs=(eps * q**2,),
        parameters={w2: 1.0, eps: 1e-2, qmax: qmax_value},
        crossings=(Crossing("up", "q", 1), Crossing("top", "p", -1, "q", 1)),
        guard=Bound("q", "qmax"), name="driven_pendulum",
    )  # fmt: skip


pytestmark = pytest.mark.usefixtures("cmake_on_path")


def _built(tmp_path, S, fmi: int, start=START):
    path = tmp_path / f"{S.name}_{fmi}.fmu"
    S.export(format="fmu", out=path, initial=start, t_end=T_END, fmi=fmi)
    folder = tmp_path / f"{S.name}_{fmi}"
    zipfile.ZipFile(path).extractall(folder)
    build_platform_binary(folder)
    return path, folder


@pytest.mark.parametrize("fmi", [3, 2])
def test_the_system_fmu_validates_and_names_the_systems_variables(tmp_path, fmi):
    S = driven_pendulum()
    path = tmp_path / "s.fmu"
    files = S.export(format="fmu", out=path, initial=START, t_end=T_END, fmi=fmi)
    assert "modelDescription.xml" in files
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    names = {v.name: v for v in md.modelVariables}
    for n in ("w2", "eps", "qmax"):
        assert names[n].causality == "parameter" and names[n].variability == "tunable"
    assert float(names["qmax"].start) == 2.0
    for n in STATES:
        assert float(names[n].start) == START[n]
    assert names["H"].causality == "output"
    for n in ("n_up", "n_top"):
        assert names[n].type == ("Int32" if fmi == 3 else "Integer")
        assert names[n].causality == "output"
    assert "gravity_gradient" not in names and "alpha" not in names
    if fmi == 2:
        assert md.numberOfEventIndicators == 4  # up, top, and the guard's two sides


def _bound(S, tol_fmu: float, ref) -> float:
    """lieavg's error at its tolerance plus the FMU method's (DOP853 at the FMU's tolerance),
    each against a run at 1e-14, plus the rounding of the restarted steps."""
    best = S.simulate(initial=START, t_end=T_END, tol=1e-14)
    same = S.simulate(initial=START, t_end=T_END, tol=tol_fmu)
    want, b, s = (np.array([r.final_state[n] for n in STATES]) for r in (ref, best, same))
    return float(np.max(np.abs(want - b)) + np.max(np.abs(s - b))) + 10 * ref.steps * U


@pytest.mark.parametrize("fmi", [3, pytest.param(2, marks=pytest.mark.slow)])
def test_co_simulation_and_model_exchange_end_where_simulate_ends(tmp_path, fmi):
    S = driven_pendulum()
    _, folder = _built(tmp_path, S, fmi)
    ref = S.simulate(initial=START, t_end=T_END, tol=1e-12)
    bound = _bound(S, 1e-12, ref)
    want = np.array([ref.final_state[n] for n in STATES])
    out = [*STATES, "H", "n_up", "n_top"]
    cs = simulate_fmu(str(folder), fmi_type="CoSimulation", stop_time=T_END,
                      output_interval=T_END / 200, output=out)  # fmt: skip
    got = np.array([cs[n][-1] for n in STATES])
    agree(np.abs(got - want), 100 * bound, bound=bound, label=f"system fmu cs {fmi}",
          why="lieavg's and the FMU method's errors, each against a run at tol 1e-14")  # fmt: skip
    assert cs["n_up"][-1] == len(ref.records["up"]) > 3
    assert cs["n_top"][-1] == len(ref.records["top"]) > 3
    # H is the system's Hamiltonian at the output state, conserved along the fast motion
    H0 = 1.0 * (1 - math.cos(START["q"]))
    assert np.all(np.abs(cs["H"] - H0) < 1e-9)
    me = simulate_fmu(str(folder), fmi_type="ModelExchange", stop_time=T_END,
                      output_interval=T_END / 2000, output=out, solver="CVode",
                      relative_tolerance=1e-10)  # fmt: skip
    fine = simulate_fmu(str(folder), fmi_type="ModelExchange", stop_time=T_END,
                        output_interval=T_END / 2000, output=list(STATES), solver="CVode",
                        relative_tolerance=1e-12)  # fmt: skip
    got = np.array([me[n][-1] for n in STATES])
    best = np.array([fine[n][-1] for n in STATES])
    cvode = float(np.max(np.abs(got - best)) + np.max(np.abs(best - want)))
    agree(np.abs(got - want), 1e-6, bound=cvode, label=f"system fmu me {fmi}",
          why="CVode's global error at rtol 1e-10, estimated against its run at 1e-12")  # fmt: skip
    assert me["n_up"][-1] == len(ref.records["up"])
    assert me["n_top"][-1] == len(ref.records["top"])


def test_the_guard_ends_an_fmu_run_where_simulate_stops(tmp_path):
    S = driven_pendulum(qmax_value=0.5)
    # from the bottom, with the energy of a swing to 0.6 > 0.5
    start = {"q": 0.0, "p": math.sqrt(2 * (1 - math.cos(0.6))), "E": 0.0}
    ref = S.simulate(initial=start, t_end=T_END, tol=1e-12)
    assert ref.stop_reason == "guard" and 0.5 < ref.t_end < 1.5  # about 1.0
    _, folder = _built(tmp_path, S, 3, start=start)
    for kind in ("CoSimulation", "ModelExchange"):
        res = simulate_fmu(str(folder), fmi_type=kind, stop_time=T_END,
                           output_interval=T_END / 4000, output=["q"],
                           relative_tolerance=1e-10)  # fmt: skip
        assert abs(res["time"][-1] - ref.t_end) <= T_END / 4000 + 1e-6, kind
        assert abs(res["q"][-1]) <= 0.5 + 1e-6


def test_the_averaged_system_fmu_starts_from_the_mean_state(tmp_path):
    S = driven_pendulum()
    path = tmp_path / "avg.fmu"
    S.export(format="fmu", out=path, model="averaged", order=6, initial=START, t_end=T_END)
    assert validate_fmu(str(path)) == []
    names = {v.name: v for v in read_model_description(str(path)).modelVariables}
    J, psi = S.averaged(6).to_mean(START["q"], START["p"], E=0.0)
    assert float(names["J"].start) == J and float(names["psi"].start) == psi
    folder = tmp_path / "avg"
    zipfile.ZipFile(path).extractall(folder)
    build_platform_binary(folder)
    ref = S.simulate("averaged", order=6, initial=START, t_end=T_END, tol=1e-12)
    res = simulate_fmu(str(folder), fmi_type="CoSimulation", stop_time=T_END,
                       output_interval=T_END / 20, output=["E", "J", "psi"])  # fmt: skip
    tight = S.simulate("averaged", order=6, initial=START, t_end=T_END, tol=1e-14)
    # DOP853's error at 1e-12 (against 1e-14), twice (the FMU restarts at each of 20 points),
    # plus the rounding of those steps
    err = abs(ref.final_state["E"] - tight.final_state["E"])
    bound = 2 * err + 10 * ref.steps * U * abs(tight.final_state["E"])
    agree(
        abs(res["E"][-1] - ref.final_state["E"]),
        100 * bound,
        bound=bound,
        label="system fmu averaged cs",
        why="DOP853 at 1e-12 against 1e-14, twice",
    )
    assert res["J"][-1] == J


def test_a_bad_fmu_export_is_refused_and_writes_nothing(tmp_path):
    S = driven_pendulum()
    with pytest.raises(SystemDefinitionError, match=r"must end in \.fmu"):
        S.export(format="fmu", out=tmp_path / "x.zip", initial=START)
    with pytest.raises(SystemDefinitionError, match="fmi must be 3 or 2"):
        S.export(format="fmu", out=tmp_path / "x.fmu", initial=START, fmi=1)
    with pytest.raises(SystemDefinitionError, match="tol must be"):
        S.export(format="fmu", out=tmp_path / "x.fmu", initial=START, tol=1.0)
    with pytest.raises(SystemDefinitionError, match="initial lacks"):
        S.export(format="fmu", out=tmp_path / "x.fmu", initial={"q": 0.1})
    other = tmp_path / "mine.fmu"
    other.write_text("not an export")
    with pytest.raises(SystemDefinitionError, match="not an earlier lieavg export"):
        S.export(format="fmu", out=other, initial=START)
    assert sorted(f.name for f in tmp_path.iterdir()) == ["mine.fmu"]
    assert other.read_text() == "not an export"


def _slave(folder, fmi: int):
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(folder))
    kw = {"unzipDirectory": str(folder), "modelIdentifier": md.coSimulation.modelIdentifier,
          "instanceName": "rollback"}  # fmt: skip
    if fmi == 3:
        fmu = FMU3Slave(guid=md.guid, **kw)  # FMPy keeps the instantiation token as guid
        fmu.instantiate()
        fmu.enterInitializationMode()
    else:
        fmu = FMU2Slave(guid=md.guid, **kw)
        fmu.instantiate()
        fmu.setupExperiment()
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vrs = [v.valueReference for v in md.modelVariables if v.name in STATES]
    counter = next(v.valueReference for v in md.modelVariables if v.name == "n_up")
    if fmi == 3:
        return fmu, lambda: [*fmu.getFloat64(vrs), *fmu.getInt32([counter])]
    return fmu, lambda: [*fmu.getReal(vrs), *fmu.getInteger([counter])]


@pytest.mark.parametrize("fmi", [3, pytest.param(2, marks=pytest.mark.slow)])
def test_a_get_set_state_rollback_reproduces_the_run_bit_for_bit(tmp_path, fmi):
    """Steps to t1, the state saved, on to t2; back to t1 (directly, and through its
    serialized bytes): the same steps reach the same state, the crossing counter included,
    bit for bit."""
    S = driven_pendulum()
    _, folder = _built(tmp_path, S, fmi)
    fmu, read = _slave(folder, fmi)
    get, put = ((fmu.getFMUState, fmu.setFMUState) if fmi == 3
                else (fmu.getFMUstate, fmu.setFMUstate))  # fmt: skip
    ser, deser, free = ((fmu.serializeFMUState, fmu.deserializeFMUState, fmu.freeFMUState)
                        if fmi == 3 else (fmu.serializeFMUstate, fmu.deSerializeFMUstate,
                                          fmu.freeFMUstate))  # fmt: skip
    t, h = 0.0, 1.7
    for _ in range(5):
        fmu.doStep(t, h)
        t += h
    saved, t1 = get(), t
    runs = []
    for restore in (None, "state", "bytes"):
        if restore == "state":
            put(saved)
        elif restore == "bytes":
            put(deser(ser(saved)))
        t = t1
        for _ in range(7):
            fmu.doStep(t, h)
            t += h
        runs.append(read())
    assert runs[0] == runs[1] == runs[2]
    assert runs[0][-1] >= 2  # crossings counted after the save are counted again
    free(saved)
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("fmi", [3, pytest.param(2, marks=pytest.mark.slow)])
def test_the_directional_derivatives_are_the_jacobian(tmp_path, fmi):
    """d(der(state), outputs)/d(state) by directional derivatives against central differences
    (the rhs's Jacobian, H's gradient, the states' identity); the adjoint is the transpose."""
    S = driven_pendulum()
    _, folder = _built(tmp_path, S, fmi, start={"q": 0.3, "p": 0.2, "E": 0.1})
    worst, adjoint = directional_errors(folder, fmi)
    agree([worst], DIRECTIONAL_RTOL, bound=None, label=f"system fmu directional {fmi}",
          why="the issue's floor; central differences' truncation and rounding")  # fmt: skip
    assert adjoint <= 1e-14  # the same products, summed the other way


def test_a_systems_fmu_takes_no_range_or_indicator_from_the_sails_names(tmp_path):
    """A System parameter named as a sail parameter (eta) gets no sail range, and a state
    named z_... is no event indicator (FMI 3 declares exactly the declared events')."""
    z_s = sp.Symbol("z_s", real=True)
    eta = sp.Symbol("eta", positive=True)
    S = lieavg.System(fast=(q, p), hamiltonian=p**2 / 2 + eta * q**2 / 2, slow=(z_s,),
                      slow_rhs=(q**2 / 100,), parameters={eta: 2.0}, name="named_like")  # fmt: skip
    path = tmp_path / "n.fmu"
    S.export(format="fmu", out=path, initial={"q": 0.1, "p": 0.0, "z_s": 0.0})
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    names = {v.name: v for v in md.modelVariables}
    assert names["eta"].min is None and names["eta"].max is None
    assert md.eventIndicators == []
