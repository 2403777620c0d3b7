"""Benchmark of the series engine: normal form + A_eff + A_perp at order N, vs celmech.

Prints one JSON object. Each measurement runs in a fresh subprocess (so caches are cold and
the peak resident memory, ``ru_maxrss``, is that of the one computation); the model objects
are derived first and not timed (they are the model stage's cost, not the series engine's).

Baseline: celmech's float ``birkhoff_normalize`` on the same Hamiltonian (the pendulum part of
K_eps in the same Birkhoff variables, degree 2N + 2 in the complex variables = our order N),
timed in the same run. celmech is optional: without it the key ``celmech`` is null with the
reason.

    python bench/series.py [--orders 10 20 30 40] [--celmech-orders 10 20] [--timeout 900]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

OURS = r"""
import json, resource, sys, time
from lieavg.symbolic import model
model.srp_factors_g(); model.fast_hamiltonian_g()
from lieavg.symbolic import averaged
N = int(sys.argv[1])
t0 = time.perf_counter()
nf = averaged.normalization(N)
t1 = time.perf_counter()
A_eff, A_perp = averaged.averaged_factors(N)
t2 = time.perf_counter()
kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"order": N, "seconds": t2 - t0, "normal_form_seconds": t1 - t0,
                  "area_factors_seconds": t2 - t1, "peak_rss_MiB": kb / 1024,
                  "normal_form_terms": len(list(nf.normal_form.terms())),
                  "A_eff_terms": len(A_eff.args)}))
"""

CELMECH = r"""
import json, resource, sys, time
import numpy as np
from celmech.poisson_series import PoissonSeries, PSTerm, birkhoff_normalize
from lieavg.symbolic import model
from lieavg.symbolic.series import SeriesRing
from lieavg.symbolic.series_convert import to_rational_series
from lieavg.symbolic.symbols import delta
N = int(sys.argv[1])
K = model.fast_hamiltonian_g().subs(delta, 0)
H = to_rational_series(K, SeriesRing(), N + 1)
# Our z (with {z, zb} = i) is celmech's conjugate variable ({x, xbar} = -i): x = zb.
by_degree = {}
for e, re, im in H.terms():
    a, b = e[0], e[1]
    if a + b < 2:
        continue
    by_degree.setdefault(a + b, []).append(PSTerm(complex(float(re), float(im)), [b], [a], [], []))
Hc = {l: PoissonSeries.from_PSTerms(t, 1, 0) for l, t in by_degree.items()}
lmax = 2 * N + 2
for l in range(2, lmax + 1):
    Hc.setdefault(l, PoissonSeries(1, 0))
t0 = time.perf_counter()
chi, Hav = birkhoff_normalize(np.array([1.0]), Hc, lmax)
t1 = time.perf_counter()
# check against the exact normal form: coefficients of I^k
from lieavg.symbolic import averaged
ours = averaged.normalization(N).normal_form.action_coefficients()
err = 0.0
for l, ps in Hav.items():
    for term in ps.terms:
        k = int(term.k[0])
        exact = float(ours.get((k, ()), 0))
        err = max(err, abs(term.C - exact) / max(abs(exact), 1e-300))
kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"order": N, "lmax": lmax, "seconds": t1 - t0, "peak_rss_MiB": kb / 1024,
                  "max_rel_diff_vs_exact": err}))
"""


def _run(code: str, order: int, timeout: float) -> dict:
    try:
        out = subprocess.run(
            [sys.executable, "-c", code, str(order)],
            capture_output=True, text=True, timeout=timeout, check=False,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        return {"order": order, "seconds": None, "error": f"timed out after {timeout} s"}
    if out.returncode != 0:
        return {"order": order, "seconds": None, "error": out.stderr.strip().splitlines()[-1]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--orders", type=int, nargs="+", default=[10, 20, 30, 40])
    p.add_argument("--celmech-orders", type=int, nargs="*", default=[10, 20])
    p.add_argument("--timeout", type=float, default=900.0)
    args = p.parse_args(argv)
    result: dict = {"lieavg": [_run(OURS, n, args.timeout) for n in args.orders]}
    try:
        import celmech  # noqa: F401
    except Exception as exc:  # optional baseline
        result["celmech"] = None
        result["celmech_reason"] = f"celmech cannot be imported: {exc}"
    else:
        result["celmech"] = [_run(CELMECH, n, args.timeout) for n in args.celmech_orders]
        speed = {}
        ours = {r["order"]: r["seconds"] for r in result["lieavg"]}
        for r in result["celmech"]:
            n = r["order"]
            if r.get("seconds") and ours.get(n):
                speed[str(n)] = r["seconds"] / ours[n]
        result["speedup_vs_celmech"] = speed
    floors = {"N30_seconds_max": 3.0, "N40_seconds_max": 15.0, "N40_peak_MiB_max": 1024.0,
              "N20_speedup_min": 20.0}  # fmt: skip
    result["floors"] = floors
    by_n = {r["order"]: r for r in result["lieavg"]}
    checks = {}
    if 30 in by_n and by_n[30].get("seconds") is not None:
        checks["N30"] = by_n[30]["seconds"] <= floors["N30_seconds_max"]
    if 40 in by_n and by_n[40].get("seconds") is not None:
        checks["N40"] = (
            by_n[40]["seconds"] <= floors["N40_seconds_max"]
            and by_n[40]["peak_rss_MiB"] <= floors["N40_peak_MiB_max"]
        )
    if "20" in result.get("speedup_vs_celmech", {}):
        checks["N20_speedup"] = result["speedup_vs_celmech"]["20"] >= floors["N20_speedup_min"]
    result["floors_met"] = checks
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
