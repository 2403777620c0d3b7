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


def test_an_error_has_one_prefix_naming_its_command(capsys):
    """argparse's own errors print as "lieavg simulate: error: ...", once (they printed
    "lieavg: error: lieavg simulate: ...")."""
    from lieavg.runtime.cli import main

    assert main(["simulate", "--model", "full", "--phi0", "nan"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("lieavg simulate: error: argument --phi0") and err.count("error") == 1
    assert main([]) == 2
    assert capsys.readouterr().err.startswith("lieavg: error: the following arguments")


def test_version():
    from lieavg.symbolic import __version__

    out = subprocess.run([sys.executable, "-m", "lieavg.runtime.cli", "--version"],
                         capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert out.strip() == f"lieavg {__version__}"
