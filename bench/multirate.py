"""What a multi-rate Taylor kernel could gain on the paper's experiment: the nodes that depend on
the orbit alone (r^2 terms, r^-3, r^-5, atan2(y, x), the Sun's sin/cos and the products of
these) cut at a fixed slow order Q, the attitude's at the full order p.

    python bench/multirate.py [--years 1] [--ics 16] [--tol 1e-12] [--orders 0,16,15,14,12]
                              [--out bench/results]

The cut is made in the decomposition itself (each slow node's degree bound set to Q), so the
kernel compiled for order p drops those recurrences' terms outright: no check, no error
control. That is the most any multi-rate scheme can save here; an error-controlled one adds its
checks on top. Q = 0 is the kernel as it ships. For each Q: s per trajectory-year (one core,
16 initial conditions over j at alpha 45 deg, full_g with the gravity gradient, the
order-specialized 8-lane kernel; best of ``--repeats`` rounds, each running every variant in
turn) and the largest position error after the span against the long-double references of
bench/experiment.py (computed there when missing, and kept). Writes ``<out>/multirate.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from experiment import aperture, initial_conditions, max_position_error, reference  # noqa: E402
from report import write_report  # noqa: E402

from lieavg.runtime.taylor import TaylorIntegrator  # noqa: E402
from lieavg.symbolic import emit_taylor  # noqa: E402
from lieavg.symbolic.registry import model_key, model_object  # noqa: E402
from lieavg.symbolic.taylor_decompose import INF  # noqa: E402

CUT_OPS = {"sqr", "mul", "pow", "div", "sqrt", "atan2", "sin", "cos", "exp"}
ORBIT_STATES = ("x", "y", "vx", "vy", "lam")  # the slow states: the orbit, the Sun's longitude


def cut_at(d, slow: set[int], q: int):
    """The decomposition ``d`` with every convolution node that depends on the states ``slow``
    alone given degree bound q (its coefficients above q are then never computed)."""
    only: list[bool] = []
    for nd in d.nodes:
        if nd.op == "var":
            only.append(nd.state in slow)
        elif nd.op == "const":
            only.append(True)
        else:
            only.append(all(only[a] for a in nd.args))
    nodes = [
        dataclasses.replace(nd, degree=q) if only[i] and nd.op in CUT_OPS and nd.degree >= INF
        else nd
        for i, nd in enumerate(d.nodes)
    ]  # fmt: skip
    cut = sum(a is not b for a, b in zip(nodes, d.nodes, strict=True))
    return dataclasses.replace(d, nodes=nodes), cut


def integrator_cut_at(q: int) -> tuple[TaylorIntegrator, int]:
    """full_g's Taylor integrator with the slow nodes cut at q (0: as shipped), emitted here
    (not through the source cache, which knows nothing of the cut)."""
    m = model_object(model_key("full_g"))
    slow = {m.state_names.index(s) for s in ORBIT_STATES}
    original, cut = emit_taylor.decompose, [0]

    def decompose(states, params, rhs, outs, **kw):
        d = original(states, params, rhs, outs, **kw)
        if q:
            d, cut[0] = cut_at(d, slow, q)
        return d

    emit_taylor.decompose = decompose
    try:
        single = emit_taylor.taylor_source(m, lanes=1)
        batch = emit_taylor.taylor_source(m, lanes=8, with_coeffs=False)
    finally:
        emit_taylor.decompose = original
    return TaylorIntegrator(single, batch, model=m, lanes=8), cut[0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--years", type=float, default=1.0)
    ap.add_argument("--ics", type=int, default=16)
    ap.add_argument("--tol", type=float, default=1e-12)
    ap.add_argument("--orders", default="0,16,14,12,0",
                    help="slow orders Q (0: no cut; twice, for the run-to-run spread)")  # fmt: skip
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    args = ap.parse_args(argv)
    p, pars, span = aperture(45.0, args.years)
    js, y0s = initial_conditions(p, args.ics)  # as bench/experiment.py
    ref = reference(y0s, pars, span, Path(args.out) / "references")
    tol, variants = args.tol, []
    for q in (int(v) for v in args.orders.split(",")):
        tay, cut = integrator_cut_at(q)
        tay.run_batch(y0s[:1], pars, span * 1e-3, rtol=tol, atol=tol, threads=1, specialize=True)
        variants.append((q, tay, cut))
    best = [np.inf] * len(variants)
    ends: list[list] = [[] for _ in variants]
    for _ in range(args.repeats):  # the variants in turn, so a change of machine speed hits all
        for i, (_, tay, _) in enumerate(variants):
            t0 = time.perf_counter()
            trs = tay.run_batch(y0s, pars, span, rtol=tol, atol=tol, threads=1, specialize=True)
            best[i] = min(best[i], time.perf_counter() - t0)
            ends[i] = trs
    rows = []
    for (q, tay, cut), b, trs in zip(variants, best, ends, strict=True):
        steps = sum(t.steps for t in trs) / len(trs)
        rows.append({"slow_order": q or None, "order": tay.order_for(tol, tol), "nodes_cut": cut,
                     "s_per_traj_year": b / len(y0s) / args.years,
                     "pos_error": max_position_error([t.y_end for t in trs], ref),
                     "steps_per_traj_year": steps / args.years})  # fmt: skip
        print(f"  Q {q}: {rows[-1]}", file=sys.stderr)
    base = rows[0]["s_per_traj_year"] if rows and rows[0]["slow_order"] is None else np.nan
    for r in rows:
        r["ratio_vs_uncut"] = r["s_per_traj_year"] / base
    write_report("multirate", args.out, {"alpha_deg": 45.0, "years": args.years,
                                         "ics": args.ics, "tol": tol, "rows": rows})  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
