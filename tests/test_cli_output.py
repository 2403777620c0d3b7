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

    assert main([*AVERAGED, "--gg"]) == 0
    out = _strict(capsys.readouterr().out)
    assert out["A_eff"] is None  # not defined for this run: null, not NaN
    assert "varies along the orbit" in out["A_eff_note"]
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


def test_ctrl_c_during_a_compile_exits_130_with_one_line(tmp_path, cache_without_libraries):
    """Ctrl-C reaches the compiler too (the process group): a compiler stopped by SIGINT is
    the user's interrupt, reported as such (exit 130, one line), not a failed compile with a
    hint about LIEAVG_MARCH."""
    import os
    import shutil

    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        import pytest

        pytest.skip("no C compiler")
    # a compiler that answers --version and is stopped by SIGINT otherwise; the handler is
    # reset first, since a test worker may run with SIGINT ignored, which its children inherit
    fake = tmp_path / "cc"
    fake.write_text(f"#!{sys.executable}\n"
                    "import os, signal, sys\n"
                    f"if sys.argv[1:] == ['--version']: os.execv({gcc!r}, [{gcc!r}, '--version'])\n"
                    "signal.signal(signal.SIGINT, signal.SIG_DFL)\n"
                    "os.kill(os.getpid(), signal.SIGINT)\n")  # fmt: skip
    fake.chmod(0o755)
    # no library, so that the compile runs (the derivations are this run's: not derived again)
    env = dict(os.environ, CC=str(fake), XDG_CACHE_HOME=str(cache_without_libraries))
    proc = subprocess.run([sys.executable, "-m", "lieavg.runtime.cli", "simulate", "--model",
                           "full", "--j", "0", "--years", "0.001"], env=env,
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 130, proc.stderr[-2000:]
    assert proc.stderr.strip() == "lieavg: interrupted"
