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
