"""Bad input through the command line: exit 2, one line on stderr naming the option, no
traceback, and nothing created or changed, in a folder that holds a file and a foreign
non-empty folder (as a user's working folder does)."""

from __future__ import annotations

from pathlib import Path

import pytest

FULL = ["simulate", "--model", "full", "--j", "0", "--years", "0.001"]
CASES = [
    # values the derivation or the integrator cannot take
    (["constants", "--alpha", "45", "--d", "1e308"], "--d"),
    (["constants", "--alpha", "45", "--d", "-1e308"], "--d"),  # a negative exponent form
    (
        ["area-factor", "--alpha", "45", "--order", "2", "--action", "0.1", "--delta", "1e308"],
        "--delta",
    ),
    (["simulate", "--model", "full", "--j", "0", "--years", "1e308"], "--years"),
    (["simulate", "--model", "full", "--j", "0", "--years", "1e5"], "--years"),
    (["simulate", "--model", "piecewise", "--phi0", "1e300", "--years", "0.001"], "phi0"),
    (["simulate", "--model", "full", "--phi0", "0.9", "--years", "0.001"], "phi0"),  # not in G
    ([*FULL, "--tol", "-1e-12"], "--tol"),
    (["compare", "--tol", "0", "--out", "new"], "--tol"),
    (["compare", "--tol", "-1", "--out", "new"], "--tol"),
    (["compare", "--tol", "1", "--out", "new"], "--tol"),
    (["compare", "--scheduler", "tcp://127.0.0.1:9", "--out", "new"], "--scheduler"),
    # orders that would not finish
    (["simulate", "--model", "full", "--j", "0", "--order", "10000"], "--order"),
    (["simulate", "--model", "averaged", "--j", "0", "--order", "10000"], "--order"),
    (["generate", "--order", "10000", "--out", "new"], "--order"),
    (["export", "--order", "10000", "--out", "new"], "--order"),
    # silently accepted before
    (["area-factor", "--alpha", "45", "--order", "2", "--action", "0.1", "--eta", "0"], "--eta"),
    (["simulate", "--model", "averaged", "--j", "0", "--order", "0"], "--order"),
    (["export", "--order", "1", "--action", "-5", "--out", "new"], "--action"),
    # the old name, a hidden alias, still parsed; the error names the documented flag
    (["export", "--order", "1", "--J", "-5", "--out", "new"], "--action"),
    ([*FULL, "--out", ""], "--out"),
    (["reproduce", "table2", "--out", ""], "--out"),
    (["reproduce", "table2", "--out", "foreign"], "--out"),
    (["reproduce", "fig8", "--tol", "0", "--out", "new"], "--tol"),
    (["reproduce", "fig8", "--tol", "1", "--out", "new"], "--tol"),
]
FMU = ["export", "--format", "fmu"]
CASES += [  # the FMU export
    (["export", "--format", "zip", "--order", "1", "--out", "m.fmu"], "--format"),
    ([*FMU, "--fmi", "1", "--order", "1", "--out", "m.fmu"], "--fmi"),
    ([*FMU, "--model", "full_x", "--out", "m.fmu"], "--model"),
    ([*FMU, "--model", "full_g", "--out", "theirs.fmu"], "--out"),  # not an earlier export
    ([*FMU, "--model", "full_g", "--out", "a_file.txt"], "--out"),
    ([*FMU, "--model", "full_g", "--out", "foreign"], "--out"),
    ([*FMU, "--model", "full_g", "--out", "/proc/lieavg-x.fmu"], "--out"),
    ([*FMU, "--model", "full_g", "--out", "m.fmu", "--j", "1000"], "--j"),
    ([*FMU, "--model", "full_g", "--out", "m.fmu", "--phi0", "0.9"], "phi0"),  # not in G
    ([*FMU, "--order", "0", "--out", "m.fmu"], "--order"),
    ([*FMU, "--model", "full_g", "--out", "m.fmu", "--J", "0.1"], "--action"),  # the C example's
    (["export", "--order", "1", "--out", "new", "--j", "3"], "--j"),  # the C bundle
    (["export", "--order", "1", "--out", "new", "--binary"], "--binary"),
]
AVG = ["simulate", "--model", "averaged", "--j", "0", "--years", "0.001"]
AF = ["area-factor", "--alpha", "45", "--order", "2", "--action", "0.1"]
CASES += [  # the slow-rate corrections (eps order)
    ([*AVG, "--eps-order", "2"], "--eps-order"),  # without --gg
    ([*AVG, "--gg", "--eps-order", "9"], "--eps-order"),
    ([*FULL, "--gg"], "--gg"),
    ([*FULL, "--eps-order", "1", "--no-gravity-gradient"], "--eps-order"),
    (["compare", "--eps-order", "1", "--out", "new"], "--eps-order"),
    (["series", "--order", "2", "--eps-order", "1"], "--eps-order"),
    ([*AF, "--eps-order", "1"], "--eps-order"),  # delta = 0
    ([*AF, "--delta", "0.01", "--eps-order", "2", "--delta-rates", "1"], "--delta-rates"),
    ([*AF, "--delta", "0.01", "--theta-rates", "1"], "--theta-rates"),  # without --eps-order
    (["export", "--order", "2", "--eps-order", "1", "--out", "new"], "--eps-order"),
    (["generate", "--eps-order", "1", "--out", "new"], "--eps-order"),
    (["generate", "--gg", "--eps-order", "7", "--out", "new"], "--eps-order"),
]
CASES += [  # the resonant form
    ([*AVG, "--resonance", "1:11"], "--resonance"),  # without --gg
    ([*AVG, "--gg", "--resonance", "3:11"], "--resonance"),
    ([*AVG, "--gg", "--resonance", "1-11"], "--resonance"),
    (["compare", "--resonance", "auto", "--out", "new"], "--resonance"),
    (["generate", "--gg", "--resonance", "auto", "--out", "new"], "--resonance"),
    ([*FMU, "--order", "2", "--gg", "--resonance", "1:11", "--out", "m.fmu"], "--resonance"),
]
OUT_COMMANDS = [
    [*FULL],
    ["compare", "--ics", "1", "--years", "0.001"],
    ["reproduce", "table2"],
    ["generate"],
    ["export", "--order", "1"],
    ["demo", "--years", "0.001"],
]
for cmd in OUT_COMMANDS:
    CASES.append(([*cmd, "--out", "a_file.txt"], "--out"))  # an existing file
    CASES.append(([*cmd, "--out", "/proc/lieavg-x"], "--out"))  # not writable
    if cmd[0] not in ("generate", "export", "reproduce"):  # those take --force
        CASES.append(([*cmd, "--out", "foreign"], "--out"))  # a foreign non-empty folder


def _snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None)
            for p in sorted(root.rglob("*"))}  # fmt: skip


# The first case of each command runs as the user runs it, in a new `python -m` process; the
# others call the same `main` in this process (0.3 s of interpreter start and imports less
# each), with any warning counted as a line of stderr, as a new process would print it.
IN_A_PROCESS = {id(argv) for argv in {a[0]: a for a, _ in reversed(CASES)}.values()}


@pytest.mark.parametrize(
    ("argv", "option"), CASES, ids=lambda v: " ".join(v) if isinstance(v, list) else v
)
def test_refused_cleanly(tmp_path, argv, option, cli):
    (tmp_path / "a_file.txt").write_text("a user's file\n")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("not lieavg's\n")
    (tmp_path / "theirs.fmu").write_bytes(b"PK another tool's FMU")
    before = _snapshot(tmp_path)
    code, _, stderr = cli(argv, tmp_path, new_process=id(argv) in IN_A_PROCESS)
    lines = stderr.strip().splitlines()
    assert code == 2, (code, stderr[-2000:])
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    assert option in lines[0], lines[0]
    assert _snapshot(tmp_path) == before


def test_api_errors_name_keywords_and_the_cli_names_flags():
    """One validation layer: the API's errors are in its keywords, the CLI writes its flags."""
    from lieavg.runtime import api
    from lieavg.runtime.cli import in_cli_terms
    from lieavg.runtime.errors import UsageError

    for kw, flag in (({"theta": float("nan")}, "--theta nan"), ({"delta": 2.0}, "--delta 2.0"),
                     ({"J": 9.0}, "--action 9.0")):  # fmt: skip
        with pytest.raises(UsageError) as err:
            api.area_factors(None, 4, **({"J": 0.01} | kw))
        text = str(err.value)
        assert "--" not in text and f"{next(iter(kw))}=" in text
        assert in_cli_terms(text).startswith(flag)
    with pytest.raises(UsageError, match="gg=True and gravity_gradient=False") as err:
        api.make_task(None, "averaged", j=0, gg=True, gravity_gradient=False)
    assert in_cli_terms(str(err.value)) == "--gg and --no-gravity-gradient contradict each other"
