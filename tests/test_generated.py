"""The committed generated/ folder: up to date, deterministic, and its C and CasADi agree."""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shutil
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from lieavg.runtime.ccompile import compile_shared
from lieavg.runtime.cli import main
from lieavg.runtime.commands.generate import DEFAULT_ORDERS, default_out

GEN = default_out()
MANIFEST = json.loads((GEN / "manifest.json").read_text())
D = ctypes.POINTER(ctypes.c_double)


def test_manifest_lists_every_model_and_hash() -> None:
    names = {"full_g", "full_piecewise"} | {f"averaged_n{n}" for n in DEFAULT_ORDERS}
    assert set(MANIFEST["models"]) == names
    for rel, digest in MANIFEST["files"].items():
        assert hashlib.sha256((GEN / rel).read_bytes()).hexdigest() == digest, rel
    for name, entry in MANIFEST["models"].items():
        src = (GEN / "c" / f"lieavg_{name}.c").read_text()
        assert f"Input hash: sha256:{entry['input_hash']}" in src.splitlines()[1]


@pytest.mark.slow  # a whole regeneration in a subprocess; .ci/run also runs generate --check
def test_check_is_clean_under_another_hash_seed() -> None:
    # A fresh process with a different hash seed regenerates byte-identical files.
    env = dict(os.environ, PYTHONHASHSEED="12345")
    proc = subprocess.run(
        [sys.executable, "-m", "lieavg.runtime.cli", "generate", "--check"],
        capture_output=True, text=True, env=env, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "up to date" in proc.stdout


def test_check_lists_differences(tmp_path, capsys) -> None:
    out = tmp_path / "gen"
    shutil.copytree(GEN, out)
    (out / "c" / "lieavg_full_g.c").write_text("/* edited */\n")
    (out / "casadi" / "averaged_n2_rhs.casadi").unlink()
    (out / "c" / "stray.c").write_text("int x;\n")
    rc = main(["generate", "--check", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 1
    assert "changed: c/lieavg_full_g.c" in text
    assert "missing: casadi/averaged_n2_rhs.casadi" in text
    assert "extra: c/stray.c" in text
    assert text.count("\n  ") == 3


def test_generate_writes_safely(tmp_path, capsys) -> None:
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    assert main(["generate", "--order", "1", "--backend", "c", "--out", str(foreign)]) == 2
    assert "--force" in capsys.readouterr().err
    out = tmp_path / "g"
    assert main(["generate", "--order", "2", "--backend", "c", "--out", str(out)]) == 0
    assert sorted(p.name for p in (out / "c").iterdir())[:2] == [
        "lieavg_averaged_n2.c",
        "lieavg_averaged_n2.h",
    ]
    assert not (out / "casadi").exists()
    # a previous lieavg output may be overwritten; files no longer produced are removed
    assert main(["generate", "--order", "1", "--backend", "c", "--out", str(out)]) == 0
    names = {p.name for p in (out / "c").iterdir()}
    assert "lieavg_averaged_n1.c" in names and "lieavg_averaged_n2.c" not in names
    assert not any(p.name.endswith(".tmp") for p in out.rglob("*"))
    assert main(["generate", "--order", "0", "--out", str(out)]) == 2


def _sample(n_states: int, param_names: list[str], n: int, seed: int):
    rng = np.random.default_rng(seed)
    ranges = {
        "alpha": (0.2, 1.5), "eta": (0, 1), "eps": (0.01, 0.3), "c2": (0, 3), "c3": (0, 1e-2),
        "c4": (0, 0.1), "nsun": (0, 0.1), "k20_k11": (-1, 1), "k02_k11": (-1, 1), "J": (0, 0.5),
    }  # fmt: skip
    p = np.column_stack([rng.uniform(*ranges[k], n) for k in param_names])
    r, th = rng.uniform(0.5, 3, n), rng.uniform(-np.pi, np.pi, n)
    orbit = [r * np.cos(th), r * np.sin(th), rng.uniform(-1.5, 1.5, n),
             rng.uniform(-1.5, 1.5, n), rng.uniform(-np.pi, np.pi, n)]  # fmt: skip
    if n_states == 7:
        att = [p[:, 0] * rng.uniform(-0.99, 0.99, n), rng.uniform(-1, 1, n)]
        if "k20_k11" in param_names:
            att[0] = rng.uniform(-np.pi, np.pi, n)
        orbit = att + orbit
    return np.column_stack(orbit), p


@pytest.mark.parametrize("name", sorted(MANIFEST["models"]))
def test_committed_c_matches_committed_casadi(name: str) -> None:
    from lieavg.symbolic.codegen_common import rounding_scale
    from lieavg.symbolic.emit_c import jacobian

    entry = MANIFEST["models"][name]
    n = len(entry["states"])
    lib = ctypes.CDLL(str(compile_shared({
        f"lieavg_{name}.c": (GEN / "c" / f"lieavg_{name}.c").read_text(),
        f"lieavg_{name}.h": (GEN / "c" / f"lieavg_{name}.h").read_text(),
    })))  # fmt: skip
    assert ctypes.c_int.in_dll(lib, f"lieavg_{name}_n_states").value == n
    assert ctypes.c_int.in_dll(lib, f"lieavg_{name}_n_params").value == len(entry["params"])
    f_rhs = ca.Function.load(str(GEN / "casadi" / f"{name}_rhs.casadi"))
    f_jac = ca.Function.load(str(GEN / "casadi" / f"{name}_jac.casadi"))
    xs, p = _sample(n, entry["params"], 200, seed=len(name))
    # the rounding scale of the model as SymPy writes it (see test_emit_c)
    import sympy as sp

    from lieavg.symbolic.averaged_model import averaged_model
    from lieavg.symbolic.model import MODELS

    model = MODELS[name]() if name in MODELS else averaged_model(int(name.split("_n")[1]))
    scale = sp.lambdify([model.states, model.params],
                        [rounding_scale(e) for e in model.rhs] +
                        [rounding_scale(e) for e in jacobian(model.rhs, model.states)])  # fmt: skip
    rhs, jac = getattr(lib, f"lieavg_{name}_rhs"), getattr(lib, f"lieavg_{name}_jac")
    from bounds import agree, rounding_bound, scaled_error
    from test_emit_c import SLACK

    b = rounding_bound(list(model.rhs) + list(jacobian(model.rhs, model.states)))
    worst = 0.0
    for i in range(len(xs)):
        xi, pi = np.ascontiguousarray(xs[i]), np.ascontiguousarray(p[i])
        out, J = np.zeros(n), np.zeros(n * n)
        rhs(ctypes.c_double(0), xi.ctypes.data_as(D), pi.ctypes.data_as(D), out.ctypes.data_as(D))
        jac(ctypes.c_double(0), xi.ctypes.data_as(D), pi.ctypes.data_as(D), J.ctypes.data_as(D))
        ref = np.array(
            f_rhs(0, xi, pi)[0].full() if f_rhs.n_out() > 1 else f_rhs(0, xi, pi).full()
        ).ravel()
        ref_j = np.array(f_jac(0, xi, pi).full()).ravel()  # row-major from a dense DM
        s = np.array(scale(xi, pi), dtype=float)
        r = scaled_error(np.concatenate([out, J]), np.concatenate([ref, ref_j]), s)
        worst = max(worst, float(np.max(r)))
    agree(
        worst,
        SLACK * b,
        bound=b,
        label="committed C vs CasADi / rounding scale",
        why="2 gamma_d x first-order rounding scale",
    )


def test_the_golden_integrators_are_what_the_runtime_compiles() -> None:
    """generated/integrators/ holds full_g's DOP853 unit and 8-lane Taylor integrator, byte for
    byte the sources the runtime compiles (its identity-keyed source cache included)."""
    from lieavg.runtime.source_cache import source_of
    from lieavg.runtime.taylor import DEFAULT_LANES
    from lieavg.symbolic.registry import model_key

    key = model_key("full_g")
    ((name, text),) = source_of(key).sources.items()
    assert (GEN / "integrators" / name).read_text() == text
    from lieavg.symbolic.emit_taylor import taylor_source
    from lieavg.symbolic.model import full_g

    (taylor_text,) = taylor_source(
        full_g(), lanes=DEFAULT_LANES, with_coeffs=False
    ).sources.values()
    assert (GEN / "integrators" / "lieavg_full_g_taylor.c").read_text() == taylor_text
