"""The sail with its orbit as slow states, through the general path, against the named model.

For each (order N, eps order K): `lieavg.systems.sail(case, gravity_gradient=True).simulate(
"averaged", order=N, eps_order=K)` over 0.004 year from the paper's first initial state,
against `api.simulate(case, "averaged", order=N, gg=True, eps_order=K)` (the baseline, in the
same run). Each side runs in a new Python process with its own empty cache folder
(XDG_CACHE_HOME), so each time is a user's cold run: derivation, emission, compiler and run.
Reports both times, their ratio and how closely the two runs agree (J relative, the orbit
state absolute).

    python bench/system_sail.py [--cases 4:1,6:2] [--out bench/results]

Writes ``<out>/system_sail.json`` (CPU and instruction set recorded).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report import write_report  # noqa: E402

CHILD = r"""
import json, sys
import lieavg
from lieavg.runtime import api
from lieavg.runtime import experiment as xp
from lieavg.runtime.case import paper
route, order, K = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
case = paper()
phi0, years = 0.3 * case.sail.alpha, 0.004
if route == "system":
    S = lieavg.systems.sail(case, gravity_gradient=True)
    names = ("phi", "Phi", "x", "y", "vx", "vy", "lam")
    start = dict(zip(names, xp.full_initial_state(case.sail, phi0, case=case)))
    t_end = years * xp.year_fast(case.constants())
    r = S.simulate("averaged", order=order, eps_order=K, initial=start, t_end=t_end, tol=1e-14)
    out = {"J": r.final_state["J"], **{k: r.final_state[k] for k in ("x", "y", "vx", "vy")}}
else:
    r = api.simulate(case, "averaged", phi0=phi0, years=years, tol=1e-12, order=order, gg=True,
                     eps_order=K)
    out = {"J": r.J, **{k: r.final_state[k] for k in ("x", "y", "vx", "vy")}}
print(json.dumps(out))
"""


def _run(route: str, order: int, K: int) -> tuple[float, dict]:
    env = dict(os.environ, XDG_CACHE_HOME=tempfile.mkdtemp(prefix="lieavg-bench-"))
    t = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", CHILD, route, str(order), str(K)], env=env,
                          capture_output=True, text=True, check=True)  # fmt: skip
    return time.perf_counter() - t, json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="4:1,6:2", help="order:eps_order, comma-separated")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    args = ap.parse_args(argv)
    rows = []
    for case in args.cases.split(","):
        order, K = (int(v) for v in case.split(":"))
        t_sys, mine = _run("system", order, K)
        t_named, ref = _run("named", order, K)
        orbit = max(abs(mine[k] - ref[k]) for k in ("x", "y", "vx", "vy"))
        row = {"order": order, "eps_order": K, "system_s": round(t_sys, 1),
               "named_s": round(t_named, 1), "ratio": round(t_sys / t_named, 2),
               "J_rel_diff": abs(mine["J"] / ref["J"] - 1),
               "orbit_max_abs_diff": orbit}  # fmt: skip
        print(row, flush=True)
        rows.append(row)
    write_report("system_sail", args.out, {"years": 0.004, "cases": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
