"""Where the Taylor line's one-year error stops falling (2-3e-10 at tol <= 1e-10 in
bench/experiment.py): the same runs in double and in long double, at the same tolerances, against
the long-double references at 1e-19.

    python bench/floor.py [--years 1] [--ics 16] [--tols 1e-10,1e-12] [--out bench/results]

Both integrators take the same steps at a tolerance (the same rule, the same order), so where
long double is much closer to the reference than double, the double run's error is its
rounding; where the two err alike, it is truncation. Every core runs (the errors, not the
times, are the result). Writes ``<out>/floor.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from experiment import aperture, initial_conditions, reference  # noqa: E402
from report import write_report  # noqa: E402

from lieavg.runtime.taylor import taylor_integrator  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--years", type=float, default=1.0)
    ap.add_argument("--ics", type=int, default=16)
    ap.add_argument("--tols", default="1e-10,1e-12")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    args = ap.parse_args(argv)
    p, pars, span = aperture(45.0, args.years)
    js, y0s = initial_conditions(p, args.ics)  # as bench/experiment.py
    ref = reference(y0s, pars, span, Path(args.out) / "references")
    rows = []
    for tol in (float(t) for t in args.tols.split(",")):
        for real in ("double", "long double"):
            integ = taylor_integrator("full_g", real=real)
            t0 = time.perf_counter()
            trs = integ.run_batch(y0s, pars, span, rtol=tol, atol=tol)
            errs = [float(np.abs(t.y_end[2:4] - r[2:4]).max())
                    for t, r in zip(trs, ref, strict=True)]  # fmt: skip
            rows.append({"real": real, "tol": tol, "max_pos_error": max(errs),
                         "median_pos_error": float(np.median(errs)),
                         "steps_per_traj_year": sum(t.steps for t in trs) / len(trs) / args.years,
                         "wall_s": time.perf_counter() - t0})  # fmt: skip
            print(f"  {rows[-1]}", file=sys.stderr)
    write_report("floor", args.out, {"alpha_deg": 45.0, "years": args.years, "js": js.tolist(),
                                     "rows": rows})  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
