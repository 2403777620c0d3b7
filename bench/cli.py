"""Start-up benchmark: wall time of CLI commands as a user runs them, each a separate process.

    python bench/cli.py [--repeats 5] [--baseline-python PY] [--json]

For each command: the cold time (a cache folder that only the commands before it filled: the
first command pays the derivation, each its own code generation and compilation) once, and the
median of ``--repeats`` warm runs. The default cache is not touched: a temporary
``XDG_CACHE_HOME`` serves each interpreter. Baselines measured in the same run: ``python -c
pass`` (the interpreter's own start-up) and, with ``--baseline-python``, the same commands
through another installation of lieavg (an earlier version), reported as warm-time ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

from lieavg.runtime import isa

# --alpha 45 everywhere: the paper's case, in a form earlier versions accept too
COMMANDS = {
    "constants": ["constants", "--alpha", "45", "--json"],
    "area-factor --order 8": [
        "area-factor", "--alpha", "45", "--order", "8", "--action", "0.05", "--json",
    ],
    "simulate --model full --years 0.01": [
        "simulate", "--model", "full", "--alpha", "45", "--j", "0", "--years", "0.01", "--json",
    ],
    "simulate --model averaged --years 0.01": [
        "simulate", "--model", "averaged", "--alpha", "45", "--j", "0", "--years", "0.01",
        "--json",
    ],
}  # fmt: skip


def wall(argv: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, check=False)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed: {proc.stderr.strip()}")
    return dt


def measure(python: str, repeats: int, verbose: bool) -> dict:
    cli = [python, "-m", "lieavg.runtime.cli"]
    results = {}
    with tempfile.TemporaryDirectory(prefix="lieavg-bench-cli-") as cache:
        env = os.environ | {"XDG_CACHE_HOME": cache}
        for name, argv in COMMANDS.items():
            cold = wall(cli + argv, env)
            warm = [wall(cli + argv, env) for _ in range(repeats)]
            results[name] = {"cold_s": cold, "warm_median_s": statistics.median(warm),
                             "warm_s": warm}  # fmt: skip
            if verbose:
                print(f"{python}: {name:<40} cold {cold:7.2f} s   warm "
                      f"{statistics.median(warm):6.2f} s", file=sys.stderr)  # fmt: skip
    return results


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline-python", help="an interpreter with another lieavg installed")
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    args = ap.parse_args()
    env = dict(os.environ)
    base = statistics.median(wall([sys.executable, "-c", "pass"], env) for _ in range(args.repeats))
    results = measure(sys.executable, args.repeats, not args.json)
    for r in results.values():
        r["warm_over_python_startup"] = r["warm_median_s"] / base
    out = {"python_startup_s": base, "commands": results, "repeats": args.repeats,
           "machine": isa.describe()}  # fmt: skip
    if args.baseline_python:
        old = measure(args.baseline_python, args.repeats, not args.json)
        out["baseline"] = {"python": args.baseline_python, "commands": old}
        for name, r in results.items():
            r["warm_speedup_vs_baseline"] = old[name]["warm_median_s"] / r["warm_median_s"]
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
