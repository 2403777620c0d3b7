import json
import subprocess
import sys

import pytest
from bounds import agree_rel
from test_constants_tables import SAFETY, TABLES, printed_bound

from lieavg.runtime.cli import main
from lieavg.symbolic.parameters import SailParameters

KEYS = {"alpha_deg", "d_m", "eta", "k11", "k20", "k02", "C", "D", "c1", "c2", "c3", "c4",
        "eps", "T_s", "time_unit_s", "d_min_m", "stable"}  # fmt: skip


def test_constants_json_keys_and_values(capsys):
    assert main(["constants", "--alpha", "45", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= KEYS
    assert out["alpha_deg"] == 45.0 and out["stable"] is True
    # JSON floats round-trip exactly: the bound of Table 2's check (test_constants_tables)
    printed = TABLES[45][0]
    b = printed_bound(SailParameters.from_degrees(45), "c1", printed)
    agree_rel(
        out["c1"],
        printed,
        SAFETY * b,
        bound=b,
        label="c1 (JSON) vs Table 2",
        why="printed digits' half-ulp + 2x formula rounding",
    )


def test_constants_default_to_the_papers_case(capsys):
    assert main(["constants", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["alpha_deg"] == 45.0 and out["case"]["sail"]["m_b"] == 100.0
    assert out["case"]["orbit"] == {"a_km": 9000.0, "e": 0.25, "omega_deg": 0.0, "nu_deg": 0.0,
                                    "lambda0_deg": 0.0}  # fmt: skip


def test_constants_table_is_readable(capsys):
    assert main(["constants", "--alpha", "60", "--d", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "c1" in out and "time_unit_s" in out and "d_min_m" in out


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--alpha", "95"], "(0, 90)"),
        (["--alpha", "45", "--eta", "1.5"], "eta"),
        (["--alpha", "45", "--d", "nan"], "finite"),
        (["--alpha", "abc"], "not a number"),
        (["--case", "/nonexistent/case.toml"], "--case"),
        (["--alpha", "45", "--d", "-5"], "sail.d"),  # below d_min: not helio-stable
    ],
)
def test_constants_bad_input_one_line_exit_2(argv, fragment):
    proc = subprocess.run(
        [sys.executable, "-m", "lieavg.runtime.cli", "constants", *argv],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert fragment in lines[0]
