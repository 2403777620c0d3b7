"""`lieavg export`: the bundle builds with make (and cmake) and its RK4 trajectory matches a
SciPy integration of the lambdified model."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
import sympy as sp
from bounds import agree, gamma
from scipy.integrate import solve_ivp

from lieavg.runtime.cli import main
from lieavg.runtime.commands.export import MARKER, example_setup, export_bundle
from lieavg.symbolic.averaged_model import averaged_model

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")


def _run_bundle(model, tmp_path, **over):
    setup = example_setup(model)
    setup.update(over)
    out = tmp_path / "bundle"
    export_bundle(model, out, setup)
    subprocess.run(["make", "-s"], cwd=out, check=True, capture_output=True)
    res = subprocess.run(["./example"], cwd=out, check=True, capture_output=True, text=True)
    return setup, out, np.loadtxt(res.stdout.splitlines())


def _scipy(model, setup, times, tol=1e-12):
    f = sp.lambdify([model.states, model.params], list(model.rhs), modules="numpy")
    p = [v for _, v in setup["params"]]
    x0 = [v for _, v in setup["x0"]]
    sol = solve_ivp(lambda t, x: f(x, p), (0, times[-1]), x0, method="DOP853",
                    rtol=tol, atol=tol, t_eval=times)  # fmt: skip
    return sol.y.T


def _rk4_bound(model, setup, out, traj):
    """Bound on |RK4 - scipy|: RK4's error by Richardson (the same bundle at 2h: e(h) ~
    |x_h - x_2h| / 15, order 4), the reference's (against scipy at 2.3e-14) and the rounding
    floor of the RK4 steps (gamma_4 per step at the state's size)."""
    t_end, n = repr(float(traj[-1, 0])), int(setup["n_steps"])
    res = subprocess.run(["./example", t_end, str(n // 2), str(setup["n_print"])], cwd=out,
                         check=True, capture_output=True, text=True)  # fmt: skip
    coarse = np.loadtxt(res.stdout.splitlines())
    e_rk4 = np.abs(traj[:, 1:] - coarse[:, 1:]).max() / 15
    ref, tight = _scipy(model, setup, traj[:, 0]), _scipy(model, setup, traj[:, 0], 2.3e-14)
    e_ref = np.abs(ref - tight).max()
    floor = n * gamma(4) * np.abs(traj[:, 1:]).max()
    return ref, e_rk4 + e_ref + floor


def _floor(steps, y):
    """Rounding floor of a run: gamma_4 (y + h sum b_i k_i) per step, at the state's size."""
    return steps * gamma(4) * np.abs(np.asarray(y, dtype=float)).max()


def test_averaged_bundle_matches_scipy(tmp_path) -> None:
    model = averaged_model(2)
    setup, out, traj = _run_bundle(model, tmp_path)
    assert {"Makefile", "CMakeLists.txt", "README.md", "main.c", MARKER} <= {
        p.name for p in out.iterdir()
    }
    assert traj.shape == (setup["n_print"] + 1, 1 + len(model.states))
    # RK4 with h = 2 pi / 4000 on a circular orbit: global error ~1e-11.
    ref, bound = _rk4_bound(model, setup, out, traj)
    agree(traj[:, 1:] - ref, 10 * bound, bound=bound,
          why="RK4 by Richardson (2h) + scipy ref vs 2.3e-14 + rounding floor",
          label="averaged n2 RK4 bundle vs scipy")  # fmt: skip
    # The orbit moved: the comparison is not of two constants.
    assert np.ptp(traj[:, 1]) > 1.5


def test_full_g_bundle_matches_scipy(tmp_path) -> None:
    from lieavg.symbolic.model import full_g

    model = full_g()
    setup = example_setup(model)
    # a tenth of an orbit in fast time keeps the test short
    setup, out, traj = _run_bundle(model, tmp_path, t_end=setup["t_end"] / 10, n_steps=20000)
    ref, bound = _rk4_bound(model, setup, out, traj)
    agree(traj[:, 1:] - ref, 10 * bound, bound=bound,
          why="RK4 by Richardson (2h) + scipy ref vs 2.3e-14 + rounding floor",
          label="full_g RK4 bundle vs scipy")  # fmt: skip
    assert np.ptp(traj[:, 1]) > 0.1  # the attitude oscillates


@pytest.mark.skipif(shutil.which("cmake") is None, reason="needs cmake")
def test_bundle_builds_with_cmake(tmp_path) -> None:
    model = averaged_model(1)
    out = tmp_path / "b"
    export_bundle(model, out, example_setup(model))
    build = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(out), "-B", str(build)], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
    res = subprocess.run([str(build / "example"), "1.0", "10", "2"], check=True,
                         capture_output=True, text=True)  # fmt: skip
    assert len(res.stdout.splitlines()) == 3


def test_export_refuses_foreign_nonempty_dir(tmp_path, capsys) -> None:
    (tmp_path / "precious.txt").write_text("keep me")
    rc = main(["export", "--model", "full_g", "--out", str(tmp_path)])
    assert rc == 2
    assert "not empty" in capsys.readouterr().err
    assert (tmp_path / "precious.txt").read_text() == "keep me"
    assert main(["export", "--model", "full_g", "--out", str(tmp_path / "b")]) == 0
    # an earlier bundle may be overwritten
    assert main(["export", "--model", "full_g", "--out", str(tmp_path / "b")]) == 0
    assert main(["export", "--model", "full_g", "--out", str(tmp_path), "--force"]) == 0


def test_export_bad_input(capsys) -> None:
    assert main(["export", "--out", "/tmp/x"]) == 2
    assert "give --model NAME" in capsys.readouterr().err
    assert main(["export", "--model", "averaged", "--out", "/tmp/x"]) == 2
    assert "--model averaged needs its averaging order" in capsys.readouterr().err
    assert main(["export", "--model", "full", "--order", "2", "--out", "/tmp/x"]) == 2
    assert "--model full takes none" in capsys.readouterr().err
    assert main(["export", "--order", "0", "--out", "/tmp/x"]) == 2


def test_export_cli_order(tmp_path) -> None:
    out = tmp_path / "n4"
    assert main(["export", "--order", "4", "--out", str(out)]) == 0
    src = (out / "lieavg_averaged_n4.c").read_text()
    assert "averaged orbit model of order 4" in src
    subprocess.run(["make", "-s"], cwd=out, check=True, capture_output=True)
    res = subprocess.run(["./example", "1.0", "10", "5"], cwd=out, check=True,
                         capture_output=True, text=True)  # fmt: skip
    rows = np.loadtxt(res.stdout.splitlines())
    assert rows.shape == (6, 6) and rows[-1, 0] == 1.0


def test_bundle_dop853_integrator_matches_the_runtime(tmp_path) -> None:
    """The exported adaptive integrator (no Python) gives the runtime's trajectory."""
    from lieavg.runtime.integrate import integrator
    from lieavg.symbolic.model import full_g

    model = full_g()
    setup = example_setup(model)
    out = tmp_path / "bundle"
    export_bundle(model, out, setup)
    subprocess.run(["make", "-s", "integrate"], cwd=out, check=True, capture_output=True)
    t_end = setup["t_end"] * 1.1  # a bit more than one orbit: one crossing of Sigma
    res = subprocess.run(["./integrate", repr(t_end), "1e-12"], cwd=out, check=True,
                         capture_output=True, text=True)  # fmt: skip
    lines = res.stdout.splitlines()
    end = lines[-1].split()
    sigma = np.array([[float(v) for v in ln.split()[1:]] for ln in lines if ln.startswith("sigma")])
    traj = integrator("full_g").run([v for _, v in setup["x0"]], dict(setup["params"]), t_end)
    assert end[0] == "end" and int(end[5]) == 0  # done
    assert int(end[2]) == traj.steps and int(end[4]) == len(traj.records) == len(sigma)
    # the same C at the same steps, compiled apart (-O2 vs the runtime's -O3): at most every
    # step's rounding differs (gamma_4 per step at the state's size)
    bound = _floor(traj.steps, traj.y_end[:7])
    why = "same steps, other build: rounding floor steps x gamma_4 x |y|"
    agree(np.array([float(v) for v in end[6:]]) - traj.y_end[:7], 10 * bound, bound=bound,
          why=why, label="bundle DOP853 y_end vs runtime")  # fmt: skip
    assert len(sigma) >= 1
    agree(sigma - traj.records[:, :8], 10 * max(bound, _floor(traj.steps, traj.records[:, :8])),
          bound=max(bound, _floor(traj.steps, traj.records[:, :8])), why=why,
          label="bundle DOP853 Sigma records vs runtime")  # fmt: skip


def test_bundle_taylor_integrator_matches_the_runtime(tmp_path) -> None:
    """The exported Taylor lane integrator (no Python) gives the runtime's end states."""
    from lieavg.runtime.taylor import DEFAULT_LANES, taylor_integrator
    from lieavg.symbolic.model import full_g

    model = full_g()
    setup = example_setup(model)
    out = tmp_path / "bundle"
    export_bundle(model, out, setup)
    subprocess.run(["make", "-s", "taylor"], cwd=out, check=True, capture_output=True)
    t_end = setup["t_end"] * 0.3
    res = subprocess.run(["./taylor", repr(t_end), "1e-12"], cwd=out, check=True,
                         capture_output=True, text=True)  # fmt: skip
    rows = [ln.split() for ln in res.stdout.splitlines()]
    assert len(rows) == DEFAULT_LANES
    x0 = np.array([v for _, v in setup["x0"]])
    y0s = np.array([np.r_[x0[0] * (k + 1) / DEFAULT_LANES, x0[1:]] for k in range(len(rows))])
    trs = taylor_integrator("full_g").run_batch(y0s, dict(setup["params"]), t_end, rtol=1e-12,
                                                atol=1e-12, threads=1)  # fmt: skip
    for row, tr in zip(rows, trs, strict=True):
        assert row[0] == "end" and int(row[5]) == 0
        assert int(row[3]) == tr.steps
        bound = _floor(tr.steps, tr.y_end[:7])
        agree(np.array([float(v) for v in row[6:]]) - tr.y_end[:7], 10 * bound, bound=bound,
              why="same steps, other build: rounding floor steps x gamma_4 x |y|",
              label="bundle Taylor y_end vs runtime")  # fmt: skip


@pytest.mark.slow  # a fixed-order build takes gcc 16 s; test_taylor's fixed-order test stays fast
def test_bundle_taylor_builds_for_one_order(tmp_path) -> None:
    """The README's fixed-order build: the same steps and end states as the any-order build at
    that order's tolerance, and a clear refusal at another one."""
    from lieavg.symbolic.emit_taylor import order_gain, taylor_order
    from lieavg.symbolic.model import full_g

    model = full_g()
    setup = example_setup(model)
    out = tmp_path / "bundle"
    export_bundle(model, out, setup)
    t_end = repr(setup["t_end"] * 0.3)

    def build_and_run(cflags, tol):
        subprocess.run(["make", "-s", "-B", "taylor", f"CFLAGS=-std=c99 -O2 {cflags}"], cwd=out,
                       check=True, capture_output=True)  # fmt: skip
        return subprocess.run(["./taylor", t_end, tol], cwd=out, capture_output=True, text=True)

    order = taylor_order(1e-3, order_gain(model))  # 8
    assert (
        f"-DLIEAVG_FIXED_ORDER={taylor_order(1e-7, order_gain(model))}"
        in (out / "README.md").read_text()
    )
    anyo = build_and_run("", "1e-3")
    fixed = build_and_run(f"-DLIEAVG_FIXED_ORDER={order}", "1e-3")
    assert anyo.returncode == fixed.returncode == 0
    a = [ln.split() for ln in anyo.stdout.splitlines()]
    b = [ln.split() for ln in fixed.stdout.splitlines()]
    assert [r[:6] for r in a] == [r[:6] for r in b]  # stop reasons, steps, records
    diff = np.array([[float(x) for x in r[6:]] for r in a]) - [[float(x) for x in r[6:]] for r in b]
    steps = max(int(r[3]) for r in a)
    ends = np.array([[float(x) for x in r[6:]] for r in a])
    bound = _floor(steps, ends)
    agree(diff, 10 * bound, bound=bound,
          why="same steps, other build: rounding floor steps x gamma_4 x |y|",
          label="fixed-order Taylor vs any-order")  # fmt: skip
    other = subprocess.run(["./taylor", t_end, "1e-12"], cwd=out, capture_output=True, text=True)
    assert other.returncode == 1 and "LIEAVG_FIXED_ORDER" in other.stderr


def _venv_with_only(packages: tuple[str, ...], root) -> str:
    """A fresh venv (no pip) whose site-packages holds links to ``packages`` alone (their
    folders, ``.libs`` and dist-info from this interpreter's installation): its python."""
    import importlib.util
    import sys
    from pathlib import Path

    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(root)], check=True)
    (site,) = Path(root).glob("lib/python*/site-packages")
    for name in packages:
        spec = importlib.util.find_spec(name)
        here = Path(spec.origin).parent
        for item in here.parent.iterdir():
            if item.name == name or item.name.startswith((f"{name}.libs", f"{name}-")):
                (site / item.name).symlink_to(item)
    return str(Path(root) / "bin" / "python")


def test_casadi_example_runs_with_only_casadi_and_numpy(tmp_path) -> None:
    """The bundle's casadi_example.py, in a venv that has casadi and numpy and nothing else,
    integrates the averaged model from the .casadi Functions and agrees with the C example
    to 1e-10; its bound is RK4's truncation (Richardson) plus CVODES' error."""
    import re

    model = averaged_model(8)
    setup, out, traj = _run_bundle(model, tmp_path)
    (out / "e1.txt").write_text(
        subprocess.run(["./example"], cwd=out, check=True, capture_output=True, text=True).stdout
    )
    twice = [repr(float(traj[-1, 0])), str(2 * setup["n_steps"]), str(setup["n_print"])]
    (out / "e2.txt").write_text(subprocess.run(["./example", *twice], cwd=out, check=True,
                                               capture_output=True, text=True).stdout)  # fmt: skip
    python = _venv_with_only(("casadi", "numpy"), tmp_path / "venv")
    alone = subprocess.run([python, "-I", "-c", "import lieavg"], capture_output=True)
    assert alone.returncode != 0  # the venv does not see lieavg
    proc = subprocess.run([python, "-I", "casadi_example.py", "e1.txt", "e2.txt"], cwd=out,
                          capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    diff, bound = map(float, re.search(r"= (\S+) over .* \(bound (\S+)\)", proc.stdout).groups())
    agree(diff, 1e-10, bound=bound, label="casadi example vs C example",
          why="RK4's truncation (Richardson) plus CVODES' error (a run 10x looser)")  # fmt: skip
