"""One trajectory as `lieavg simulate` runs it (one year, one core): the generated DOP853 against
the single-lane Taylor integrator, each over a range of tolerances, by model and regime.

    python bench/single.py [--years 1] [--out bench/results]

Regimes at alpha 45 deg: a small libration (j = 60), a large one (j = 400) and, in the
piecewise model, a rotation through every region (phi0 = 0, Phi0 = 1.5). For each: wall seconds
and the position error at the end against lieavg's Taylor integrator in long double at tol 1e-19
(bench/experiment.py's references, kept in ``<out>/references/``), so the two integrators are
compared at the accuracy each delivers over the run, not at the same tolerance. Writes
``<out>/single.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from experiment import aperture, reference  # noqa: E402
from report import write_report  # noqa: E402

from lieavg.runtime import experiment as xp
from lieavg.runtime.integrate import integrator
from lieavg.runtime.taylor import taylor_integrator

TAYLOR_TOLS = (1e-8, 1e-10, 1e-12)
DOP853_TOLS = (1e-10, 1e-12, 1e-14)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--years", type=float, default=1.0)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    args = ap.parse_args(argv)
    p, pars, span = aperture(45.0, args.years)
    regimes = [
        ("full_g", "libration j = 60", xp.full_initial_state(p, xp.phi0_of_index(60, p.alpha))),
        ("full_g", "libration j = 400", xp.full_initial_state(p, xp.phi0_of_index(400, p.alpha))),
        ("full_piecewise", "libration j = 400",
         xp.full_initial_state(p, xp.phi0_of_index(400, p.alpha))),
        ("full_piecewise", "rotation Phi0 = 1.5", xp.full_initial_state(p, 0.0, Phi0=1.5)),
    ]  # fmt: skip
    rows = []
    for model, regime, y0 in regimes:
        ref = reference(np.array([y0]), pars, span, Path(args.out) / "references", model)[0]
        lines = [("taylor", taylor_integrator(model), TAYLOR_TOLS),
                 ("dop853", integrator(model), DOP853_TOLS)]  # fmt: skip
        for name, integ, tols in lines:
            integ.run(y0, pars, 1.0)  # loads (or compiles) outside the timing
            for tol in tols:
                t0 = time.perf_counter()
                tr = integ.run(y0, pars, span, rtol=tol, atol=tol)
                rows.append({"model": model, "regime": regime, "integrator": name, "tol": tol,
                             "s_per_year": (time.perf_counter() - t0) / args.years,
                             "pos_error": float(np.abs(tr.y_end[2:4] - ref[2:4]).max()),
                             "steps": tr.steps, "stop_reason": tr.stop_reason})  # fmt: skip
                print(f"  {rows[-1]}", file=sys.stderr)
    write_report("single", args.out, {"alpha_deg": 45.0, "years": args.years, "rows": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
