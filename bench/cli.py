"""Start-up benchmark: wall time of CLI commands as a user runs them, each a separate process.

    python bench/cli.py [--repeats 5] [--json]

For each command: the cold time (an empty cache folder: derivation, code generation and
compilation included) once, and the median of ``--repeats`` warm runs (the same cache folder,
filled by the cold run). The default cache is not touched: both use a temporary
``XDG_CACHE_HOME``. The baseline in the same run is ``python -c pass`` (the interpreter's own
start-up), so the ratios stand across machines.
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

COMMANDS = {
    "constants": ["constants", "--json"],
    "area-factor --order 8": ["area-factor", "--order", "8", "--action", "0.05", "--json"],
    "simulate --model full --years 0.01": [
        "simulate", "--model", "full", "--j", "0", "--years", "0.01", "--json",
    ],
    "simulate --model averaged --years 0.01": [
        "simulate", "--model", "averaged", "--j", "0", "--years", "0.01", "--json",
    ],
}  # fmt: skip


def wall(argv: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, check=False)
    dt = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed: {proc.stderr.strip()}")
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    args = ap.parse_args()
    cli = [sys.executable, "-m", "lieavg.runtime.cli"]
    results = {}
    with tempfile.TemporaryDirectory(prefix="lieavg-bench-cli-") as cache:
        env = os.environ | {"XDG_CACHE_HOME": cache}
        base = statistics.median(
            wall([sys.executable, "-c", "pass"], env) for _ in range(args.repeats)
        )
        for name, argv in COMMANDS.items():
            cold = wall(cli + argv, env)
            warm = [wall(cli + argv, env) for _ in range(args.repeats)]
            results[name] = {"cold_s": cold, "warm_median_s": statistics.median(warm),
                             "warm_s": warm, "warm_over_python_startup":
                             statistics.median(warm) / base}  # fmt: skip
            if not args.json:
                print(f"{name:<42} cold {cold:7.2f} s   warm {statistics.median(warm):6.2f} s",
                      file=sys.stderr)  # fmt: skip
    out = {"python_startup_s": base, "commands": results, "repeats": args.repeats,
           "machine": isa.describe()}  # fmt: skip
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
