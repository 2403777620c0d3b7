"""The named sail models' series by the attitude System against the sail ring's route.

The named averaged models take their normal form, area factors and <Phibar> from the sail's
attitude System (`symbolic.sail_system`, the general engine). The sail's own ring route
(`averaged.ring_*`: delta, cos 2theta, sin 2theta and the slow rates as ring parameters, rational
coefficients) is kept for the tests; here it is the baseline, in the same run. For each (order
N, gravity gradient, eps order K) each route derives the normal form's coefficients and the
averages of A_eff, A_perp and Phibar in a new Python process with its own empty cache folder
(XDG_CACHE_HOME), after the first-principles fast Hamiltonian (which both share), so each time
is a user's cold derivation of what the averaged model's emission then starts from.

    python bench/sail_series_route.py [--cases 8:0:0,12:1:0,8:1:2] [--out bench/results]

Writes ``<out>/sail_series_route.json`` (CPU and instruction set recorded).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report import write_report  # noqa: E402

CHILD = r"""
import json, sys, time
from lieavg.symbolic import averaged, model
order, gg, K, route = int(sys.argv[1]), sys.argv[2] == "1", int(sys.argv[3]), sys.argv[4]
observables = (*model.srp_factors_g(), model.observables()["Phibar"])
model.fast_hamiltonian_g()
t = time.perf_counter()
if route == "system":
    averaged.normal_form_coefficients(order, gg, 1, K)
    for e in observables:
        averaged.averaged_observable(e, order, gg, 1, K)
else:
    averaged.ring_normal_form_coefficients(order, gg, 1, K)
    for e in observables:
        averaged.ring_averaged_observable(e, order, gg, 1, K)
print(json.dumps({"s": time.perf_counter() - t}))
"""


def _run(route: str, order: int, gg: bool, K: int) -> float:
    env = dict(os.environ, XDG_CACHE_HOME=tempfile.mkdtemp(prefix="lieavg-bench-"))
    args = [str(order), "1" if gg else "0", str(K), route]
    done = subprocess.run([sys.executable, "-c", CHILD, *args], env=env, capture_output=True,
                          text=True, check=True)  # fmt: skip
    return json.loads(done.stdout.strip().splitlines()[-1])["s"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="8:0:0,12:0:0,8:1:0,12:1:0,8:1:2,12:1:2",
                    help="order:gg(0/1):eps_order, comma-separated")  # fmt: skip
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    args = ap.parse_args(argv)
    rows = []
    for case in args.cases.split(","):
        order, gg, K = (int(v) for v in case.split(":"))
        t_sys = _run("system", order, bool(gg), K)
        t_ring = _run("ring", order, bool(gg), K)
        row = {"order": order, "gg": bool(gg), "eps_order": K, "system_s": round(t_sys, 2),
               "ring_s": round(t_ring, 2), "ratio": round(t_sys / t_ring, 2)}  # fmt: skip
        print(row, flush=True)
        rows.append(row)
    write_report("sail_series_route", args.out, {"cases": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
