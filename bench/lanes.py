"""Lane counts of the Taylor batch kernels on this machine's instruction set (JSON).

    python bench/lanes.py [--quick]          # LIEAVG_MARCH=x86-64-v2 for the baseline path

For full_g and the averaged model of order 8 (alpha = 45 deg), the batch time per lane-step at
4, 8, 16 and 32 lanes, on the any-order kernel (--specialize: the kernels compiled for the
order, what paper-size runs use; each takes minutes to compile at every lane count), each run
alternately (best of --reps), as ratios to the 8-lane kernel measured in the same run. Records
the CPU, the -march target and its features (runtime.isa), which decide the vector width.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from lieavg.runtime import experiment as xp
from lieavg.runtime import isa
from lieavg.runtime.taylor import taylor_integrator
from lieavg.symbolic import averaged
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants

LANES = (4, 8, 16, 32)


def _jobs(quick: bool):
    p = SailParameters.from_degrees(45)
    c = constants(p)
    pars = xp.model_parameters(p, c)
    n = 16 if quick else 32
    y0s = [xp.full_initial_state(p, xp.phi0_of_index(int(j), p.alpha))
           for j in np.linspace(0, xp.N_PAPER_ICS - 1, n).astype(int)]  # fmt: skip
    full = ("full_g", None, np.array(y0s), pars, (0.0005 if quick else 0.002) * xp.year_fast(c),
            1e-9)  # fmt: skip
    avg_y = np.array([[*y[2:6], y[6]] for y in y0s])

    def avg_pars(integ):
        rows = []
        for y in y0s:
            ap = dict(pars, J=averaged.mean_action(float(y[0]), 0.0, 8))
            rows.append([ap[k] for k in integ.param_names])
        return np.array(rows)

    avg = ("averaged", 8, avg_y, avg_pars, (0.02 if quick else 0.1) * xp.year_slow(c), 1e-13)
    return [full, avg]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--specialize", action="store_true")
    args = ap.parse_args(argv)
    out = {"isa": isa.describe(), "lanes": LANES, "specialized": args.specialize, "models": {}}
    for name, order, y0s, pars, span, tol in _jobs(args.quick):
        integs = {k: taylor_integrator(name, order, lanes=k) for k in LANES}
        prm = {k: (pars(i) if callable(pars) else pars) for k, i in integs.items()}
        kw = dict(rtol=tol, atol=tol, threads=1, specialize=args.specialize)
        for k, integ in integs.items():  # compile outside the timing
            integ.run_batch(y0s[:1], prm[k][:1] if callable(pars) else prm[k], 1e-3, **kw)
        best = dict.fromkeys(LANES, np.inf)
        steps = {}
        for _ in range(args.reps):
            for k, integ in integs.items():
                t0 = time.perf_counter()
                trs = integ.run_batch(y0s, prm[k], span, **kw)
                best[k] = min(best[k], time.perf_counter() - t0)
                steps[k] = sum(t.steps for t in trs)
        assert len(set(steps.values())) == 1, steps  # the same steps on every lane count
        per = {k: best[k] / steps[k] for k in LANES}
        out["models"][name] = {
            "tol": tol,
            "lane_steps": steps[8],
            "ns_per_lane_step": {k: 1e9 * v for k, v in per.items()},
            "ratio_to_8_lanes": {k: per[k] / per[8] for k in LANES},
            "default_lanes": taylor_integrator(name, order).lanes,
        }
        print(json.dumps({name: out["models"][name]}), file=sys.stderr)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
