"""What a lieavg.System costs: deriving and emitting a worked system from a cold cache at
averaging orders 8 and 20 (normalization, the averaged model's rhs, its C integrator source and
the compiled library), then a warm `System.averaged` in a new process on the same cache, and
the full and averaged runs over 1000 fast periods.

    python bench/system.py [--orders 8,20] [--systems variable_inertia,off_origin]
                           [--out bench/results]

Each measurement runs in a new Python process with its own empty cache folder
(XDG_CACHE_HOME), so nothing is shared with earlier runs. Writes ``<out>/system.json`` (CPU and
instruction set recorded) and prints a table.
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

CHILD = r"""
import json, math, sys, time
t0 = time.perf_counter()
import lieavg
from lieavg.runtime.system_run import _compiled
def off_origin():
    # no symmetry, a cross term, a q-dependent inertia, the equilibrium at (2/5, -7/10)
    import sympy as sp
    q, p = sp.symbols("q p", real=True)
    kappa = sp.Symbol("kappa", positive=True)
    x, y = q - sp.Rational(2, 5), p + sp.Rational(7, 10)
    H = y**2 / (2 * (1 + kappa * x**2)) + sp.Rational(5, 4) * (1 - sp.cos(x)) + x * y / 2 + x**3 / 5
    return lieavg.System(fast=(q, p), hamiltonian=H, parameters={kappa: 1 / 3},
                         equilibrium={q: sp.Rational(2, 5), p: sp.Rational(-7, 10)},
                         name="off_origin")
system = off_origin() if sys.argv[1] == "off_origin" else getattr(lieavg.systems, sys.argv[1])()
order, stage = int(sys.argv[2]), sys.argv[3]
t1 = time.perf_counter()
averaged = system.averaged(order)
t2 = time.perf_counter()
out = {"import_s": t1 - t0, "averaged_s": t2 - t1}
if stage == "cold":
    model = averaged.model
    t3 = time.perf_counter()
    _compiled(model, "dop853")
    t4 = time.perf_counter()
    out |= {"model_s": t3 - t2, "emit_and_compile_s": t4 - t3}
    q0, p0 = averaged.to_osculating(0.0, 0.0)
    J, _ = averaged.to_mean(q0 + 0.3, p0)
    T = 2 * math.pi / averaged.frequency(J)
    start = {"q": q0 + 0.3, "p": p0, **{z.name: 0.0 for z in system.slow}}
    for name in ("full", "averaged"):
        t5 = time.perf_counter()
        r = system.simulate(name, order=order if name == "averaged" else None, initial=start,
                            t_end=1000 * T, tol=1e-11)
        out[f"run_{name}_s"] = time.perf_counter() - t5
        out[f"run_{name}_steps"] = r.steps
out["total_s"] = time.perf_counter() - t0
print(json.dumps(out))
"""


def child(system: str, order: int, stage: str, cache: str) -> dict:
    env = dict(os.environ, XDG_CACHE_HOME=cache)
    proc = subprocess.run([sys.executable, "-c", CHILD, system, str(order), stage], env=env,
                          capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    from lieavg.runtime import isa

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--orders", default="8,20")
    ap.add_argument(
        "--systems",
        default="variable_inertia,off_origin",
        help="worked systems of lieavg.systems, or off_origin (defined here)",
    )
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    args = ap.parse_args(argv)
    result: dict = {"cpu": isa.cpu_model(), "isa": sorted(isa.features()), "systems": {}}
    for name, order in ((n, int(v)) for n in args.systems.split(",")
                        for v in args.orders.split(",")):  # fmt: skip
        with tempfile.TemporaryDirectory() as cache:
            start = time.perf_counter()
            cold = child(name, order, "cold", cache)
            cold["wall_s"] = time.perf_counter() - start
            warm = child(name, order, "warm", cache)
        result["systems"].setdefault(name, {})[str(order)] = {"cold": cold, "warm": warm}
        print(
            f"{name} order {order:2d}: cold averaged {cold['averaged_s']:.2f} s, model "
            f"{cold['model_s']:.2f} s, emit+compile {cold['emit_and_compile_s']:.2f} s, "
            f"process {cold['wall_s']:.1f} s; warm averaged {warm['averaged_s']:.3f} s; "
            f"runs full {cold['run_full_s']:.2f} s / averaged {cold['run_averaged_s']:.2f} s"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "system.json").write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
