"""The mean action along a full run, sampled on Sigma and averaged over each orbit.

    python bench/mean_action_average.py [--alpha DEG] [--j J] [--years Y] [--out DIR]

One full_g run (DOP853, tol 1e-12, gravity gradient on) with dense output, 64 samples per orbit.
On it, the order-(8, K) mean action J (`series_numeric.mean_actions`) for K = 0..3, and three
spreads (max - min over the run) of it:
  sigma      J at the Sigma crossings (what `simulate --json` reports as J_mean_drift)
  orbit_avg  J averaged over each orbit (trapezoid on the dense samples, Sigma to Sigma)
  dense      J at every sample (the fast oscillation included)
Writes mean_action_average_a<alpha>_j<j>.json to --out (default bench/results).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from lieavg.runtime import experiment as xp
from lieavg.runtime import isa
from lieavg.runtime.integrate import integrator
from lieavg.symbolic import series_numeric
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants

ORDER = 8
SAMPLES_PER_ORBIT = 64


def mean_action(states: np.ndarray, K: int, pars: dict) -> np.ndarray:
    eps, c2, c3, nsun = (pars[k] for k in ("eps", "c2", "c3", "nsun"))
    phi, Phi, x, y, _vx, _vy, lam = states.T
    delta = eps**2 * c2 / np.hypot(x, y) ** 3
    theta = np.arctan2(y, x) - lam
    rates = None
    if K:
        rates = np.array([series_numeric.slow_rates(row, eps, c2, c3, nsun, K)
                          for row in states[:, 2:7]])  # fmt: skip
    return series_numeric.mean_actions(phi, Phi, ORDER, delta, theta, rates)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alpha", type=float, default=45.0)
    ap.add_argument("--j", type=int, default=205)
    ap.add_argument("--years", type=float, default=0.1)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = ap.parse_args()
    p = SailParameters.from_degrees(args.alpha)
    c = constants(p)
    pars = xp.model_parameters(p, c, gravity_gradient=True)
    t1 = args.years * xp.year_fast(c)
    start = time.perf_counter()
    # the orbital period from a short probe (a few orbits at the default span), for the sampling
    y0 = xp.full_initial_state(p, xp.phi0_of_index(args.j, p.alpha))
    probe = integrator("full_g").run(y0, pars, t1 / 50)
    if len(probe.records) < 2:  # a short --years: probe the whole span
        probe = integrator("full_g").run(y0, pars, t1)
    orbit = float(np.diff(probe.records[:, 0]).mean())
    t_out = np.linspace(0.0, t1, int(t1 / orbit * SAMPLES_PER_ORBIT))
    tr = integrator("full_g").run(y0, pars, t1, t_out=t_out)
    ts = tr.records[:, 0]
    rows = {}
    for K in range(4):
        j_sigma = mean_action(tr.records[:, 1:8], K, pars)
        j_dense = mean_action(tr.samples[:, :7], K, pars)
        avgs = []
        for a, b in zip(ts[:-1], ts[1:], strict=True):
            m = (t_out >= a) & (t_out <= b)
            avgs.append(np.trapezoid(j_dense[m], t_out[m]) / (t_out[m][-1] - t_out[m][0]))
        rows[K] = {"sigma": float(np.ptp(j_sigma)), "orbit_avg": float(np.ptp(avgs)),
                   "dense": float(np.ptp(j_dense))}  # fmt: skip
    result = {
        "alpha_deg": args.alpha, "j": args.j, "years": args.years, "order": ORDER,
        "orbits": len(ts) - 1, "samples_per_orbit": SAMPLES_PER_ORBIT, "spreads": rows,
        "ratio_K0_over_K": {K: {k: rows[0][k] / rows[K][k] for k in rows[0]} for K in (1, 2, 3)},
        "cpu": isa.cpu_model(), "isa": isa.describe(), "wall_s": time.perf_counter() - start,
    }  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"mean_action_average_a{args.alpha:g}_j{args.j}.json"
    path.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
