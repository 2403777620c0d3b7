"""The exported FMUs, checked by a real consumer: FMPy validates them, builds each source FMU
with its own CMake project and the system compiler, and simulates it in Co-Simulation and in
Model Exchange; the results are compared with ``lieavg simulate`` on the same case."""

import ctypes
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from bounds import U, agree, agree_rel, rounding_K
from fmu_checks import DIRECTIONAL_RTOL, directional_errors

from lieavg.runtime import api, fmu
from lieavg.runtime.case import paper
from lieavg.symbolic.averaged_model import averaged_model
from lieavg.symbolic.model import MODELS
from lieavg.symbolic.parameters import YEAR_S
from lieavg.symbolic.scaling import PHYSICAL_SYMBOLS, physical_values, symbolic_constants

fmpy = pytest.importorskip("fmpy", reason="fmpy is not installed (pip install fmpy)")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.build import build_platform_binary  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

YEARS = 0.01
STOP = YEARS * YEAR_S
ORBIT = ("x", "y", "vx", "vy")
# CS: DOP853 inside doStep (restarted at each of 500 communication points) against lieavg at
# its defaults: 1e-9 is the export's stated accuracy
CS_POSITION_TOL = 1e-9
ME_POSITION_TOL = 1e-7  # FMPy's CVode (BDF) at rtol 1e-10, attitude resolved (full model)


pytestmark = pytest.mark.usefixtures("cmake_on_path")


def _model(name: str):
    return averaged_model(8) if name == "averaged_n8" else MODELS[name]()


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """(model, fmi) -> (path of the .fmu, folder it is unpacked and built in), made on demand,
    once per test run: the xdist workers share one folder and take turns under a lock."""
    import os

    from lieavg.symbolic.files import exclusive

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # this run's folder, the workers' common parent
    case = paper()
    phi0 = api.make_task(case, "full", j=0, years=YEARS).phi0

    def get(name: str, fmi: int = 3):
        root = base / "fmus" / f"{name}_{fmi}"
        root.mkdir(parents=True, exist_ok=True)
        path, unzipped = root / f"{name}.fmu", root / "unzipped"
        with exclusive(root / ".lock"):
            if not (root / "built").exists():
                model = _model(name)
                start = fmu.setup(model, case, phi0, order=8 if "averaged" in name else None)
                fmu.export_fmu(model, path, start, fmi=fmi)
                zipfile.ZipFile(path).extractall(unzipped)
                build_platform_binary(unzipped)
                (root / "built").touch()
        return path, unzipped

    return get


def _reference(kind: str, **kw):
    return api.simulate(paper(), kind, years=YEARS, **kw)


def _close_to_lieavg(got: np.ndarray, kind: str, label: str, case=None, fmu_tol=None, **kw):
    """``got`` (the FMU's final orbit state) within CS_POSITION_TOL of ``lieavg simulate``
    at its defaults. The bound, independent of ``got``: lieavg's error at its defaults plus
    the error of the FMU's method (DOP853 at the FMU's tolerance, run by lieavg), each
    estimated against lieavg at tol 1e-14."""
    case = case or paper()
    ref = api.simulate(case, kind, years=YEARS, **kw)
    tight = api.simulate(case, kind, years=YEARS, tol=1e-14, **kw)
    method = api.simulate(case, kind, years=YEARS, integrator="dop853",
                          tol=fmu_tol or fmu.TOLERANCE["full" if kind != "averaged" else kind],
                          **kw)  # fmt: skip
    want, best, same = (np.array([r.final_state[n] for n in ORBIT]) for r in (ref, tight, method))
    # plus the rounding floor of a run of that many steps (the FMU restarts at each point)
    bound = float(np.max(np.abs(want - best)) + np.max(np.abs(same - best))) + ref.steps * U
    # the export's stated accuracy, or tighter where the bound is (so that it can fail)
    agree(np.abs(got - want), min(CS_POSITION_TOL, 100 * bound), bound=bound, label=label,
          why="lieavg's and the FMU method's errors, each against lieavg at tol 1e-14")  # fmt: skip


def _final(result, names=ORBIT) -> np.ndarray:
    return np.array([result[n][-1] for n in names])


def _simulate(folder: Path, fmi_type: str, points: int = 500, **kw):
    return simulate_fmu(str(folder), fmi_type=fmi_type, stop_time=STOP,
                        output_interval=STOP / points, output=[*ORBIT, "n_sigma", "r_x_m"],
                        **kw)  # fmt: skip


# the FMI 2 piecewise FMU is built for this check alone (one more FMU build): in the slow
# suite, its FMI 3 sibling and the FMI 2 builds of the other two models in the default one
@pytest.mark.parametrize(("fmi", "name"), [
    (3, "full_g"), (3, "full_piecewise"), (3, "averaged_n8"), (2, "full_g"), (2, "averaged_n8"),
    pytest.param(2, "full_piecewise", marks=pytest.mark.slow)])  # fmt: skip
def test_the_fmu_passes_fmpys_validation(built, name, fmi):
    path, _ = built(name, fmi)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    names = {v.name: v for v in md.modelVariables}
    for v in ("alpha", "eta", "m_s", "n_sun", "gravity_gradient"):
        assert names[v].causality == "parameter" and names[v].variability == "tunable"
    for v in ("L", "mu"):  # they set the states' units
        assert names[v].causality == "parameter" and names[v].variability == "fixed"
    for v in ("eps", "c2", "c3", "c4", "nsun"):
        assert names[v].causality == "calculatedParameter"
    for v in ("r_x_m", "r_y_m", "v_x_mps", "v_y_mps", "a_m", "e", "gamma", "a_srp_x_mps2"):
        assert names[v].causality == "output" and names[v].unit
    assert names["x"].unit == "L" and names["r_x_m"].unit == "m"
    assert all(v.description for v in md.modelVariables)


@pytest.mark.parametrize(("name", "fmi"), [("full_g", 3), ("full_g", 2), ("averaged_n8", 3),
                                           ("averaged_n8", 2), ("full_piecewise", 3)])  # fmt: skip
def test_co_simulation_matches_lieavg_simulate(built, name, fmi):
    _, folder = built(name, fmi)
    kind = {"full_g": "full", "full_piecewise": "piecewise", "averaged_n8": "averaged"}[name]
    ref = _reference(kind, j=0, order=8)
    res = _simulate(folder, "CoSimulation")
    assert res["time"][-1] == pytest.approx(STOP, rel=1e-15)
    _close_to_lieavg(_final(res), kind, f"fmu cs {name} {fmi}", j=0, order=8)
    assert res["n_sigma"][-1] == ref.crossings  # every Sigma crossing, as lieavg records them
    case = paper()
    assert res["r_x_m"][-1] == pytest.approx(res["x"][-1] * case.sail.L, rel=4 * U)


@pytest.mark.parametrize("fmi", [3, pytest.param(2, marks=pytest.mark.slow)])
def test_model_exchange_with_cvode_matches_lieavg_simulate(built, fmi):
    """Positions after 0.01 year within 1e-7 (the export's stated accuracy in Model Exchange at
    rtol 1e-10). The bound is CVode's own global error there, estimated from a run at rtol
    1e-12 (whose error is far smaller): the FMU must add nothing to it."""
    _, folder = built("full_g", fmi)
    ref = _reference("full", j=0)
    res = _simulate(folder, "ModelExchange", solver="CVode", relative_tolerance=1e-10)
    fine = _simulate(
        folder, "ModelExchange", points=5000, solver="CVode", relative_tolerance=1e-12
    )  # CVode's 500 steps per output point suffice
    want = np.array([ref.final_state[n] for n in ("x", "y")])
    got, best = _final(res, ("x", "y")), _final(fine, ("x", "y"))
    cvode_error = float(np.max(np.abs(got - best)) + np.max(np.abs(best - want)))
    agree(np.abs(got - want), ME_POSITION_TOL, bound=cvode_error, label=f"fmu me full_g {fmi}",
          why="CVode's global error at rtol 1e-10, estimated against its run at 1e-12")  # fmt: skip
    assert res["n_sigma"][-1] == ref.crossings


@pytest.mark.slow  # CVode through 2000 switches (20 s); co-simulation of full_piecewise stays fast
def test_model_exchange_of_the_piecewise_fmu_converges_to_lieavg_across_switches(tmp_path):
    """From phi0 = 1.2 rad (outside G) the attitude crosses the switching manifolds over a
    thousand times in 0.01 year. CVode's result approaches lieavg's as its tolerance
    tightens: the region changes at each located root, whichever side of it CVode reports."""
    model = MODELS["full_piecewise"]()
    case = paper()
    path = tmp_path / "pw.fmu"
    fmu.export_fmu(model, path, fmu.setup(model, case, 1.2))
    folder = tmp_path / "unzipped"
    zipfile.ZipFile(path).extractall(folder)
    build_platform_binary(folder)
    ref = api.simulate(case, "piecewise", phi0=1.2, years=YEARS)
    assert ref.region_switches > 1000
    names = ("x", "y", "phi")
    want = np.array([ref.final_state[n] for n in names])
    errors = []
    for rtol, points in ((1e-10, 500), (1e-12, 20000)):
        res = simulate_fmu(str(folder), fmi_type="ModelExchange", stop_time=STOP,
                           output_interval=STOP / points, output=[*names, "n_sigma"],
                           solver="CVode", relative_tolerance=rtol)  # fmt: skip
        errors.append(np.abs(_final(res, names) - want))
        assert res["n_sigma"][-1] == ref.crossings
    assert np.all(errors[1] < errors[0] / 10), errors  # converging
    # an event handled on the wrong side of its root keeps the wrong panels' torque until the
    # next one: the attitude then drifts by O(1) (it did, before the FMU judged the region
    # ahead of the located root); here CVode's own error, after 1144 restarts at order 1
    agree(
        errors[1],
        1e-3,
        bound=None,
        label="fmu me piecewise, rtol 1e-12",
        why="CVode's error across 1144 switches; a mishandled switch moves phi by O(1)",
    )


def test_the_guard_ends_the_simulation_in_both_interfaces(tmp_path):
    """From phi0 = 0.78 rad (alpha = 0.785) the attitude leaves G after about 800 s: CS and
    ME both stop there (terminateSimulation; FMI 2: fmi2Discard), at lieavg's guard time."""
    model = MODELS["full_g"]()
    case = paper()
    ref = api.simulate(case, "full", phi0=0.78, years=YEARS)
    assert ref.stop_reason == "guard"
    t_guard = ref.t_end_s
    for fmi in (3, 2):
        path = tmp_path / f"guard{fmi}.fmu"
        fmu.export_fmu(model, path, fmu.setup(model, case, 0.78), fmi=fmi)
        folder = tmp_path / f"guard{fmi}"
        zipfile.ZipFile(path).extractall(folder)
        build_platform_binary(folder)
        for kind in ("CoSimulation", "ModelExchange"):
            res = simulate_fmu(str(folder), fmi_type=kind, stop_time=STOP,
                               output_interval=STOP / 5000, output=["phi"],
                               relative_tolerance=1e-10)  # fmt: skip
            # it ends at the guard: the last recorded point is within one output interval of
            # it (FMPy records the point before a terminating event in Model Exchange, the
            # stopping time in Co-Simulation)
            assert abs(res["time"][-1] - t_guard) <= STOP / 5000 + 1e-6, (
                fmi,
                kind,
                res["time"][-1],
                t_guard,
            )
            assert res["time"][-1] < STOP / 2


def test_one_long_step_counts_every_crossing_and_the_outputs_are_si(built):
    """One doStep over 0.02 year: 74 Sigma crossings, more than the 64 records the step's
    buffer holds (it restarts from the last one). The SI outputs against the final state."""
    import casadi

    from lieavg.runtime.experiment import model_parameters, osculating_elements

    _, folder = built("full_g", 3)
    stop = 2 * STOP
    names = [*ORBIT, "phi", "Phi", "lam", "n_sigma", "r_x_m", "r_y_m", "v_x_mps", "v_y_mps",
             "a_m", "e", "gamma", "a_srp_x_mps2", "a_srp_y_mps2"]  # fmt: skip
    res = simulate_fmu(str(folder), fmi_type="CoSimulation", stop_time=stop,
                       output_interval=stop, output=names)  # fmt: skip
    ref = api.simulate(paper(), "full", j=0, years=2 * YEARS)
    assert ref.crossings > 64
    assert res["n_sigma"][-1] == ref.crossings
    case = paper()
    c = case.constants()
    L, T = case.sail.L, c.T_s
    x, y, vx, vy, lam = (float(res[n][-1]) for n in (*ORBIT, "lam"))
    a, e, gamma = osculating_elements(np.array([[x, y, vx, vy]]))[0]
    rhs = casadi.Function.load(str(Path(__file__).parents[1] / "generated" / "casadi"
                                   / "full_g_rhs.casadi"))  # fmt: skip
    pars = model_parameters(case.sail, c)
    phi, Phi = float(res["phi"][-1]), float(res["Phi"][-1])
    f = np.array(rhs(0.0, [phi, Phi, x, y, vx, vy, lam],
                     [pars[n] for n in MODELS["full_g"]().param_names])).ravel()  # fmt: skip
    r = math.hypot(x, y)
    srp = [f[4 + k] / pars["eps"] + q / r**3 + pars["c3"] * q / r**5 for k, q in enumerate((x, y))]
    want = {"r_x_m": x * L, "r_y_m": y * L, "v_x_mps": vx * L / T, "v_y_mps": vy * L / T,
            "a_m": a * L, "e": e, "gamma": gamma, "a_srp_x_mps2": srp[0] * L / T**2,
            "a_srp_y_mps2": srp[1] * L / T**2}  # fmt: skip
    for name, value in want.items():
        # the same formulas in C and here; SRP: dv/dt from the CasADi rhs, minus gravity,
        # a difference of terms ~1e5 times larger than it (the rounding of each, relative)
        rtol = 1e-6 if name.startswith("a_srp") else 1e-12
        assert res[name][-1] == pytest.approx(value, rel=rtol, abs=1e-300), name


def test_model_exchange_derivatives_of_the_averaged_fmu_are_the_models(built):
    """The averaged FMU's Model Exchange interface, through FMPy's FMU3Model, integrated by
    fixed-step RK4 against the same steps on the model's CasADi right-hand side (an
    independent evaluation) with time scaled by T_s: the two differ by rounding only. (FMPy's
    CVode is BDF only, whose global error on this smooth orbit is far above its tolerance:
    docs/export.md.)"""
    import casadi
    from fmpy.fmi3 import FMU3Model

    from lieavg.runtime.experiment import model_parameters

    _, folder = built("averaged_n8", 3)
    md = read_model_description(str(folder))
    inst = FMU3Model(guid=md.guid, unzipDirectory=str(folder),
                     modelIdentifier=md.modelExchange.modelIdentifier,
                     instanceName="me")  # fmt: skip
    inst.instantiate()
    inst.enterInitializationMode()
    inst.exitInitializationMode()
    inst.enterContinuousTimeMode()
    n = md.numberOfContinuousStates
    buf = (ctypes.c_double * n)()
    inst.getContinuousStates(buf, n)
    x0 = np.array(buf[:])

    def fmu_rhs(t, x):
        inst.setTime(t)
        inst.setContinuousStates((ctypes.c_double * n)(*x), n)
        out = (ctypes.c_double * n)()
        inst.getContinuousStateDerivatives(out, n)
        return np.array(out[:])

    case = paper()
    c = case.constants()
    pars = model_parameters(case.sail, c) | {"J": fmu.setup(_model("averaged_n8"), case,
        api.make_task(case, "full", j=0, years=YEARS).phi0, order=8)["J"]}  # fmt: skip
    model = _model("averaged_n8")
    rhs = casadi.Function.load(str(Path(__file__).parents[1] / "generated" / "casadi"
                                   / "averaged_n8_rhs.casadi"))  # fmt: skip
    pvec = [pars[name] for name in model.param_names]

    def model_rhs(t, x):
        return np.array(rhs(t / c.T_s, x, pvec)).ravel() / c.T_s

    def rk4(f, steps=2000):
        x, h = x0.copy(), STOP / steps
        for k in range(steps):
            t = k * h
            k1 = f(t, x)
            k2 = f(t + h / 2, x + h / 2 * k1)
            k3 = f(t + h / 2, x + h / 2 * k2)
            k4 = f(t + h, x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return x

    a, b = rk4(fmu_rhs), rk4(model_rhs)
    inst.terminate()
    inst.freeInstance()
    # rounding: each rhs within ~1e-15 relative over 8000 evaluations, the difference
    # growing along 37 orbits (a phase drift, linear in time)
    agree(np.abs(a - b), 1e-10, bound=None, label="fmu me averaged",
          why="the same RK4 steps on two evaluations of one rhs: rounding apart")  # fmt: skip


def test_cvode_on_the_averaged_fmu_converges_and_counts_every_crossing(built):
    _, folder = built("averaged_n8", 3)
    ref = _reference("averaged", j=0, order=8)
    want = np.array([ref.final_state[n] for n in ORBIT])
    errors = []
    for rtol in (1e-8, 1e-10):
        res = _simulate(folder, "ModelExchange", solver="CVode", relative_tolerance=rtol)
        errors.append(np.max(np.abs(_final(res) - want)))
        assert res["n_sigma"][-1] == ref.crossings
    assert errors[1] < errors[0] / 10  # the solver's error, falling with its tolerance


def test_a_tunable_alpha_changes_the_result_as_lieavg_simulate_does(built):
    _, folder = built("full_g", 3)
    case = paper()
    phi0 = api.make_task(case, "full", j=0, years=YEARS).phi0
    alpha = math.radians(50.0)
    res = _simulate(folder, "CoSimulation", start_values={"alpha": alpha})
    ref = api.simulate(case.replace(alpha_deg=50.0), "full", phi0=phi0, years=YEARS)
    base = _reference("full", j=0)
    want = np.array([ref.final_state[n] for n in ORBIT])
    moved = np.max(np.abs(want - np.array([base.final_state[n] for n in ORBIT])))
    assert moved > 1e3 * CS_POSITION_TOL  # the change is visible
    # eps, c2, c3, c4 recomputed in C from alpha, as lieavg derives them
    _close_to_lieavg(_final(res), "full", "fmu alpha 50", case.replace(alpha_deg=50.0),
                     phi0=phi0)  # fmt: skip


def test_a_tunable_mean_action_changes_the_averaged_result_as_lieavg_simulate_does(built):
    _, folder = built("averaged_n8", 3)
    ref = _reference("averaged", j=240, order=8)
    res = _simulate(folder, "CoSimulation", start_values={"J": ref.J})
    want = np.array([ref.final_state[n] for n in ORBIT])
    base = _reference("averaged", j=0, order=8)
    moved = np.max(np.abs(want - np.array([base.final_state[n] for n in ORBIT])))
    assert moved > 1e3 * CS_POSITION_TOL
    _close_to_lieavg(_final(res), "averaged", "fmu J", j=240, order=8)


def test_calculated_parameters_are_the_derived_constants(built):
    """eps, c2, ... evaluated in the FMU's C (CSE'd) and by lieavg (expression trees): each
    within first-order rounding of the exact value, so apart by at most twice that."""
    _, folder = built("full_piecewise", 3)
    names = ["k11", "k20", "k02", "eps", "c2", "c3", "c4", "T_s", "time_unit_s"]
    res = simulate_fmu(str(folder), fmi_type="CoSimulation", stop_time=1.0, output=names)
    p = paper().sail
    sub = dict(zip(PHYSICAL_SYMBOLS, physical_values(p), strict=True))
    exprs = symbolic_constants()
    for name in names:
        value, K = rounding_K(sp.sympify(exprs[name]), sub)
        bound = 2 * U * K / abs(value) + 8 * U
        agree_rel(res[name][0], value, 10 * bound, bound=bound, label=f"fmu constant {name}",
                  why="two evaluations, each within u K of the exact value")  # fmt: skip


def test_a_binary_fmu_runs_without_building(tmp_path):
    model = MODELS["full_g"]()
    case = paper()
    phi0 = api.make_task(case, "full", j=0, years=YEARS).phi0
    path = tmp_path / "full_g.fmu"
    names = fmu.export_fmu(model, path, fmu.setup(model, case, phi0), binary=True)
    assert any(n.startswith("binaries/") for n in names)
    assert [p.name for p in tmp_path.iterdir()] == ["full_g.fmu"]  # no build folder left
    res = simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=STOP / 10,
                       output=["x", "n_sigma"])  # fmt: skip
    assert res["n_sigma"][-1] > 0


def test_the_same_export_gives_the_same_bytes(tmp_path):
    model = averaged_model(2)
    case = paper()
    start = fmu.setup(model, case, 0.01, order=2)
    fmu.export_fmu(model, tmp_path / "a.fmu", start)
    fmu.export_fmu(model, tmp_path / "b.fmu", start)
    assert (tmp_path / "a.fmu").read_bytes() == (tmp_path / "b.fmu").read_bytes()
    assert fmu.is_lieavg_fmu(tmp_path / "a.fmu")


def test_docs_export_lists_every_variable():
    """docs/export.md's variable table is the union of the three model kinds' variables."""
    import re

    from lieavg.symbolic.emit_fmu import variables

    text = (Path(__file__).parents[1] / "docs" / "export.md").read_text()
    documented = set(re.findall(r"^\| `([^`]+)` \|", text, flags=re.M))
    case = paper()
    names = set()
    for name in ("full_g", "full_piecewise", "averaged_n8"):
        model = _model(name)
        start = fmu.setup(model, case, 0.001, order=8 if "averaged" in name else None)
        names |= {v.name for v in variables(model, start)}
    assert documented == names


# slow: one more FMU build (the eps-order model's C is checked in the default suite by
# test_emit_c's three-way agreement on averaged_n2_gg_k2, an averaged FMU's co-simulation here
# on averaged_n8)
@pytest.mark.slow
def test_the_slow_rate_corrected_model_exports_and_matches_lieavg(tmp_path):
    """averaged_n2_gg_k2 (delta, theta moving along the orbit, eps order 2): its source FMU,
    built by FMPy, in Co-Simulation against lieavg simulate --model averaged --gg
    --eps-order 2 (the same bound as the other models)."""
    case = paper()
    phi0 = api.make_task(case, "full", j=0, years=YEARS).phi0
    model = averaged_model(2, gg=True, eps_order=2)
    start = fmu.setup(model, case, phi0, order=2, averaged_gg=True, eps_order=2)
    ref = _reference("averaged", j=0, order=2, gg=True, eps_order=2)
    assert start["J"] == pytest.approx(ref.J, rel=1e-15)  # the same mean action, K = 2 map
    path = tmp_path / "k2.fmu"
    fmu.export_fmu(model, path, start, fmi=3)
    unzipped = tmp_path / "unzipped"
    zipfile.ZipFile(path).extractall(unzipped)
    build_platform_binary(unzipped)
    assert read_model_description(str(path)).modelName == "lieavg_averaged_n2_gg_k2"
    res = _simulate(unzipped, "CoSimulation")
    _close_to_lieavg(_final(res), "averaged", "fmu cs averaged_n2_gg_k2", j=0, order=2,
                     gg=True, eps_order=2)  # fmt: skip
    assert res["n_sigma"][-1] == ref.crossings


def test_the_fmu_events_are_read_from_the_declaration():
    """The indicators, their C and the guard's limit follow the model's Crossing and Bound, not
    names written into the glue: a model whose Sigma is declared on another state and whose
    guard is on another one gets indicators of those."""
    import dataclasses

    from lieavg.symbolic import emit_fmu
    from lieavg.symbolic.model import Bound, Crossing, full_g

    m = full_g()
    names = [n for n, _ in emit_fmu.event_indicators(m)]
    assert names == ["z_sigma", "z_guard_plus", "z_guard_minus"]
    (ctx,) = emit_fmu._crossing_contexts(m)
    assert ctx["i"] == m.state_names.index("x")
    assert ctx["counts"] == f"y[{m.state_names.index('y')}] < 0"
    moved = dataclasses.replace(m, crossings=(Crossing("sigma", "y", 1, "x", 1),),
                                guard=Bound("Phi", "alpha"))  # fmt: skip
    (ctx,) = emit_fmu._crossing_contexts(moved)
    assert ctx["i"] == m.state_names.index("y")
    assert ctx["counts"] == f"xp && y[{m.state_names.index('x')}] > 0"
    desc = dict(emit_fmu.event_indicators(moved))
    assert desc["z_guard_plus"].startswith("alpha - Phi")
    # a second crossing gets its own indicator and counter, after the first
    two = dataclasses.replace(m, crossings=(*m.crossings, Crossing("up", "Phi", 1)))
    assert [n for n, _ in emit_fmu.event_indicators(two)][:2] == ["z_sigma", "z_up"]
    assert [c["counter"] for c in emit_fmu._crossing_contexts(two)] == ["n_sigma", "n_up"]
    assert emit_fmu._crossing_contexts(two)[1]["counts"] == "xp"  # upward: counted on arrival


@pytest.mark.parametrize(("name", "fmi"), [("full_g", 3), ("averaged_n8", 3),
                                           pytest.param("full_g", 2, marks=pytest.mark.slow),
                                           pytest.param("full_piecewise", 3,
                                                        marks=pytest.mark.slow)])  # fmt: skip
def test_the_directional_derivatives_agree_with_central_differences(built, name, fmi):
    """Every derivative and output (the SI positions, the Kepler elements, the SRP
    acceleration) by every state, against central differences; the adjoint is the
    transpose."""
    _, folder = built(name, fmi)
    worst, adjoint = directional_errors(folder, fmi)
    agree([worst], DIRECTIONAL_RTOL, bound=None, label=f"fmu directional {name} {fmi}",
          why="the issue's floor; central differences' truncation and the SRP outputs' "
          "cancellation")  # fmt: skip
    assert adjoint <= 1e-14


def test_parameters_outside_their_ranges_are_refused_with_a_message(built):
    """The averaged FMU declares min and max (eta in (0, 1), J up to the libration that reaches
    |phi| = alpha, ...) and its fmiSet refuses values outside with fmi3Error and a logged
    message; values inside are taken."""
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import FMU3Slave

    path, folder = built("averaged_n8", 3)
    md = read_model_description(str(path))
    v = {x.name: x for x in md.modelVariables}
    assert (float(v["eta"].min), float(v["eta"].max)) == (0.0, 1.0)
    assert float(v["J"].min) == 0.0 and 0.1 < float(v["J"].max) < 1.0
    messages = []
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(folder), instanceName="ranges",
                    modelIdentifier=md.coSimulation.modelIdentifier)  # fmt: skip
    fmu.instantiate(logMessage=lambda env, status, category, message: messages.append(
        message.decode() if isinstance(message, bytes) else message))  # fmt: skip
    for name, bad in (("eta", 1.5), ("J", 5.0), ("alpha", 0.0), ("m_s", -1.0)):
        with pytest.raises(FMICallException):
            fmu.setFloat64([v[name].valueReference], [bad])
        assert name in messages[-1] and "outside its range" in messages[-1]
    fmu.setFloat64([v["eta"].valueReference, v["J"].valueReference], [0.5, 0.01])
    assert fmu.getFloat64([v["eta"].valueReference]) == [0.5]
    fmu.freeInstance()


def test_the_model_structure_declares_each_derivatives_states(built):
    """ModelStructure's dependencies are the gradient's structural nonzeros: x' = eps vx,
    phi' = Phi, Phi' on the attitude and, through the gravity gradient, the orbit and lam."""
    path, _ = built("full_g", 3)
    md = read_model_description(str(path))
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.derivatives}
    assert deps["der(x)"] == ["vx"]
    assert deps["der(phi)"] == ["Phi"]
    assert deps["der(Phi)"] == ["lam", "phi", "x", "y"]
