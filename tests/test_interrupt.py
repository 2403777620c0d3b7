"""SIGINT during an ensemble keeps every finished trajectory. Each case runs in a child
process (a SIGINT inside pytest's own process would stop the session) that sends itself
the signal while work is in flight, then reports what was computed and what was saved."""

import json
import subprocess
import sys
import textwrap

CHILD = textwrap.dedent(
    """
    import json, os, signal, sys, threading, time
    from lieavg.runtime import ensemble
    from lieavg.runtime.ensemble import Task, run_ensemble
    from lieavg.runtime.rundir import RunDir

    mode, out, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
    computed, lock = [], threading.Lock()
    real_task, real_batch = ensemble.run_task, ensemble.run_batch

    def run_task(task):  # the signal arrives while other workers are still integrating
        if task.key != "t0":
            time.sleep(0.5)  # the others are slower, so some are still queued at the signal
        result = real_task(task)
        with lock:
            computed.append(task.key)
        if task.key == "t0":
            os.kill(os.getpid(), signal.SIGINT)
        return result

    def run_batch(batch):  # the signal arrives during the (uninterruptible) lane call
        if batch[0].key == "t0":
            os.kill(os.getpid(), signal.SIGINT)
        result = real_batch(batch)
        computed.extend(t.key for t in batch)
        return result

    ensemble.run_task, ensemble.run_batch = run_task, run_batch
    integrator = "dop853" if mode == "threads" else "taylor"
    tasks = [Task(model="full_g", phi0=0.02 * (k + 1), years=0.002,
                  gravity_gradient=False, integrator=integrator, key=f"t{k}")
             for k in range(n)]
    rd = RunDir(out, {"interrupt": mode})
    try:
        run_ensemble(tasks, rd, workers=2)
        interrupted = False
    except KeyboardInterrupt:
        interrupted = True
    saved = sorted(t.key for t in tasks if rd.done(t.key))
    print(json.dumps({"interrupted": interrupted, "computed": sorted(computed),
                      "saved": saved}))
    """
)


def _run(mode: str, out, n: int) -> dict:
    proc = subprocess.run([sys.executable, "-c", CHILD, mode, str(out), str(n)],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.splitlines()[-1])


def test_sigint_among_threads_keeps_every_finished_trajectory(tmp_path):
    report = _run("threads", tmp_path / "run", 8)
    assert report["interrupted"]
    assert set(report["computed"]) <= set(report["saved"])  # nothing finished is lost
    assert "t0" in report["saved"]
    assert len(report["saved"]) < 8  # queued tasks were dropped, not run to the end
    assert not list((tmp_path / "run").glob(".*tmp"))


def test_sigint_during_a_lane_batch_saves_the_batch_then_stops(tmp_path):
    # 17 tasks: a batch of 16 and one of 1; the signal arrives during the first
    report = _run("lanes", tmp_path / "run", 17)
    assert report["interrupted"]
    assert report["computed"] == report["saved"]
    assert len(report["saved"]) == 16  # the whole first batch, and not the second
    assert not list((tmp_path / "run").glob(".*tmp"))
