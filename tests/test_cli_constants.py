import json
import subprocess
import sys

import pytest

from lieavg.runtime.cli import main

KEYS = {"alpha_deg", "d_m", "eta", "k11", "k20", "k02", "C", "D", "c1", "c2", "c3", "c4",
        "eps", "T_s", "time_unit_s", "d_min_m", "stable"}  # fmt: skip


def test_constants_json_keys_and_values(capsys):
    assert main(["constants", "--alpha", "45", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= KEYS
    assert out["alpha_deg"] == 45.0 and out["stable"] is True
    assert out["c1"] == pytest.approx(7.624959636935995e2, rel=1e-12)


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
        ([], "--alpha"),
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
