"""What the slow-state machinery of a lieavg.System costs: the lengthening pendulum at eps
orders K = 0, 1, 2 (its mean action's variation along a full run too) and the sail with the
gravity gradient as one System, each derived and emitted from a cold cache in a new process.

    python bench/system_slow.py [--order 10] [--sail-orders 4,8] [--out bench/results]

Writes ``<out>/system_slow.json`` (CPU and instruction set recorded) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, sys, time
import numpy as np
t0 = time.perf_counter()
import sympy as sp
import lieavg
from lieavg.runtime.system_run import _compiled
kind, order, K = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
out = {}
if kind == "lengthening":
    q, p, l = sp.symbols("q p l", real=True)
    eps, g = sp.symbols("eps g", positive=True)
    S = lieavg.System(fast=(q, p), hamiltonian=p**2 / (2 * l**2) + g * l * (1 - sp.cos(q)),
                      slow=(l,), slow_rhs=(eps * l,), parameters={eps: 1e-3, g: 1.0},
                      small=eps, name="lengthening")
else:
    S = lieavg.systems.sail(gravity_gradient=True)
t1 = time.perf_counter()
A = S.averaged(order, eps_order=K)
t2 = time.perf_counter()
model = A.model
t3 = time.perf_counter()
_compiled(model, "dop853")
t4 = time.perf_counter()
out |= {"import_s": t1 - t0, "averaged_s": t2 - t1, "model_s": t3 - t2,
        "emit_and_compile_s": t4 - t3, "ring_variables": len(A.lattice.exprs)}
if kind == "lengthening":
    start = {"q": 0.4, "p": 0.0, "l": 1.0}
    t_end = 500.0
    full = S.simulate("full", initial=start, t_end=t_end, tol=1e-13,
                      t_eval=np.linspace(0, t_end, 401))
    Js = [A.to_mean(a, b, l=c)[0] for a, b, c in full.states]
    out["J_variation"] = float(max(Js) - min(Js))
print(json.dumps(out))
"""


def child(kind: str, order: int, K: int, cache: str) -> dict:
    env = dict(os.environ, XDG_CACHE_HOME=cache)
    proc = subprocess.run([sys.executable, "-c", CHILD, kind, str(order), str(K)], env=env,
                          capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    from lieavg.runtime import isa

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--order", type=int, default=10)
    ap.add_argument("--sail-orders", default="4,8")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    args = ap.parse_args(argv)
    result: dict = {"cpu": isa.cpu_model(), "isa": sorted(isa.features()), "runs": []}
    cases = [("lengthening", args.order, K) for K in (0, 1, 2)]
    cases += [("sail_gg", int(n), 0) for n in args.sail_orders.split(",")]
    for kind, order, K in cases:
        with tempfile.TemporaryDirectory() as cache:
            r = child(kind, order, K, cache)
        result["runs"].append({"system": kind, "order": order, "eps_order": K, **r})
        extra = f", J variation {r['J_variation']:.2e}" if "J_variation" in r else ""
        print(f"{kind} order {order} K {K}: averaged {r['averaged_s']:.2f} s, model "
              f"{r['model_s']:.2f} s, emit+compile {r['emit_and_compile_s']:.2f} s, "
              f"{r['ring_variables']} ring variables{extra}")  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "system_slow.json").write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
