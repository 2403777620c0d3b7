import json
import os
import warnings

import numpy as np
import pytest


def pytest_collection_modifyitems(config, items):
    """Without -m, the tests marked slow are deselected (the README's default suite); any -m
    expression selects by itself, so `-m slow` runs them and `-m "slow or not slow"` lists
    every test."""
    if config.getoption("markexpr"):
        return
    slow = [it for it in items if it.get_closest_marker("slow")]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [it for it in items if not it.get_closest_marker("slow")]


@pytest.fixture
def cli_in_process(capsys, monkeypatch):
    """Run `lieavg ARGV` in this process from folder cwd: (exit code, stdout, stderr), with any
    warning written into stderr as a new process would print it (pytest would keep it)."""

    def run(argv, cwd):
        from lieavg.runtime.cli import main

        monkeypatch.chdir(cwd)
        capsys.readouterr()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        return code, out, err + "".join(f"{w.category.__name__}: {w.message}\n" for w in caught)

    return run


@pytest.fixture
def rng():
    return np.random.default_rng(20191115)


def pytest_sessionfinish(session, exitstatus):
    """With LIEAVG_TOLERANCE_AUDIT=FILE, write every `bounds.agree` check to FILE (JSON)."""
    path = os.environ.get("LIEAVG_TOLERANCE_AUDIT")
    if path:
        from bounds import RECORDS

        with open(path, "w") as fh:
            json.dump(RECORDS, fh, indent=1)
