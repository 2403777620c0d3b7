import json
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest


def pytest_collection_modifyitems(config, items):
    """Without -m, the tests marked slow are deselected (the README's default suite); any -m
    expression selects by itself, so `-m slow` runs them and `-m "slow or not slow"` lists
    every test. A test named by its node id on the command line runs whatever its marks."""
    if config.getoption("markexpr"):
        return
    named = tuple(a for a in config.args if "::" in a)
    slow = [it for it in items if it.get_closest_marker("slow") and not _named(it, named)]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [it for it in items if it not in slow]


def _named(item, args: tuple[str, ...]) -> bool:
    path = str(item.path)
    for a in args:
        file, _, node = a.partition("::")
        if path.endswith(file.lstrip("./")) and item.nodeid.split("::", 1)[1].startswith(node):
            return True
    return False


@pytest.fixture
def cache_without_libraries(tmp_path):
    """An XDG_CACHE_HOME with no compiled library that shares this run's derivations and
    generated sources: a test of what happens without a library (no compiler, a compile
    interrupted) need not derive the model again."""
    from lieavg.symbolic.derived_cache import cache_root

    home = tmp_path / "xdg"
    own = home / "lieavg"
    own.mkdir(parents=True)
    for part in ("derived", "derived-locks", "sources"):
        (cache_root() / part).mkdir(parents=True, exist_ok=True)
        (own / part).symlink_to(cache_root() / part, target_is_directory=True)
    return home


@pytest.fixture
def cli(capfd, monkeypatch):
    """Run `lieavg ARGV` from folder cwd: (exit code, stdout, stderr). With new_process, as the
    user runs it (`python -m`); otherwise through `main` in this process, its output read at
    the file descriptors (what C code or a child writes too) and any warning written into
    stderr as a new process would print it (pytest would keep it)."""

    def run(argv, cwd, *, new_process=False):
        argv = [str(a) for a in argv]
        if new_process:
            cmd = [sys.executable, "-m", "lieavg.runtime.cli", *argv]
            proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=120,
                                  check=False)  # fmt: skip
            return proc.returncode, proc.stdout, proc.stderr
        from lieavg.runtime.cli import main

        monkeypatch.chdir(cwd)
        capfd.readouterr()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code = main(argv)
        out, err = capfd.readouterr()
        return code, out, err + "".join(f"{w.category.__name__}: {w.message}\n" for w in caught)

    return run


@pytest.fixture
def rng():
    return np.random.default_rng(20191115)


def _audit_parts(path: str) -> list[str]:
    import glob

    return sorted(glob.glob(glob.escape(path) + ".gw*"))


def pytest_sessionstart(session):
    path = os.environ.get("LIEAVG_TOLERANCE_AUDIT")
    if path and not os.environ.get("PYTEST_XDIST_WORKER"):
        for part in _audit_parts(path):  # an earlier run's
            os.remove(part)


def pytest_sessionfinish(session, exitstatus):
    """With LIEAVG_TOLERANCE_AUDIT=FILE, write every `bounds.agree` check to FILE (JSON): each
    xdist worker writes FILE.gwN, and the controller, which finishes last, merges them."""
    path = os.environ.get("LIEAVG_TOLERANCE_AUDIT")
    if not path:
        return
    from bounds import RECORDS

    worker = os.environ.get("PYTEST_XDIST_WORKER")
    if worker:
        with open(f"{path}.{worker}", "w") as fh:
            json.dump(RECORDS, fh)
        return
    records = list(RECORDS)
    for part in _audit_parts(path):
        with open(part) as fh:
            records += json.load(fh)
        os.remove(part)
    with open(path, "w") as fh:
        json.dump(records, fh, indent=1)


@pytest.fixture(scope="module")
def cmake_on_path():
    """FMPy builds with `cmake`: the one pip installed (the test extra) may sit in this
    interpreter's scripts folder without that folder being on PATH."""
    import os
    import shutil
    import sysconfig

    folders = [sysconfig.get_path("scripts"), sysconfig.get_path("scripts", f"{os.name}_user")]
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("PATH", os.pathsep.join([*folders, os.environ.get("PATH", "")]))
        if shutil.which("cmake") is None:
            pytest.skip("cmake is not installed (pip install cmake)")
        yield
