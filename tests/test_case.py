"""Cases: the TOML schema, validation with named fields, the bus inertia, and a sail and orbit
that are not the paper's integrated by the CLI and the API against an independent reference."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp
from bounds import U, agree
from scipy.integrate import solve_ivp

import lieavg
from lieavg.runtime.case import SAIL_KEYS, Case, CaseError, paper, template
from lieavg.runtime.cli import main
from lieavg.runtime.experiment import model_parameters, year_fast
from lieavg.symbolic import model

MY_CASE = """\
[sail]
alpha_deg = 38.0
eta = 0.7
d = 0.3
m_b = 60.0
m_s = 5.0
w = 8.0
h = 10.0

[orbit]
a_km = 12000.0
e = 0.15
omega_deg = 30.0
nu_deg = 50.0
lambda0_deg = 20.0
"""


@pytest.fixture
def my_case(tmp_path):
    path = tmp_path / "my.toml"
    path.write_text(MY_CASE)
    return path


def test_template_is_the_papers_case_and_round_trips():
    assert Case.from_toml_text(template()) == paper()
    p = paper().sail
    assert (p.alpha_deg, p.eta, p.d, p.m_b, p.I_zeta_b) == (45.0, 0.8, 0.0, 100.0, 100.0 / 6.0)
    case = Case.from_toml_text(MY_CASE)
    assert Case.from_toml_text(case.to_toml()) == case
    assert Case.from_dict(json.loads(json.dumps(case.to_dict()))) == case.replace()
    assert set(case.to_dict()["sail"]) == set(SAIL_KEYS)


def test_bus_inertia_follows_the_bus_mass_unless_given():
    assert Case.from_keywords(m_b=50.0).sail.I_zeta_b == 50.0 / 6.0
    assert Case.from_keywords(m_b=50.0, bus_side=2.0).sail.I_zeta_b == 50.0 * 4 / 6.0
    given = Case.from_keywords(m_b=50.0, I_zeta_b=3.0)
    assert given.sail.I_zeta_b == 3.0 and given.replace(m_b=80.0).sail.I_zeta_b == 3.0
    assert paper().replace(m_b=80.0).sail.I_zeta_b == 80.0 / 6.0


def test_a_case_built_from_sail_parameters():
    from lieavg.runtime.case import Orbit
    from lieavg.symbolic.parameters import SailParameters

    c = Case(sail=SailParameters.from_degrees(3.0), orbit=Orbit())  # radians(degrees(a)) != a
    assert c.sail.alpha == SailParameters.from_degrees(3.0).alpha
    given = Case(sail=SailParameters(I_zeta_b=20.0), orbit=Orbit())
    assert Case.from_toml_text(given.to_toml()).sail.I_zeta_b == 20.0
    assert given.replace(m_b=50.0).sail.I_zeta_b == 20.0


def test_flags_override_the_case(my_case, capsys):
    assert main(["constants", "--case", str(my_case), "--alpha", "40", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["alpha_deg"] == 40.0 and out["case"]["sail"]["m_b"] == 60.0
    assert out["case"]["sail"]["alpha_deg"] == 40.0 and out["eta"] == 0.7


def test_case_check_prints_the_constants(my_case):
    proc = _cli("case", "--check", str(my_case), "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["constants"]["stable"] is True and out["case"]["orbit"]["e"] == 0.15
    assert out["warnings"] == [] and proc.stderr == ""


def test_weak_separation_is_a_warning(tmp_path):
    path = tmp_path / "weak.toml"
    path.write_text("[sail]\np_SR = 4.56e-8\n")  # 100x weaker SRP: eps 10x larger
    proc = _cli("case", "--check", str(path))
    assert proc.returncode == 0
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("lieavg: warning: weak fast-slow separation") and "averaged" in line


def _cli(*argv, cwd=None):
    return subprocess.run([sys.executable, "-m", "lieavg.runtime.cli", *argv],
                          capture_output=True, text=True, check=False, cwd=cwd)  # fmt: skip


BAD_CASES = [
    ("[orbit]\na_km = 7000.0\ne = 0.1\n", "orbit.a_km", "surface"),  # perigee 6300 km
    ("[orbit]\ne = 1.0\n", "orbit.e", "does not close"),
    ("[orbit]\ne = -0.1\n", "orbit.e", "[0, 1)"),
    ("[orbit]\na_km = -9000.0\n", "orbit.a_km", "positive"),
    ("[sail]\nm_b = nan\n", "sail.m_b", "finite"),
    ("[sail]\nm_s = 0.0\n", "sail.m_s", "positive"),
    ("[sail]\nw = -9.2\n", "sail.w", "positive"),
    ("[sail]\nh = inf\n", "sail.h", "finite"),
    ("[sail]\nI_zeta_b = 0.0\n", "sail.I_zeta_b", "positive"),
    ("[sail]\nd = -4.0\n", "sail.d", "d_min"),  # below d_min = -3.37 m: k11 < 0
    ("[sail]\nalpha_deg = 95.0\n", "sail.alpha_deg", "(0, 90)"),
    ("[sail]\neta = 1.5\n", "sail.eta", "(0, 1)"),
    ("[sail]\nm_bus = 50.0\n", "sail.m_bus", "known [sail] key"),
    ('[sail]\nm_b = "heavy"\n', "sail.m_b", "real number"),
    ("[orbits]\ne = 0.1\n", "orbits", "[sail], [orbit]"),
    ("[sail\nm_b = 1\n", "case.toml", "valid TOML"),
]


@pytest.mark.parametrize(("text", "field", "rule"), BAD_CASES)
def test_bad_case_exit_2_one_line_nothing_written(tmp_path, text, field, rule, cli):
    path = tmp_path / "case.toml"
    path.write_text(text)
    out = tmp_path / "run"
    commands = [
        ["simulate", "--case", str(path), "--model", "full", "--phi0", "0.1", "--years", "0.001",
         "--out", str(out), "--json"],
    ]  # fmt: skip
    if text is BAD_CASES[0][0]:  # every command that takes --case, on one of them
        commands += [
            ["export", "--case", str(path), "--order", "2", "--out", str(out)],
            ["compare", "--case", str(path), "--orders", "1", "--ics", "1", "--out", str(out)],
            ["demo", "--case", str(path), "--out", str(out)],
            ["constants", "--case", str(path)],
            ["area-factor", "--case", str(path), "--order", "2", "--action", "0.01"],
            ["case", "--check", str(path)],
        ]
    for argv in commands:
        # every command in a process of its own on the first case; the others in this one
        code, stdout, stderr = cli(argv, tmp_path, new_process=text is BAD_CASES[0][0])
        assert code == 2, (argv, stderr)
        (line,) = stderr.strip().splitlines()
        assert field in line and rule in line and "Traceback" not in stderr, line
        assert stdout == "" and not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["case.toml"]


def test_initial_attitude_outside_region_g_is_refused(my_case, tmp_path):
    out = tmp_path / "run"
    proc = _cli("simulate", "--case", str(my_case), "--model", "full", "--phi0", "0.7",
                "--years", "0.001", "--out", str(out))  # fmt: skip
    assert proc.returncode == 2 and not out.exists()
    (line,) = proc.stderr.strip().splitlines()
    assert "phi0" in line and "region G" in line
    with pytest.raises(CaseError, match="phi0"):
        lieavg.simulate(Case.from_toml(my_case), phi0=0.7, years=0.001)


# --- a sail and an orbit that are not the paper's, against an independent integration -----------


def _state_from_elements(a: float, e: float, omega: float, nu: float) -> np.ndarray:
    """Position and velocity (mu = 1) through the eccentric anomaly: another route than
    `Orbit.state`'s polar form."""
    E = 2 * math.atan(math.sqrt((1 - e) / (1 + e)) * math.tan(nu / 2))
    r = a * (1 - e * math.cos(E))
    px, py = a * (math.cos(E) - e), a * math.sqrt(1 - e * e) * math.sin(E)
    vx, vy = -math.sqrt(a) / r * math.sin(E), math.sqrt(a) / r * math.sqrt(1 - e * e) * math.cos(E)
    c, s = math.cos(omega), math.sin(omega)
    return np.array([c * px - s * py, s * px + c * py, c * vx - s * vy, s * vx + c * vy])


def _reference(case: Case, phi0: float, t1: float, rtol: float):
    """solve_ivp's DOP853 on the SymPy right-hand side (not the generated C): final state and
    the crossings of Sigma = {x = 0, y < 0}."""
    m = model.full_g()
    f = sp.lambdify(m.states + m.params, list(m.rhs), modules="math")
    pars = model_parameters(case.sail, case.constants())
    pv = [pars[n] for n in m.param_names]
    o = case.orbit
    x0 = _state_from_elements(o.a_km * 1e3 / case.sail.L, o.e, math.radians(o.omega_deg),
                              math.radians(o.nu_deg))  # fmt: skip
    y0 = [phi0, 0.0, *x0, math.radians(o.lambda0_deg)]

    def sigma(t, y):
        return y[2]

    sol = solve_ivp(lambda t, y: f(*y, *pv), (0, t1), y0, method="DOP853", rtol=rtol,
                    atol=rtol * 1e-2, events=sigma)  # fmt: skip
    crossings = sum(1 for y in sol.y_events[0] if y[3] < 0)
    return sol.y[:, -1], crossings, y0


def test_my_case_matches_an_independent_integration(my_case, capsys):
    argv = ["simulate", "--case", str(my_case), "--model", "full", "--phi0", "0.2",
            "--years", "0.004", "--json"]  # fmt: skip
    assert main(argv) == 0
    cli = json.loads(capsys.readouterr().out)
    case = Case.from_toml(my_case)
    assert cli["case"] == case.to_dict()
    # the same case through the API: the same numbers
    api = lieavg.simulate(case, model="full", phi0=0.2, years=0.004)
    assert api.final_state == cli["final_state"] and api.crossings == cli["crossings"]
    assert api.to_dict()["steps"] == cli["steps"] and len(api.arrays["records"]) == api.crossings

    t1 = 0.004 * year_fast(case.constants())
    assert cli["t_end"] == pytest.approx(t1, rel=1e-15)
    ref, n_ref, y0 = _reference(case, 0.2, t1, 1e-13)
    coarse, _, _ = _reference(case, 0.2, t1, 1e-11)
    assert n_ref == cli["crossings"] >= 5
    # the initial orbit: two routes from the elements, to a few roundings of each
    x0 = case.orbit_state()
    agree(x0 - y0[2:6], 16 * U * 4, bound=16 * U * 2, label="initial orbit state",
          why="polar and eccentric-anomaly forms, ~8 roundings each, |state| < 2")  # fmt: skip
    # positions: the CLI run's error (from a run at tol / 100), the reference's (its change
    # from rtol 1e-11, an overestimate for an 8th-order method) and a rounding floor
    tight = lieavg.simulate(case, model="full", phi0=0.2, years=0.004, tol=1e-14)
    fs, ft = cli["final_state"], tight.final_state
    got = np.array([fs["x"], fs["y"]])
    err_run = np.abs(got - [ft["x"], ft["y"]])
    err_ref = np.abs(ref[2:4] - coarse[2:4])
    bound = float(np.max(err_run + err_ref)) + cli["steps"] * 8 * U
    measured = np.abs(got - ref[2:4])
    agree(measured, 10 * bound, bound=bound, label="final position vs reference",
          why="run vs tol/100 + reference vs rtol 1e-11 + steps x 8u")  # fmt: skip
    assert measured.max() <= 1e-10  # the floor


# three orders derived for a new case (15.8 s of one worker): in the slow suite, which CI runs;
# test_my_case_matches_an_independent_integration keeps the case's path in the default one
@pytest.mark.slow
def test_compare_on_my_case_falls_with_the_order(my_case, tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "--case", str(my_case), "--orders", "1,4,8", "--no-gravity-gradient",
            "--ics", "2", "--years", "0.01", "--out", str(out), "--json"]  # fmt: skip
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["case"] == Case.from_toml(my_case).to_dict()
    errs = [r["area_factor_error"] for r in result["orders"]]
    assert errs[0] > errs[1] > errs[2], errs
    manifest = json.loads(next(out.glob("runs-*/manifest.json")).read_text())
    assert manifest["identity"]["case"] == result["case"]
