"""Ensembles of trajectories on every local core (threads: the C integrator releases the GIL),
or on a Dask cluster, streaming each finished trajectory to its own file."""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import asdict, dataclass, field

import numpy as np

from lieavg.runtime.case import Case, paper
from lieavg.runtime.rundir import RunDir
from lieavg.runtime.simulate import BATCH_KEYS, resolve_integrator, simulate, simulate_batch
from lieavg.symbolic.progress import report


@dataclass(frozen=True)
class Task:
    """One trajectory: a model, a case (sail and orbit), an initial attitude and a span."""

    model: str  # "full_g", "full_piecewise", "averaged" or "averaged_const"
    phi0: float
    case: Case = field(default_factory=paper)
    years: float = 1.0
    tol: float = 1e-12
    order: int | None = None
    gravity_gradient: bool = True
    A_eff: float | None = None  # averaged_const: the given area factor (the paper's way)
    averaged_gg: bool = False  # averaged model with the series' gravity-gradient terms
    eps_order: int = 0  # and their slow-rate corrections to this order (symbolic.adiabatic)
    resonance: tuple[int, int] | None = None  # the averaged gg model's kept k:m term
    integrator: str = "auto"  # "auto", "dop853" or "taylor" (see simulate.resolve_integrator)
    key: str = ""

    @property
    def alpha_deg(self) -> float:
        return self.case.alpha_deg

    @property
    def model_key(self):
        """The `registry.ModelKey` of this task's model, the one identity its integrator,
        sources and caches are found by (the averaged model's averaging order defaults to 1)."""
        from lieavg.symbolic.registry import model_key

        if self.model == "averaged":
            return model_key("averaged", self.order or 1, self.averaged_gg, self.eps_order,
                             self.resonance)  # fmt: skip
        return model_key(self.model)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["case"] = self.case.to_dict()
        return d


@dataclass
class Timings:
    """Where the wall time of ensembles went, summed over `run_ensemble` calls (seconds)."""

    trajectories: int = 0  # run now (stored ones are not rerun)
    ensemble_s: float = 0.0  # all of run_ensemble: what follows and its bookkeeping
    integrator_s: float = 0.0  # inside the C integrator, lane batches
    analysis_s: float = 0.0  # lane batches around it: set-up, series values, elements
    write_s: float = 0.0  # the trajectory files
    singles_s: float = 0.0  # trajectories one per thread: integration and analysis together

    def as_dict(self) -> dict:
        return asdict(self)


def run_task(task: Task) -> tuple[dict, dict[str, np.ndarray]]:
    """Integrate one task; returns (summary, arrays). Pure: safe on any worker."""
    return simulate(task)


def run_batch(tasks: list[Task]) -> list[tuple[dict, dict[str, np.ndarray]]]:
    """Integrate a batch of compatible tasks in SIMD lanes. Pure: safe on any worker."""
    return simulate_batch(tasks)


BATCH_SIZE = 16  # two 8-lane batches: both cores busy, a bounded number of results in memory


def batches(tasks: list[Task]) -> tuple[list[list[Task]], list[Task]]:
    """(batches for one lane-parallel Taylor call each, tasks to run one by one)."""

    groups: dict[tuple, list[Task]] = {}
    singles: list[Task] = []
    for t in tasks:
        if resolve_integrator(t.integrator, t.model, True, t.resonance is not None) != "taylor":
            singles.append(t)
            continue
        groups.setdefault(tuple(getattr(t, k) for k in BATCH_KEYS), []).append(t)
    out = []
    for g in groups.values():
        out += [g[i : i + BATCH_SIZE] for i in range(0, len(g), BATCH_SIZE)]
    return out, singles


class Progress:
    """An ensemble's count of finished trajectories, reported to `symbolic.progress` (a tqdm
    bar on a terminal; silent with --quiet, off a terminal, or as the API's progress= says)."""

    def __init__(self, total: int, label: str):
        self.total, self.label, self.done = total, label, 0
        if total:
            report(label, 0, total)

    def step(self, n: int = 1) -> None:
        self.done += n
        report(self.label, self.done, self.total)


@contextlib.contextmanager
def _sigint_deferred():
    """Within: a first SIGINT is recorded (the list yielded is then non-empty), a second one
    interrupts at once. Only in the main thread (elsewhere signals cannot be handled)."""
    import signal
    import threading

    got: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield got
        return

    def note(signum, frame):
        got.append(signum)
        if len(got) > 1:
            raise KeyboardInterrupt

    old = signal.signal(signal.SIGINT, note)
    try:
        yield got
    finally:
        signal.signal(signal.SIGINT, old)


def _run_singles(singles: list[Task], store, workers: int, interrupted: list) -> None:
    """Tasks one per thread, at most 4 per worker in flight (memory stays flat); once
    ``interrupted`` is non-empty, queued tasks are dropped and running ones stored."""
    with ThreadPoolExecutor(max_workers=workers) as pool:
        pending: dict = {}
        it = iter(singles)

        def refill() -> None:
            while len(pending) < 4 * workers and not interrupted:
                task = next(it, None)
                if task is None:
                    return
                pending[pool.submit(run_task, task)] = task

        refill()
        while pending:
            # the timeout only bounds how late an interrupt is seen; results come at once
            done, _ = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
            for fut in done:
                task = pending.pop(fut)
                if not fut.cancelled():
                    store(task, fut.result())
            if interrupted:
                for fut in pending:
                    fut.cancel()  # queued ones; running ones finish and are stored
            else:
                refill()


def run_ensemble(
    tasks: Iterable[Task],
    rundir: RunDir,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    on_result: Callable[[Task, dict], None] | None = None,
    label: str = "trajectories",
    timings: Timings | None = None,
) -> list[str]:
    """Run every task whose file is missing; return the keys run now (in completion order).
    ``timings``, when given, accumulates where the time went."""
    start = time.perf_counter()
    tm = timings if timings is not None else Timings()
    try:
        return _run_ensemble(tasks, rundir, workers, scheduler, on_result, label, tm)
    finally:
        tm.ensemble_s += time.perf_counter() - start


def _run_ensemble(
    tasks: Iterable[Task],
    rundir: RunDir,
    workers: int | None,
    scheduler: str | None,
    on_result: Callable[[Task, dict], None] | None,
    label: str,
    tm: Timings,
) -> list[str]:
    todo = [t for t in tasks if not rundir.done(t.key)]
    progress = Progress(len(todo), label)
    finished: list[str] = []

    def store(task: Task, result: tuple[dict, dict]) -> None:
        summary, arrays = result
        t0 = time.perf_counter()
        rundir.save(task.key, arrays, summary)
        tm.write_s += time.perf_counter() - t0
        tm.trajectories += 1
        finished.append(task.key)
        progress.step()
        if on_result:
            on_result(task, summary)

    lane_batches, singles = batches(todo)
    if scheduler:
        from distributed import Client
        from distributed import as_completed as dask_completed

        with Client(scheduler) as client:
            futures = {client.submit(run_batch, b, pure=False): b for b in lane_batches}
            futures |= {client.submit(run_task, t, pure=False): [t] for t in singles}
            for fut in dask_completed(futures):
                result = fut.result()
                for t, r in zip(futures[fut], result if isinstance(result, list) else [result],
                                strict=True):  # fmt: skip
                    store(t, r)
                fut.release()
        return finished
    # lane batches use every core inside the C call; one at a time keeps memory bounded. A
    # first SIGINT is held: what is running finishes and is saved, nothing new starts, then
    # KeyboardInterrupt (the C call cannot be stopped, and a signal handled between a submit
    # and its bookkeeping would lose a finished trajectory)
    with _sigint_deferred() as interrupted:
        for b in lane_batches:
            if interrupted:
                break
            t0 = time.perf_counter()
            results = run_batch(b)
            inside = sum(r[0]["wall_s"] for r in results)  # each: the batch's C time / len(b)
            tm.integrator_s += inside
            tm.analysis_s += time.perf_counter() - t0 - inside
            for t, r in zip(b, results, strict=True):
                store(t, r)
        if not interrupted:
            t0, w0 = time.perf_counter(), tm.write_s
            _run_singles(singles, store, workers or os.cpu_count() or 1, interrupted)
            tm.singles_s += time.perf_counter() - t0 - (tm.write_s - w0)
    if interrupted:
        raise KeyboardInterrupt
    return finished
