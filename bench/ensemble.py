"""Ensemble throughput and memory: trajectories streamed to disk, on every core.

    python bench/ensemble.py [--n 64] [--years 1] [--json]

Runs n one-year trajectories of the full system (alpha = 45 deg, j spread over 0..479) and the
same number of order-8 averaged ones through the ensemble runner into a temporary run
directory, and reports wall time, trajectories per second, the peak resident memory of the
process (twice: after n/4 and after n trajectories, to show it does not grow with n), and the
projected time of the paper-size experiment (4 apertures x 480 initial conditions x 1 year,
full and averaged).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

from lieavg.runtime.ensemble import run_ensemble
from lieavg.runtime.integrate import integrator
from lieavg.runtime.studies import Study


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=64, help="trajectories of each kind (64)")
    ap.add_argument("--years", type=float, default=1.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    integrator("full_g")
    integrator("averaged", 8)
    js = [round(k * 479 / max(args.n - 1, 1)) for k in range(args.n)]
    out: dict = {"n": args.n, "years": args.years, "cores": os.cpu_count()}
    with tempfile.TemporaryDirectory(prefix="lieavg-bench-") as tmp:
        study = Study(Path(tmp), years=args.years)
        rd = study.rundir()
        for model, kw in (("full_g", {"order": 8}), ("averaged", {"order": 8})):
            tasks = [study.task(model, 45.0, j, **kw) for j in js]
            q = max(1, len(tasks) // 4)
            t0 = time.perf_counter()
            run_ensemble(tasks[:q], rd, label=model)
            rss_quarter = peak_rss_mib()
            run_ensemble(tasks[q:], rd, label=model)
            wall = time.perf_counter() - t0
            out[model] = {
                "wall_s": wall,
                "trajectories_per_s": len(tasks) / wall,
                "peak_rss_mib_after_quarter": rss_quarter,
                "peak_rss_mib_after_all": peak_rss_mib(),
            }
        files = list(rd.path.glob("*.npz"))
        out["files"] = len(files)
        out["bytes_on_disk"] = sum(f.stat().st_size for f in files)
    paper = 4 * 480
    out["paper_experiment_s"] = (
        paper
        * args.years
        * (1 / out["full_g"]["trajectories_per_s"] + 1 / out["averaged"]["trajectories_per_s"])
    )
    out["note"] = ("apertures differ in cost (smaller alpha: fewer steps per year); alpha = 45 "
                   "deg stands for all four in the projection")  # fmt: skip
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
