"""The worked systems of examples/, each against its exact result."""

from __future__ import annotations

import json
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _example(name: str) -> dict:
    return runpy.run_path(str(ROOT / "examples" / f"{name}.py"), run_name="example")


def test_the_pendulum_example_against_the_elliptic_integral():
    result = _example("pendulum")["run"](order=20)
    for row in result["rows"]:
        # order 20: below 1e-12 up to 1 rad; 1.5 rad is J/J_separatrix = 0.4, measured 1.4e-11
        tol = 1e-12 if row["amplitude_rad"] <= 1.0 else 1e-9
        assert row["omega_series"] == pytest.approx(row["omega_exact"], rel=tol)


def test_the_variable_inertia_example_within_its_bound(tmp_path):
    out = tmp_path / "r.json"
    subprocess.run([sys.executable, str(ROOT / "examples" / "variable_inertia.py"), "--out",
                    str(out)], check=True, capture_output=True)  # fmt: skip
    r = json.loads(out.read_text())
    # the integration's share: steps x tol x |E| (DOP853 at 1e-11)
    margin = r["full_steps"] * 1e-11 * abs(r["E_full_end"])
    assert r["max_difference"] <= r["first_order_bound"] + margin
    assert r["E_full_end"] > 1e3 * r["first_order_bound"]


def test_the_forced_pendulum_example_follows_the_full_run():
    """The example's resonant model (auto picks 1:1) gives the libration of the full run's mean
    action within 1 % in amplitude and period (order 4, 300 periods); the non-resonant model
    has none."""
    result = _example("forced_pendulum")["run"](order=4, periods=300)
    res, non = result["runs"]["resonant 1:1"], result["runs"]["nonresonant"]
    assert res["libration_averaged"] == pytest.approx(res["libration_full"], rel=0.01)
    assert res["period_averaged"] == pytest.approx(res["period_full"], rel=0.01)
    assert non["libration_averaged"] == 0.0 and non["libration_full"] > 0.1
