"""The slow-rate corrections with the gravity gradient on: the order study per eps order and
the mean action's drift along the same full runs (docs/results.md).

    python bench/adiabatic.py [--alphas 45,60] [--ics 8] [--years 1] [--orders 1,2,4,8]
                              [--eps-order 2] [--drift-orders 0,1,2,3] [--drift-order-n 8]
                              [--out bench/results]

For each aperture: ``lieavg compare --gg --eps-order K`` (its runs kept in
``<out>/adiabatic-runs/alpha<A>/``, resumable), then J_mean_drift and J_mean_trend of each of
its full runs for every eps order of ``--drift-orders``, with the order-(``--drift-order-n``,
K) mean-action map (`runtime.simulate.mean_action_drift`, what ``simulate --model full --json``
reports). Writes ``<out>/adiabatic.json`` (the compare rows and the drift table; CPU and
instruction set recorded) and prints a summary.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from lieavg.runtime import api, isa
from lieavg.runtime import simulate as sim
from lieavg.runtime.case import paper
from lieavg.runtime.commands._common import json_text
from lieavg.runtime.studies import Run


def _ints(text: str) -> list[int]:
    return [int(v) for v in text.split(",") if v.strip()]


def drift_table(runs_folder: Path, alpha: float, js: list[int], orders: list[int], n: int):
    """{j: {K: {J_mean_drift, J_mean_trend, J_mean}}} from the study's stored full runs."""
    case = paper().replace(alpha_deg=alpha)
    out: dict[int, dict[int, dict]] = {}
    for j in js:
        run = Run({}, runs_folder / f"full_g_a{alpha:g}_j{j:03d}_order8.npz")
        records = run.records
        out[j] = {}
        for K in orders:
            task = api.make_task(case, "full", j=j, order=n, eps_order=K)
            out[j][K] = sim.mean_action_drift(task, records, sim.prepare(task)["pars"])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--alphas", default="45,60")
    ap.add_argument("--ics", type=int, default=8)
    ap.add_argument("--years", type=float, default=1.0)
    ap.add_argument("--orders", default="1,2,4,8")
    ap.add_argument("--eps-order", type=int, default=2)
    ap.add_argument("--drift-orders", default="0,1,2,3")
    ap.add_argument("--drift-order-n", type=int, default=8)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    args = ap.parse_args(argv)
    result: dict = {"cpu": isa.cpu_model(), "isa": sorted(isa.features()),
                    "years": args.years, "ics": args.ics, "apertures": {}}  # fmt: skip
    for alpha in [float(a) for a in args.alphas.split(",")]:
        folder = args.out / "adiabatic-runs" / f"alpha{alpha:g}"
        t0 = time.perf_counter()
        study = api.compare(paper().replace(alpha_deg=alpha), _ints(args.orders), ics=args.ics,
                            years=args.years, gg=True, eps_order=args.eps_order,
                            out=folder).to_dict()  # fmt: skip
        seconds = time.perf_counter() - t0
        runs = next(folder.glob("runs-*"))
        drifts = drift_table(runs, alpha, study["js"], _ints(args.drift_orders), args.drift_order_n)
        result["apertures"][f"{alpha:g}"] = {
            "compare_seconds": seconds,
            "compare": study,
            "J_mean_drift": {str(j): {str(k): v for k, v in d.items()} for j, d in drifts.items()},
        }
        print(f"alpha {alpha:g}: compare {seconds:.0f} s", file=sys.stderr)
        for j, d in drifts.items():
            cells = "  ".join(f"K{k} {v['J_mean_drift']:.2e}" for k, v in d.items())
            print(f"  j={j:3d}  {cells}", file=sys.stderr)
    args.out.mkdir(parents=True, exist_ok=True)
    text = json_text(result)  # strict JSON: non-finite values are null
    (args.out / "adiabatic.json").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
