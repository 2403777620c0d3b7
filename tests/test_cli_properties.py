"""Property-based: a bad value for any option of any command is refused with exit 2, one
line on stderr naming the option, no traceback, and nothing created in the working folder."""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from lieavg.runtime.cli import main

# each command with the rest of a valid command line; the option under test is appended
BASE = {
    "constants": [],
    "area-factor": ["--order", "2", "--action", "0.01"],
    "simulate": ["--model", "full", "--j", "0", "--years", "0.001"],
    "compare": ["--ics", "1", "--years", "0.001", "--out", "cmp"],
    "export": ["--order", "1", "--out", "bundle"],
    "demo": ["--years", "0.001", "--out", "demo"],
    "reproduce": ["table2", "--out", "rep"],
    "series": [],
    "generate": ["--out", "gen"],
    "case": [],
}
NAN_LIKE = ["nan", "inf", "-inf"]
BAD = {  # option: values that are out of range for every command that takes it
    "--alpha": ["0", "90", "95", "-5", *NAN_LIKE],
    "--eta": ["0", "1", "1.5", "-0.2", *NAN_LIKE],
    "--d": ["1e308", "-1e308", "-4", *NAN_LIKE],
    "--years": ["0", "-1", "1e5", "1e308", *NAN_LIKE],
    "--tol": ["0", "-1", "1", "1e-20", *NAN_LIKE],
    "--order": ["-1", "10000", "2.5"],
    "--j": ["-1", "480", "100000"],
    "--phi0": ["0.9", "-0.9", *NAN_LIKE],
    "--ics": ["0", "481"],
    "--action": ["-0.1", "0.5", *NAN_LIKE],
    "--delta": ["-1", "2", "1e308", *NAN_LIKE],
    "--J": ["-5", "1", *NAN_LIKE],
    "--case": ["/nonexistent/case.toml"],
}
TAKES = {
    "constants": ["--alpha", "--eta", "--d", "--case"],
    "area-factor": ["--alpha", "--eta", "--delta", "--action", "--case"],
    "simulate": ["--alpha", "--eta", "--d", "--years", "--tol", "--order", "--j", "--case"],
    "compare": ["--alpha", "--eta", "--d", "--years", "--tol", "--ics", "--case"],
    "export": ["--alpha", "--eta", "--d", "--order", "--action", "--J", "--case"],
    "demo": ["--alpha", "--years", "--j", "--case"],
    "reproduce": ["--years", "--ics", "--tol"],
    "series": ["--order"],
    "generate": ["--order"],
    "case": ["--case"],
}


def _argv(command: str, option: str, value: str) -> list[str]:
    base = list(BASE[command])
    if command == "case":
        return ["case", "--check", value]
    if option in base:  # replace the valid value the base line gave
        i = base.index(option)
        del base[i : i + 2]
    if option == "--phi0" and "--j" in base:
        i = base.index("--j")
        del base[i : i + 2]
    return [command, *base, f"{option}={value}"]


@st.composite
def bad_lines(draw):
    command = draw(st.sampled_from(sorted(TAKES)))
    option = draw(st.sampled_from(TAKES[command]))
    garbage = st.text(min_size=1, max_size=8).filter(lambda t: not _is_number(t) and "=" not in t)
    value = draw(st.one_of(st.sampled_from(BAD[option]), garbage)) if option != "--case" else \
        BAD[option][0]  # fmt: skip
    return _argv(command, option, value), option


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


@settings(max_examples=80, deadline=None)
@given(bad_lines())
def test_every_bad_value_is_refused_cleanly(line):
    argv, option = line
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        err = io.StringIO()
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                rc = main(argv)
        finally:
            os.chdir(cwd)
        lines = err.getvalue().strip().splitlines()
        assert rc == 2, (argv, err.getvalue())
        assert len(lines) == 1 and "Traceback" not in err.getvalue(), (argv, lines)
        named = option.lstrip("-")
        assert named in lines[0] or option == "--case", (argv, lines[0])
        assert list(Path(tmp).iterdir()) == [], (argv, list(Path(tmp).iterdir()))
