"""One command line: one flag name per thing across commands, the old names as hidden aliases,
help defaults from the code, angle units in every angle flag, --force where a folder would be
refused; progress bars on a terminal only; explicit keywords in the public API."""

from __future__ import annotations

import argparse
import inspect
import io
import json
import math

import numpy as np
import pytest

import lieavg
from lieavg.runtime.cli import build_parser, main


def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _visible(p: argparse.ArgumentParser):
    return [a for a in p._actions if a.option_strings and a.help != argparse.SUPPRESS
            and a.dest != "help"]  # fmt: skip


def _shown(v) -> str:
    if isinstance(v, list):
        return ",".join(f"{x:g}" if isinstance(x, float) else str(x) for x in v)
    return f"{v:g}" if isinstance(v, float) else str(v)


def test_one_flag_name_per_setting_across_commands():
    names: dict[str, set] = {}
    for p in _commands().values():
        for a in _visible(p):
            names.setdefault(a.dest, set()).add(tuple(a.option_strings))
    assert {d: v for d, v in names.items() if len(v) > 1} == {}


def test_every_stated_default_is_the_default():
    """A help line that states a default states the parser's own (rendered from the code)."""
    wrong = []
    for cmd, p in _commands().items():
        for a in _visible(p):
            if a.default is None or a.default is False:
                continue
            text = a.help % {"default": a.default}
            if f"default: {_shown(a.default)}" not in text:
                wrong.append((cmd, a.option_strings, a.default, text))
    assert wrong == []


def test_angle_flags_state_their_unit():
    for cmd, p in _commands().items():
        for a in _visible(p):
            if a.dest in {"phi0", "theta", "alpha", "phi0_deg", "theta_deg"}:
                assert "[rad]" in a.help or "[deg]" in a.help, (cmd, a.option_strings)


@pytest.mark.parametrize(
    "argv, hint",
    [(["simulate", "--model", "full", "--phi0", "30"], "--phi0-deg"),
     (["area-factor", "--order", "2", "--action", "0.1", "--theta", "45"], "--theta-deg"),
     (["export", "--model", "full", "--format", "fmu", "--out", "x.fmu", "--phi0", "-7"],
      "--phi0-deg")],
)  # fmt: skip
def test_a_radian_flag_refuses_degrees(argv, hint, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "more than 2 pi" in err and hint in err and len(err.splitlines()) == 1


def test_degree_flags_mean_the_same_angle():
    from lieavg.runtime.commands import area_factor, simulate
    from lieavg.runtime.commands._common import attitude_from_args

    p = _commands()
    args = p["simulate"].parse_args(["--model", "full", "--phi0-deg", "20"])
    assert attitude_from_args(args) == math.radians(20)
    assert simulate.task_from_args(args).phi0 == math.radians(20)
    args = p["area-factor"].parse_args(["--order", "1", "--action", "0.1", "--theta-deg", "90"])
    assert area_factor.theta_from_args(args) == math.pi / 2


def test_old_names_are_hidden_aliases():
    p = _commands()["export"]
    old = p.parse_args(["--order", "2", "--J", "0.1", "--out", "b"])
    new = p.parse_args(["--order", "2", "--action", "0.1", "--out", "b"])
    assert old.J == new.J == 0.1
    assert "--J" not in p.format_help() and "--action" in p.format_help()
    assert p.parse_args(["--model", "full_g", "--out", "b"]).model == \
        p.parse_args(["--model", "full", "--out", "b"]).model == "full_g"  # fmt: skip
    assert p.parse_args(["--model", "piecewise", "--out", "b"]).model == "full_piecewise"


def test_force_replaces_another_run_and_keeps_other_files(tmp_path):
    from lieavg.runtime.errors import UsageError
    from lieavg.runtime.rundir import RunDir

    first = RunDir(tmp_path, {"case": "one"})
    first.save("a", {"x": np.zeros(2)}, {"k": 1})
    (tmp_path / "notes.txt").write_text("a user's file")
    with pytest.raises(UsageError, match="holds a different run"):
        RunDir(tmp_path, {"case": "two"})
    again = RunDir(tmp_path, {"case": "two"}, force=True)
    assert not again.done("a") and (tmp_path / "notes.txt").read_text() == "a user's file"
    identity = json.loads((tmp_path / "manifest.json").read_text())["identity"]
    assert identity["case"] == "two"
    assert RunDir(tmp_path, {"case": "two"}, force=True).path == tmp_path  # its own: kept


def test_compare_takes_force(tmp_path):
    from lieavg.runtime import validate
    from lieavg.runtime.errors import UsageError

    (tmp_path / "notes.txt").write_text("x")
    assert _commands()["compare"].parse_args(["--out", str(tmp_path), "--force"]).force
    with pytest.raises(UsageError, match="pass --force"):
        validate.out_folder(tmp_path, marker="runs-*/manifest.json", force=False)
    assert validate.out_folder(tmp_path, marker="runs-*/manifest.json", force=True) == tmp_path


def test_a_refused_out_folder_is_refused_before_the_run_and_untouched(tmp_path, capsys):
    """simulate --out into another run's folder: refused by `RunDir.check` before the run,
    which writes nothing; with --force the run replaces it."""
    from lieavg.runtime.rundir import RunDir

    RunDir(tmp_path, {"other": "run"})
    before = (tmp_path / "manifest.json").read_bytes()
    argv = ["simulate", "--model", "full", "--j", "1", "--years", "1e-4", "--out", str(tmp_path)]
    assert main(argv) == 2
    assert "holds a different run" in capsys.readouterr().err
    assert (tmp_path / "manifest.json").read_bytes() == before
    assert main([*argv, "--force", "--json"]) == 0
    capsys.readouterr()
    assert RunDir.check(tmp_path, {"other": "run"}, force=True) == "replace"
    assert len(list(tmp_path.glob("*.npz"))) == 1


def test_progress_reaches_a_callback_and_a_terminal_only():
    from lieavg.symbolic import lie, model, progress
    from lieavg.symbolic.symbols import delta

    seen = []
    H = model.fast_hamiltonian_g().subs(delta, 0)
    with progress.reporting(lambda stage, done, total: seen.append((stage, done, total))):
        lie.normalize(H, 3)
    assert seen[-1] == ("normal form (order)", 3.0, 3.0)
    assert all(s == "normal form (order)" and d <= t for s, d, t in seen)

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    import sys

    for setting, shown in ((None, True), (False, False), (True, True)):
        out = Terminal()
        old, sys.stderr = sys.stderr, out
        try:
            with progress.reporting(setting):
                progress.report("stage x", 1, 4)
        finally:
            sys.stderr = old
        assert ("stage x" in out.getvalue()) is shown, setting
    with pytest.raises(TypeError, match="progress must be"):
        lieavg.simulate(model="full", j=1, years=1e-4, progress="yes")


def test_an_ensemble_reports_its_trajectories(tmp_path):
    from lieavg.runtime.ensemble import Task, run_ensemble
    from lieavg.runtime.rundir import RunDir
    from lieavg.symbolic import progress

    tasks = [Task(model="full_g", phi0=0.1 * k, years=1e-4, key=f"t{k}") for k in (1, 2)]
    seen = []
    with progress.reporting(lambda *a: seen.append(a)):
        run_ensemble(tasks, RunDir(tmp_path, {"t": 1}), label="runs")
    assert seen[0] == ("runs", 0.0, 2.0) and seen[-1] == ("runs", 2.0, 2.0)


def test_quiet_is_a_flag_of_every_command():
    for cmd, p in _commands().items():
        assert "--quiet" in p.format_help(), cmd


def test_public_functions_spell_out_their_keywords():
    """help() and completion show every keyword: no **kwargs in the API (System's frequency
    and average take the user's own symbols' values as keywords, by design)."""
    for fn in (lieavg.simulate, lieavg.compare, lieavg.area_factors, lieavg.System.simulate,
               lieavg.System.export, lieavg.System.averaged):  # fmt: skip
        params = inspect.signature(fn).parameters.values()
        assert not [p for p in params if p.kind is p.VAR_KEYWORD], fn.__name__
        assert fn.__doc__ and len(fn.__doc__) > 80, fn.__name__
    doc = lieavg.simulate.__doc__
    for kw in inspect.signature(lieavg.simulate).parameters:
        assert kw in doc, kw


def test_a_system_result_has_tables_with_its_units():
    import sympy as sp

    q, p, w = sp.symbols("q p w")
    S = lieavg.System(fast=(q, p), hamiltonian=p**2 / 2 + w * (1 - sp.cos(q)),
                      parameters={w: 1.0}, units={q: "rad", "t": "s"}, name="pend")  # fmt: skip
    ts = np.linspace(0.0, 5.0, 6)
    r = S.simulate("full", initial={"q": 0.3, "p": 0.0}, t_end=5.0, t_eval=ts)
    df = r.to_dataframe()
    assert list(df.columns) == ["t", "q", "p"] and df.attrs["units"]["q"] == "rad"
    np.testing.assert_array_equal(df["q"].to_numpy(), r.states[:, 0])
    pytest.importorskip("xarray")
    ds = r.to_xarray()
    assert ds["q"].attrs["units"] == "rad" and "units" not in ds["p"].attrs
    with pytest.raises(lieavg.SystemDefinitionError, match="units"):
        lieavg.System(fast=(q, p), hamiltonian=p**2 / 2 + q**2 / 2, units={"z": "m"})
