"""The compile cache runs only what this user built: folders writable by others are refused, a
library that does not match its recorded hash is rebuilt, and killed compiles' temporaries are
removed."""

from __future__ import annotations

import os
import time

import pytest

from lieavg.runtime import ccompile

SRC = {"f.c": "int lieavg_f(void);\nint lieavg_f(void) { return 42; }\n"}


def test_a_world_writable_cache_is_refused(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    root = tmp_path / "lieavg"
    root.mkdir(mode=0o700)
    os.chmod(root, 0o777)
    with pytest.raises(ccompile.CompilerError, match="writable by group or others"):
        ccompile.compile_shared(SRC)
    assert not list(root.glob("lib*"))


def test_a_replaced_library_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    lib = ccompile.compile_shared(SRC)
    good = lib.read_bytes()
    lib.write_bytes(b"\x7fELF not what was built")
    assert ccompile.compile_shared(SRC) == lib and lib.read_bytes() == good
    assert ccompile.load(SRC).lieavg_f() == 42


def test_temporaries_of_killed_compiles_are_removed(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    root = tmp_path / "lieavg"
    root.mkdir(mode=0o700)
    partial = root / ".libdeadbeef.so.abc123.tmp"
    partial.write_bytes(b"")
    build = root / "lieavg-cc-old"
    build.mkdir()
    (build / "f.c").write_text("int x;\n")
    fresh = root / ".libfeedface.so.def456.tmp"  # a compile running now: left alone
    fresh.write_bytes(b"")
    old = time.time() - 2 * ccompile.STALE_AFTER_S
    for p in (partial, build):
        os.utime(p, (old, old))
    ccompile.compile_shared(SRC)
    assert not partial.exists() and not build.exists() and fresh.exists()


def test_the_cli_says_why_in_one_line(tmp_path):
    import subprocess
    import sys

    root = tmp_path / "lieavg"
    root.mkdir()
    os.chmod(root, 0o777)
    argv = [sys.executable, "-m", "lieavg.runtime.cli", "simulate", "--model", "full", "--j", "0",
            "--years", "0.001"]  # fmt: skip
    env = os.environ | {"XDG_CACHE_HOME": str(tmp_path)}
    proc = subprocess.run(argv, capture_output=True, text=True, env=env, check=False)
    (line,) = proc.stderr.strip().splitlines()
    assert proc.returncode == 1 and "writable by group or others" in line and "chmod" in line


def test_threads_that_miss_one_library_build_it_once(tmp_path, monkeypatch):
    # an ensemble's threads asking for one model's library on a cold cache: one compiles, the
    # others wait for it (the compiler is slowed so that both ask while it runs)
    import subprocess
    import threading

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    real_run, calls = subprocess.run, []

    def slow_compiler(cmd, *args, **kwargs):
        if "-o" in cmd:  # a build, not the compiler's --version
            calls.append(cmd[0])
            time.sleep(0.5)
        return real_run(cmd, *args, **kwargs)

    monkeypatch.setattr(ccompile.subprocess, "run", slow_compiler)
    libs: list = []
    threads = [threading.Thread(target=lambda: libs.append(ccompile.compile_shared(SRC)))
               for _ in range(3)]  # fmt: skip
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(libs) == 3 and len(set(libs)) == 1 and len(calls) == 1, calls
