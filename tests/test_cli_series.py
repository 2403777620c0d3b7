"""The ``series`` and ``area-factor`` subcommands: JSON contents and error handling."""

from __future__ import annotations

import json
import math

import pytest
import sympy as sp
from bounds import U, agree_rel, gamma
from test_averaged import PENDULUM_ACTION_BOUND

from lieavg.runtime.cli import main
from lieavg.symbolic import averaged as av
from lieavg.symbolic.symbols import delta, theta


def run_json(capsys, *argv: str) -> dict:
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_series_json(capsys):
    out = run_json(capsys, "series", "--order", "3", "--json")
    assert out["order"] == 3 and out["seconds"] >= 0
    nf = {e["power"]: e for e in out["normal_form"]}
    assert sorted(nf) == [0, 1, 2, 3, 4]
    assert nf[1]["exact"] == "sqrt(2)" and nf[2]["exact"] == "-1/4"
    assert nf[3]["exact"] == "-sqrt(2)/32"
    # "value" and float("exact") each round the exact number once (JSON round-trips)
    entries = out["normal_form"] + out["frequency"]
    agree_rel(
        [e["value"] for e in entries],
        [float(sp.sympify(e["exact"])) for e in entries],
        2 * gamma(2),
        bound=gamma(2),
        label="value vs exact",
        why="gamma_2: 2 roundings",
    )
    fr = {e["power"]: e["value"] for e in out["frequency"]}
    agree_rel(
        fr[0],
        math.sqrt(2),
        2 * gamma(2),
        bound=gamma(2),
        label="omega_0 vs sqrt 2",
        why="gamma_2: 2 roundings",
    )
    assert fr[1] == -0.5


def test_series_gg_json(capsys):
    out = run_json(capsys, "series", "--order", "2", "--gg", "--json")
    b0 = next(e for e in out["normal_form"] if e["power"] == 0)
    assert b0["value"] is None
    assert {s.name for s in sp.sympify(b0["exact"]).free_symbols} == {"delta", "theta"}
    # read back with the project's symbols (their assumptions matter to SymPy)
    expr = sp.sympify(b0["exact"], locals={"delta": delta, "theta": theta})
    ref = av.normal_form_coefficients(2, gg=True)[0]
    assert sp.simplify(expr - ref) == 0
    b2 = next(e for e in out["normal_form"] if e["power"] == 2)
    assert b2["value"] == -0.25  # no delta left at this grade with weight 1, order 2


def test_series_text(capsys):
    assert main(["series", "--order", "1"]) == 0
    text = capsys.readouterr().out
    assert "K~(J)" in text and "sqrt(2)" in text


def test_area_factor_json(capsys):
    out = run_json(
        capsys, "area-factor", "--alpha", "45", "--order", "8", "--action", "0.1", "--json"
    )
    a = math.radians(45)
    Ae, Ap, om = av.area_factors_numeric(0.1, a, 0.8, 8)
    assert out["A_eff"] == Ae and out["A_perp"] == 0.0 and out["omega"] == om
    assert out["A_eff_paper"] == av.area_factor_paper(0.1, a, 0.8)  # the same evaluation
    assert abs(out["A_eff"] - out["A_eff_paper"]) > 1e-4


def test_area_factor_with_gravity_gradient(capsys):
    out = run_json(
        capsys, "area-factor", "--alpha", "40", "--order", "6", "--action", "0.05",
        "--eta", "0.9", "--delta", "0.001", "--theta", "0.6", "--json",
    )  # fmt: skip
    assert out["A_perp"] != 0.0
    Ae, Ap, om = av.area_factors_numeric(0.05, math.radians(40), 0.9, 6, 0.001, 0.6)
    assert (out["A_eff"], out["A_perp"], out["omega"]) == (Ae, Ap, om)


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["series", "--order", "-1"], "negative"),
        (["series", "--order", "x"], "not an integer"),
        (["series", "--order", "2", "--gg", "--delta-weight", "1/2"], "> 1/2"),
        (["series", "--order", "100000"], "too large"),
        (["area-factor", "--alpha", "95", "--order", "2", "--action", "0.1"], "(0, 90)"),
        (["area-factor", "--alpha", "0", "--order", "2", "--action", "0.1"], "(0, 90)"),
        (["area-factor", "--alpha", "45", "--order", "2", "--action", "0.5"], "libration domain"),
        (["area-factor", "--alpha", "45", "--order", "2", "--action", "-0.1"], "libration"),
        (["area-factor", "--alpha", "45", "--order", "-3", "--action", "0.1"], "negative"),
        (["area-factor", "--alpha", "45", "--order", "2", "--action", "nan"], "finite"),
        (
            ["area-factor", "--alpha", "45", "--order", "2", "--action", "0.1", "--eta", "2"],
            "sail.eta",
        ),
        (
            ["area-factor", "--alpha", "45", "--order", "2", "--action", "0.1", "--delta", "-1"],
            "--delta",
        ),
    ],
)
def test_bad_input_exit_2(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_libration_limit_is_the_orbit_reaching_alpha():
    a = math.radians(30)
    jmax = av.libration_action_limit(a)
    assert jmax == av.pendulum_action(a)  # alpha < pi/2 - 1e-12: the same evaluation
    # the mean action of the turning point phi = alpha is that limit: to pendulum_action's
    # rounding (PENDULUM_ACTION_BOUND), the map's next order and its rounding (gamma_2N: N terms,
    # magnitudes summing to ~J)
    jm = av.mean_action(a, 0.0, 20)
    b = PENDULUM_ACTION_BOUND + abs(av.mean_action(a, 0.0, 21) / jm - 1) + gamma(40) + U
    agree_rel(
        jm,
        jmax,
        10 * b,
        bound=b,
        label="J of (alpha, 0) vs pendulum action",
        why="pendulum action's rounding + next order + rounding",
    )
