"""The studies: order comparison, paper reproduction and the demo, on small spans."""

import csv
import json
import math
import subprocess
import sys

import pytest
from bounds import agree, gamma

from lieavg.runtime.cli import main


def test_compare_orders_improve_with_order_without_gravity_gradient(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "--alpha", "45", "--orders", "1,4,8", "--ics", "3", "--years", "0.01",
            "--no-gravity-gradient", "--out", str(out), "--json"]  # fmt: skip
    assert main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    rows = {r["order"]: r for r in res["orders"]}
    assert set(rows) == {1, 4, 8}
    for key in ("area_factor_error", "max_da", "max_de", "max_dgamma"):
        assert key in rows[1]
    # the area factor error falls with the order; order 8 far below order 1
    assert rows[8]["area_factor_error"] < rows[4]["area_factor_error"]
    assert rows[8]["area_factor_error"] < 1e-3 * rows[1]["area_factor_error"]
    assert rows[8]["max_de"] < rows[1]["max_de"]
    assert "baseline" in res and "max_de" in res["baseline"]
    assert (out / "compare.png").stat().st_size > 1000
    with open(out / "compare.csv") as fh:
        assert len(list(csv.reader(fh))) == 1 + 3 + 2


def test_reproduce_tables_and_cheap_figures(tmp_path):
    out = tmp_path / "rep"
    for what in ("table2", "table3", "fig6", "fig9"):
        assert main(["reproduce", what, "--out", str(out)]) == 0
    with open(out / "table3.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][0] == "quantity" and len(rows) == 7
    # the printed values carry 16 significant digits (relative quantisation <= 5e-15); the
    # closed-form constants cost a few dozen operations (gamma_64)
    bound = 5e-15 + gamma(64)
    for r in rows[1:]:  # lieavg vs printed, both apertures
        agree(
            [float(r[3]), float(r[6])],
            10 * bound,
            bound=bound,
            why="16 printed digits + gamma_64 rounding",
            label=f"table3 {r[0]} vs printed",
        )
    for fig in ("fig6", "fig9"):
        assert (out / f"{fig}.png").stat().st_size > 1000


def test_reproduce_run_figures_small(tmp_path):
    out = tmp_path / "rep"
    argv = ["reproduce", "all", "--out", str(out), "--ics", "2", "--years", "0.003",
            "--alphas", "45,60"]  # fmt: skip
    assert main(argv) == 0
    for fig in ("fig8", "fig10", "fig11"):
        assert (out / f"{fig}.png").stat().st_size > 1000
        assert (out / f"{fig}.csv").stat().st_size > 10
    # resumable: a second call finds every trajectory done
    runs = list(out.glob("runs-*/*.npz"))
    assert runs
    mtimes = {p: p.stat().st_mtime_ns for p in runs}
    # where the time went, item by item: the runs counted once, each part within its whole
    first = json.loads((out / "timings.json").read_text())
    items = first["items"]
    assert set(items) == {"table2", "table3", "fig6", "fig8", "fig9", "fig10", "fig11"}
    assert sum(r["trajectories"] for r in items.values()) == len(runs)
    for r in items.values():
        parts = r["integrator_s"] + r["analysis_s"] + r["write_s"] + r["singles_s"]
        assert 0 <= parts <= r["ensemble_s"] + 1e-6 and r["ensemble_s"] <= r["wall_s"] + 1e-6
    assert first["wall_s"] >= sum(r["wall_s"] for r in items.values()) - 1e-6
    assert main(argv) == 0
    assert all(p.stat().st_mtime_ns == m for p, m in mtimes.items())
    again = json.loads((out / "timings.json").read_text())  # nothing was rerun
    assert sum(r["trajectories"] for r in again["items"].values()) == 0


def test_demo_small(tmp_path, capsys):
    assert main(["demo", "--years", "0.002", "--out", str(tmp_path / "d")]) == 0
    text = capsys.readouterr().out
    assert "order 8" in text and "order 1" in text
    res = json.loads((tmp_path / "d" / "demo.json").read_text())
    by = {r["row"]: r for r in res["rows"]}
    err1 = abs(by["order 1"]["A_eff"] - res["measured"]["A_eff"])
    err8 = abs(by["order 8"]["A_eff"] - res["measured"]["A_eff"])
    assert err1 > 1e-6  # order 1 is measurably off, so the check below can fail
    # bound: the order-8 series' truncation at the run's J (next term, order 9 - order 8), the
    # averaged J's (the same next term in J through dA/dJ ~ A / J) and the full run's own
    # error (against itself at tol / 100, plus its rounding floor)
    from lieavg.runtime.ensemble import Task
    from lieavg.runtime.simulate import simulate
    from lieavg.symbolic import averaged
    from lieavg.symbolic.parameters import SailParameters

    full = res["full"]
    alpha, eta = math.radians(45), SailParameters.from_degrees(45).eta
    J = by["order 8"]["J"]
    a8 = averaged.area_factors_numeric(J, alpha, eta, 8)[0]
    a9 = averaged.area_factors_numeric(J, alpha, eta, 9)[0]
    tight, _ = simulate(Task(model="full_g", phi0=full["phi0"], years=0.002,
                             order=8, gravity_gradient=False, tol=1e-14))  # fmt: skip
    e_run = abs(full["A_eff_star_periods"] - tight["A_eff_star_periods"])
    bound = 2 * abs(a9 - a8) + e_run + tight["steps"] * gamma(4) * abs(a8)
    agree(err8, 10 * bound, bound=bound, why="series next term (A and J) + run vs tol/100 run",
          label="demo order-8 A_eff vs measured")  # fmt: skip
    assert (tmp_path / "d" / "demo.png").exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--model", "full", "--alpha", "45", "--j", "480"],
        ["simulate", "--model", "full", "--alpha", "45", "--phi0", "1.0"],
        ["simulate", "--model", "full", "--alpha", "95", "--j", "0"],
        ["simulate", "--model", "full", "--alpha", "45", "--j", "0", "--years", "-1"],
        ["compare", "--alpha", "45", "--orders", "0,2"],
        ["compare", "--alpha", "45", "--ics", "0"],
        ["reproduce", "fig12", "--out", "x"],
        ["reproduce", "fig8", "--out", "x", "--alphas", "100"],
    ],
)
def test_bad_input_exits_2_with_one_line(argv, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "lieavg.runtime.cli", *argv],
                          capture_output=True, text=True, cwd=tmp_path, check=False)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "x").exists()
