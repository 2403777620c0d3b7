"""Ensembles: local threads and a Dask LocalCluster, streamed to a resumable run directory."""

import json

import numpy as np
import pytest

from lieavg.runtime.ensemble import Task, run_ensemble
from lieavg.runtime.errors import UsageError
from lieavg.runtime.rundir import RunDir, code_identity


def _tasks(n=3, years=0.002):
    return [Task(model="full_g", phi0=0.05 * (k + 1), years=years,
                 gravity_gradient=False, key=f"t{k}") for k in range(n)]  # fmt: skip


def test_local_ensemble_writes_one_file_each_and_resumes(tmp_path):
    tasks = _tasks()
    rd = RunDir(tmp_path / "run", {"test": 1})
    ran = run_ensemble(tasks, rd, workers=2)
    assert sorted(ran) == ["t0", "t1", "t2"]
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["identity"] == {"test": 1, "lieavg": code_identity()}
    assert "numpy" in manifest["versions"]
    with np.load(rd.file("t1")) as z:  # readable without lieavg
        assert z["records"].shape[1] == 1 + 7 + 3 + 3
        summary = json.loads(str(z["summary"]))
        assert summary["crossings"] == len(z["records"])
        assert summary["stop_reason"] == "done"
    # resume: nothing left to do; then one file lost is redone alone
    assert run_ensemble(tasks, RunDir(tmp_path / "run", {"test": 1})) == []
    rd.file("t2").unlink()
    assert run_ensemble(tasks, RunDir(tmp_path / "run", {"test": 1})) == ["t2"]
    assert not list((tmp_path / "run").glob(".*tmp"))


@pytest.mark.parametrize("damage", ["truncate", "corrupt", "no checksum"])
def test_a_damaged_trajectory_is_recomputed_on_resume(tmp_path, capsys, damage):
    tasks = _tasks()
    rd = RunDir(tmp_path / "run", {"test": 1})
    run_ensemble(tasks, rd, workers=2)
    good = rd.file("t1").read_bytes()
    with np.load(rd.file("t1")) as z:
        records = z["records"]
    if damage == "truncate":
        rd.file("t1").write_bytes(good[: len(good) // 2])
    elif damage == "corrupt":  # same length, one byte changed inside the arrays
        rd.file("t1").write_bytes(good[:-100] + bytes([good[-100] ^ 0xFF]) + good[-99:])
    else:
        (tmp_path / "run" / "t1.npz.sha256").unlink()
    capsys.readouterr()
    assert run_ensemble(tasks, RunDir(tmp_path / "run", {"test": 1})) == ["t1"]
    err = capsys.readouterr().err
    assert "t1.npz is damaged" in err and "recomputing" in err
    with np.load(rd.file("t1")) as z:  # deterministic: the same numbers again
        assert np.array_equal(z["records"], records)


def test_a_resume_under_other_code_is_refused(tmp_path):
    RunDir(tmp_path / "run", {"a": 1})
    manifest = tmp_path / "run" / "manifest.json"
    body = json.loads(manifest.read_text())
    body["identity"]["lieavg"] = {"version": "0.0.9", "code": "0123456789abcdef"}
    manifest.write_text(json.dumps(body))
    with pytest.raises(UsageError, match="results of lieavg .*0.0.9.* would mix"):
        RunDir(tmp_path / "run", {"a": 1})


def test_run_directory_refuses_a_different_run(tmp_path):
    RunDir(tmp_path / "run", {"a": 1})
    with pytest.raises(UsageError, match="different run"):
        RunDir(tmp_path / "run", {"a": 2})
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "precious.txt").write_text("keep")
    with pytest.raises(UsageError, match="not a lieavg run"):
        RunDir(tmp_path / "other", {"a": 1})


def test_threads_and_serial_agree(tmp_path):
    tasks = _tasks(2)
    a = RunDir(tmp_path / "a", {"x": 1})
    b = RunDir(tmp_path / "b", {"x": 1})
    run_ensemble(tasks, a, workers=2)
    run_ensemble(tasks, b, workers=1)
    for t in tasks:
        with np.load(a.file(t.key)) as za, np.load(b.file(t.key)) as zb:
            assert np.array_equal(za["y_end"], zb["y_end"])


def test_dask_local_cluster_on_loopback(tmp_path):
    distributed = pytest.importorskip("distributed")
    tasks = _tasks(2, years=0.001)
    cluster = distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=2,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
    )
    with cluster:
        rd = RunDir(tmp_path / "dask", {"d": 1})
        ran = run_ensemble(tasks, rd, scheduler=cluster.scheduler_address)
    assert sorted(ran) == ["t0", "t1"]
    local = RunDir(tmp_path / "local", {"d": 1})
    run_ensemble(tasks, local, workers=1)
    for t in tasks:
        with np.load(rd.file(t.key)) as za, np.load(local.file(t.key)) as zb:
            assert np.array_equal(za["records"], zb["records"])
