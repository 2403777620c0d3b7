"""What the commands print is for other tools: strict JSON (no NaN or Infinity tokens) and a
quiet exit when the reader stops early (``| head``)."""

import json
import subprocess
import sys

AVERAGED = ["simulate", "--model", "averaged", "--order", "2", "--j", "0", "--years", "0.001",
            "--json"]  # fmt: skip


def _strict(text: str):
    def refuse(token):
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def test_json_output_is_strict_json(capsys):
    from lieavg.runtime.cli import main

    assert main(AVERAGED) == 0
    out = _strict(capsys.readouterr().out)
    assert out["A_eff"] is None  # not defined for this run: null, not NaN
    assert out["final_state"]["x"] == out["final_state"]["x"]


def test_a_reader_that_stops_early_is_not_an_error():
    proc = subprocess.Popen([sys.executable, "-m", "lieavg.runtime.cli", *AVERAGED],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    proc.stdout.close()  # before the command writes: as `head` that has read what it needs
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 0, err
    assert "Traceback" not in err
