"""The disk cache of derived symbolic results: a hit does not re-derive, a damaged file is
derived again, and the cached model equals the derived one."""

from __future__ import annotations

import json
import subprocess
import sys

from lieavg.symbolic import derived_cache
from lieavg.symbolic.derived_cache import disk_cached

CALLS: list[int] = []


@disk_cached
def _square(n: int) -> int:
    CALLS.append(n)
    return n * n


def _new_process():
    _square.cache_clear()  # what a new process starts with: only the disk


def test_a_hit_does_not_rederive(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    CALLS.clear()
    _new_process()
    assert _square(7) == 49 and CALLS == [7]
    _new_process()
    assert _square(7) == 49 and CALLS == [7]  # from the file
    assert _square(8) == 64 and CALLS == [7, 8]  # another argument, another file
    files = sorted((tmp_path / "lieavg" / "derived").iterdir())
    assert len(files) == 2 and all(f.name.startswith("test_derived_cache._square-") for f in files)


def test_a_damaged_file_is_derived_again(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    CALLS.clear()
    _new_process()
    _square(3)
    (f,) = (tmp_path / "lieavg" / "derived").iterdir()
    f.write_bytes(f.read_bytes()[:2])  # cut short
    _new_process()
    assert _square(3) == 9 and CALLS == [3, 3]
    assert json.loads(f.read_bytes()) == {"t": "int", "v": "9"}  # replaced by a good one


def test_switched_off(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("LIEAVG_DERIVED_CACHE", "0")
    CALLS.clear()
    _new_process()
    _square(2)
    _new_process()
    _square(2)
    assert CALLS == [2, 2] and not (tmp_path / "lieavg").exists()


def test_key_covers_every_symbolic_source_and_sympy():
    # recomputed here from the files on disk: a module left out of the key would differ
    import hashlib
    from importlib.metadata import version
    from pathlib import Path

    import lieavg.symbolic

    h = hashlib.sha256(version("sympy").encode())
    for p in sorted(Path(lieavg.symbolic.__file__).parent.glob("*.py"), key=lambda q: q.name):
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    assert derived_cache.code_hash() == h.hexdigest()


def test_cached_model_is_the_derived_one(tmp_path):
    # a fresh cache: the first process derives and stores; the second must load the same
    # expressions without deriving (the harmonic analysis is made to fail there)
    env = {"XDG_CACHE_HOME": str(tmp_path)}
    derive = (
        "from lieavg.symbolic import model; import sympy; "
        "print(sympy.srepr((model.full_g().rhs, model.full_piecewise().rhs)))"
    )
    load = (
        "import lieavg.symbolic.trig as t\n"
        "def boom(*a, **k): raise AssertionError('re-derived')\n"
        "t.fourier_coefficients = boom\n"
        "import lieavg.symbolic.derivation as d; d.fourier_coefficients = boom\n" + derive
    )
    import os

    first = subprocess.run([sys.executable, "-c", derive], env=os.environ | env,
                           capture_output=True, check=True)  # fmt: skip
    second = subprocess.run([sys.executable, "-c", load], env=os.environ | env,
                            capture_output=True, check=False)  # fmt: skip
    assert second.returncode == 0, second.stderr.decode()
    assert first.stdout == second.stdout  # the same trees, symbols' assumptions included


def test_codec_round_trips_what_the_derivation_produces():
    from lieavg.symbolic import averaged, model
    from lieavg.symbolic.cache_codec import decode, encode

    for value in (model.full_piecewise(), averaged.normalization(4, True)):
        text = json.dumps(encode(value))
        assert decode(json.loads(text)) == value or _same_normalization(decode(json.loads(text)),
                                                                        value)  # fmt: skip


def _same_normalization(a, b) -> bool:
    return a.normal_form == b.normal_form and all(
        x == y for (_, x), (_, y) in zip(a.generators, b.generators, strict=True)
    )


def test_codec_refuses_what_it_does_not_know():
    import pytest

    from lieavg.symbolic.cache_codec import CodecError, decode

    for bad in ({"t": "dc", "cls": "Popen", "v": {}}, {"t": "sp", "f": "Function"},
                {"t": "sp", "f": "__import__", "a": []}, [1, 2], {"t": "exec"}):  # fmt: skip
        with pytest.raises(CodecError):
            decode(bad)


def test_numeric_function_matches_lambdify():
    import math

    import sympy as sp

    from lieavg.symbolic.cache_codec import numeric_function, tree

    x, y = sp.symbols("x y", positive=True)
    e = sp.sqrt(x) * sp.cos(3 * y) - sp.Rational(1, 6) * x**3 / (1 + y**2) + sp.atan2(y, x)
    f, g = numeric_function(tree(e), ("x", "y")), sp.lambdify((x, y), e, "math")
    for v in ((0.3, 0.7), (2.0, -1.1)):
        assert math.isclose(f(*v), g(*v), rel_tol=64 * 2**-53)


def test_a_tree_that_does_not_compile_is_derived_again(tmp_path, monkeypatch):
    # decodes as data, but is not a usable expression: the numeric path must not crash
    import json as _json
    import subprocess as sp_

    env = {"XDG_CACHE_HOME": str(tmp_path)}
    import contextlib
    import os
    import shutil

    # what this session has derived already, but the trees under test, so that the first run
    # derives those alone (other workers' temporaries and stale entries are not copied)
    here, there = derived_cache.cache_root() / "derived", tmp_path / "lieavg" / "derived"
    there.mkdir(parents=True, mode=0o700)
    os.chmod(tmp_path / "lieavg", 0o700)
    if here.is_dir() and derived_cache.enabled():
        for f in here.glob("*.json"):
            if not f.name.startswith("scaling.constant_trees-"):
                with contextlib.suppress(OSError):  # replaced or removed meanwhile
                    shutil.copy(f, there / f.name)
    run = [sys.executable, "-m", "lieavg.runtime.cli", "constants", "--json"]
    first = sp_.run(run, env=os.environ | env, capture_output=True, check=True)
    (f,) = (tmp_path / "lieavg" / "derived").glob("scaling.constant_trees-*.json")
    body = _json.loads(f.read_text())
    body["v"]["c1"] = {"t": "sp", "f": "Symbol", "name": "not_an_argument", "assume": {}}
    f.write_text(_json.dumps(body))
    again = sp_.run(run, env=os.environ | env, capture_output=True, check=False)
    assert again.returncode == 0, again.stderr.decode()
    assert _json.loads(again.stdout)["c1"] == _json.loads(first.stdout)["c1"]


def test_a_group_writable_derived_folder_is_not_used(tmp_path, monkeypatch):
    import os

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    CALLS.clear()
    _new_process()
    _square(4)
    folder = tmp_path / "lieavg" / "derived"
    os.chmod(folder, 0o775)
    _new_process()
    assert _square(4) == 16 and CALLS == [4, 4]  # derived again, the file not read


def test_umask_002_still_makes_private_folders(tmp_path, monkeypatch):
    import os
    import stat

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    old = os.umask(0o002)
    try:
        CALLS.clear()
        _new_process()
        _square(5)
    finally:
        os.umask(old)
    for p in (tmp_path / "cache" / "lieavg", tmp_path / "cache" / "lieavg" / "derived"):
        assert stat.S_IMODE(p.stat().st_mode) == 0o700, p
    _new_process()
    _square(5)
    assert CALLS == [5]  # and the next process reads it


def test_processes_that_miss_together_derive_once(tmp_path):
    # two processes ask for one key on a cold cache at once: one derives, the other waits for
    # its file (the derivation sleeps so that both are in it together without the lock)
    import os
    import textwrap

    child = textwrap.dedent(
        """
        import glob, os, sys, time
        from lieavg.symbolic.derived_cache import disk_cached

        @disk_cached
        def slow_square(n):
            with open(sys.argv[1], "a") as fh:
                fh.write("derived\\n")
            time.sleep(1.0)
            return n * n

        open(sys.argv[2] + ".ready." + str(os.getpid()), "w").close()
        while len(glob.glob(sys.argv[2] + ".ready.*")) < 2:  # both start together
            time.sleep(0.01)
        print(slow_square(12))
        """
    )
    log = tmp_path / "log"
    env = os.environ | {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    argv = [sys.executable, "-c", child, str(log), str(tmp_path / "go")]
    procs = [subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, text=True)
             for _ in range(2)]  # fmt: skip
    outs = [p.communicate(timeout=60)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0] and outs == ["144\n", "144\n"]
    assert log.read_text() == "derived\n"
