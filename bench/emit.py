"""Benchmark of the C emission of a model: `emit_c.emit_c` with the terms collected by monomial
(`codegen_common._terms_by_monomial`, today's) against the baseline, the same collection
through sp.Poly, in the same run.

Prints one JSON object. Each measurement runs in a fresh subprocess with the model derived
first and not timed (the derivation is the series stage's cost, warm in the cache after the
first run), so SymPy's own cache is cold for the emission as it is in a user's `generate`.
The two routes' C is compared: it must be the same text.

    python bench/emit.py [--models averaged_n8_gg_k2 full_piecewise] [--repeats 2]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
from pathlib import Path

RUN = r"""
import hashlib, json, sys, time
import sympy as sp
from lieavg.symbolic import codegen_common, emit_c
from lieavg.symbolic.averaged_model import averaged_model
from lieavg.symbolic.model import MODELS
name, route = sys.argv[1], sys.argv[2]
if name in MODELS:
    model = MODELS[name]()
else:  # averaged_n<N>[_gg[_k<K>]]
    parts = name.split("_")
    K = int(parts[3][1:]) if len(parts) > 3 else 0
    model = averaged_model(int(parts[1][1:]), gg="gg" in parts, eps_order=K)
if route == "poly":
    codegen_common._terms_by_monomial = lambda e, gens: sorted(
        sp.Poly(e, *gens).terms(), key=lambda mc: mc[0])
t0 = time.perf_counter()
sources = emit_c.emit_c(model)
seconds = time.perf_counter() - t0
digest = hashlib.sha256("".join(sources[k] for k in sorted(sources)).encode()).hexdigest()
print(json.dumps({"seconds": seconds, "sha256": digest}))
"""


def measure(name: str, route: str) -> dict:
    out = subprocess.run([sys.executable, "-c", RUN, name, route], capture_output=True,
                         text=True, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def cpu() -> str:
    """The processor, and whether it has AVX-512 (benchmarks differ between sessions' CPUs)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor() or platform.machine()
    name = next((ln.split(":", 1)[1].strip() for ln in text.splitlines()
                 if ln.startswith("model name")), platform.machine())  # fmt: skip
    return f"{name}, {'AVX-512' if ' avx512f' in text else 'no AVX-512'}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=["averaged_n8_gg_k2", "full_piecewise"])
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    rows = []
    for name in args.models:
        measure(name, "poly")  # derives the model into the cache, untimed
        runs = {route: [measure(name, route) for _ in range(args.repeats)]
                for route in ("poly", "monomials")}  # fmt: skip
        digests = {r["sha256"] for rs in runs.values() for r in rs}
        best = {route: min(r["seconds"] for r in rs) for route, rs in runs.items()}
        rows.append({"model": name, "poly_s": [r["seconds"] for r in runs["poly"]],
                     "monomials_s": [r["seconds"] for r in runs["monomials"]],
                     "speedup_best": best["poly"] / best["monomials"],
                     "same_c": len(digests) == 1})  # fmt: skip
    print(json.dumps({"bench": "emit", "cpu": cpu(),
                      "python": platform.python_version(), "rows": rows}, indent=2))  # fmt: skip
    return 0 if all(r["same_c"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
