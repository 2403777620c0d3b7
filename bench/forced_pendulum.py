"""The resonant normal form against the full integration: the pendulum forced near 1:1.

H = p^2/2 + (1 - cos q) + eps q cos M, M' = Omega = 0.95, eps = 1e-3, over 1000 fast periods
from (q, p) = (0, P) for each P: the full run through the generated C, mapped to the mean
action by each form's `to_mean`, against the averaged run of the resonant (1:1) and the
non-resonant form at each order. Reports the libration's amplitude and period errors and the
cost of each form (derivation, maps and run, in this process, from a cold cache). Then, from
(0, 0.8), a sweep of Omega: what `resonance="auto"` picks, and each form's largest mean-action
difference from the full run over the same span.

    python bench/forced_pendulum.py [--orders 4,6,8] [--starts 0.8,0.95,1.05]
                                    [--sweep 0.6,...,1.6] [--sweep-order 4] [--out DIR]

Writes ``<out>/forced_pendulum.json`` (CPU and instruction set recorded).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report import write_report  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--orders", default="4,6,8")
    ap.add_argument("--starts", default="0.8,0.95,1.05")
    ap.add_argument("--sweep", default="0.6,0.8,0.88,0.95,0.99,1.02,1.1,1.3,1.6")
    ap.add_argument("--sweep-order", type=int, default=4)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    args = ap.parse_args(argv)
    os.environ["XDG_CACHE_HOME"] = tempfile.mkdtemp()  # a cold cache
    from test_forced import T_END, _libration, forced_pendulum

    times = np.linspace(0, T_END, 8001)
    S = forced_pendulum()
    rows = []
    for p_start in (float(x) for x in args.starts.split(",")):
        start = {"q": 0.0, "p": p_start, "M": 0.0}
        full = S.simulate("full", initial=start, t_end=T_END, t_eval=times, tol=1e-11)
        for order in (int(x) for x in args.orders.split(",")):
            for res in ((1, 1), None):
                t0 = time.perf_counter()
                av = S.averaged(order, resonance=res)
                run = S.simulate("averaged", order=order, resonance=res, initial=start,
                                 t_end=T_END, t_eval=times, tol=1e-11)  # fmt: skip
                seconds = time.perf_counter() - t0
                J_full = av.to_mean(*full.states.T)[0]
                amp_f, per_f = _libration(times, J_full)
                amp_a, per_a = _libration(times, run.states[:, 0])
                row = {"p_start": p_start, "order": order, "normal_form": run.normal_form,
                       "libration_full": amp_f, "libration_averaged": amp_a,
                       "amplitude_rel_error": abs(amp_a / amp_f - 1),
                       "period_full": per_f,
                       "period_rel_error": abs(per_a / per_f - 1) if amp_a > 0 else None,
                       "max_J_difference": float(np.abs(J_full - run.states[:, 0]).max()),
                       "derive_and_run_s": seconds}  # fmt: skip
                rows.append(row)
    sweep = []
    from lieavg.symbolic.forced_system import choose_resonance

    start = {"q": 0.0, "p": 0.8, "M": 0.0}
    span = np.linspace(0, T_END, 2001)
    for omega in (float(x) for x in args.sweep.split(",")):
        Sw = forced_pendulum(omega=omega)
        full = Sw.simulate("full", initial=start, t_end=T_END, t_eval=span, tol=1e-11)
        row = {"Omega": omega, "auto": choose_resonance(Sw, args.sweep_order, start, {})}
        for res in ((1, 1), None):
            av = Sw.averaged(args.sweep_order, resonance=res)
            run = Sw.simulate("averaged", order=args.sweep_order, resonance=res,
                              initial=start, t_end=T_END, t_eval=span, tol=1e-11)  # fmt: skip
            J_full = av.to_mean(*full.states.T)[0]
            row[f"max_J_difference_{run.normal_form.replace(' ', '_').replace(':', '_')}"] = (
                float(np.abs(J_full - run.states[:, 0]).max()))  # fmt: skip
        sweep.append(row)
        print(row, flush=True)
    write_report("forced_pendulum", args.out, {"t_end": T_END, "runs": rows,
                                              "auto_sweep": sweep})  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
