"""The mean action along a full run, sampled on Sigma and averaged over each orbit.

    python bench/mean_action_average.py [--alpha DEG] [--j J] [--years Y] [--out DIR]
        [--eccentricity E] [--kepler] [--lambda0-deg L]

One full_g run (DOP853, tol 1e-12, gravity gradient on) with dense output, 64 samples per orbit.
On it, the order-(8, K) mean action J (`series_numeric.mean_actions`) for K = 0..3, and three
spreads (max - min over the run) of it:
  sigma      J at the Sigma crossings (what `simulate --json` reports as J_mean_drift)
  orbit_avg  J averaged over each orbit (trapezoid on the dense samples, Sigma to Sigma)
  dense      J at every sample (the fast oscillation included)
and the frequency (cycles per orbit) of the largest oscillation of the orbit averages, next to
the alias of the attitude's own cycles per orbit: where they agree, the variation left is the
attitude driven by the orbital harmonic nearest its frequency.

Probes of what sets the floor (the paper's orbit and forces without them):
  --eccentricity E  the initial orbit with the same a and apsidal line, at perigee, eccentricity E
  --kepler          c3 = c4 = nsun = 0: no J2, no SRP on the orbit, a fixed Sun (a periodic orbit)
  --lambda0-deg L   the Sun's initial longitude (turns the apsidal line relative to the Sun)
Writes mean_action_average_a<alpha>_j<j>[_e<E>][_kepler][_l<L>].json to --out (default
bench/results).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from lieavg.runtime import experiment as xp
from lieavg.runtime import isa
from lieavg.runtime.case import Orbit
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


def peak_frequency(series: np.ndarray) -> float:
    """The frequency (cycles per sample) of the largest peak of a Hann-windowed spectrum."""
    x = series - series.mean()
    power = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    return float(np.fft.rfftfreq(len(x))[1 + int(np.argmax(power[1:]))])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alpha", type=float, default=45.0)
    ap.add_argument("--j", type=int, default=205)
    ap.add_argument("--years", type=float, default=0.1)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--eccentricity", type=float, default=None)
    ap.add_argument("--kepler", action="store_true")
    ap.add_argument("--lambda0-deg", type=float, default=None)
    args = ap.parse_args()
    p = SailParameters.from_degrees(args.alpha)
    c = constants(p)
    pars = xp.model_parameters(p, c, gravity_gradient=True)
    if args.kepler:
        pars |= {"c3": 0.0, "c4": 0.0, "nsun": 0.0}
    t1 = args.years * xp.year_fast(c)
    start = time.perf_counter()
    y0 = xp.full_initial_state(p, xp.phi0_of_index(args.j, p.alpha))
    if args.eccentricity is not None:
        y0[2:6] = Orbit(e=args.eccentricity).state(p.L)
    if args.lambda0_deg is not None:
        y0[6] = np.radians(args.lambda0_deg)
    # the orbital period from a short probe (a few orbits at the default span), for the sampling
    probe = integrator("full_g").run(y0, pars, t1 / 50)
    if len(probe.records) < 2:  # a short --years: probe the whole span
        probe = integrator("full_g").run(y0, pars, t1)
    orbit = float(np.diff(probe.records[:, 0]).mean())
    t_out = np.linspace(0.0, t1, int(t1 / orbit * SAMPLES_PER_ORBIT))
    tr = integrator("full_g").run(y0, pars, t1, t_out=t_out)
    ts = tr.records[:, 0]
    # the attitude's cycles per orbit (Phi's upcrossings) and their alias once per orbit
    cycles = tr.omega_measured * float(np.diff(ts).mean()) / (2 * np.pi)
    alias = abs(cycles - round(cycles))
    rows = {}
    for K in range(4):
        j_sigma = mean_action(tr.records[:, 1:8], K, pars)
        j_dense = mean_action(tr.samples[:, :7], K, pars)
        avgs = []
        for a, b in zip(ts[:-1], ts[1:], strict=True):
            m = (t_out >= a) & (t_out <= b)
            avgs.append(np.trapezoid(j_dense[m], t_out[m]) / (t_out[m][-1] - t_out[m][0]))
        rows[K] = {"J_mean": float(np.mean(j_sigma)), "sigma": float(np.ptp(j_sigma)),
                   "orbit_avg": float(np.ptp(avgs)), "dense": float(np.ptp(j_dense)),
                   "orbit_avg_peak_cycles_per_orbit": peak_frequency(np.array(avgs))}  # fmt: skip
    probes = {"eccentricity": args.eccentricity, "kepler": args.kepler,
              "lambda0_deg": args.lambda0_deg}  # fmt: skip
    result = {
        "alpha_deg": args.alpha, "j": args.j, "years": args.years, "order": ORDER,
        "probes": probes,
        "attitude_cycles_per_orbit": cycles, "attitude_alias_cycles_per_orbit": alias,
        "orbits": len(ts) - 1, "samples_per_orbit": SAMPLES_PER_ORBIT, "spreads": rows,
        "ratio_K0_over_K": {K: {k: rows[0][k] / rows[K][k] for k in rows[0]} for K in (1, 2, 3)},
        "cpu": isa.cpu_model(), "isa": isa.describe(), "wall_s": time.perf_counter() - start,
    }  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tag = "" if args.eccentricity is None else f"_e{args.eccentricity:g}"
    tag += "_kepler" if args.kepler else ""
    tag += "" if args.lambda0_deg is None else f"_l{args.lambda0_deg:g}"
    path = out / f"mean_action_average_a{args.alpha:g}_j{args.j}{tag}.json"
    path.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
