"""A rotor whose inertia depends on its angle (H = p^2 / (2 I0 (1 + kappa q^2)) + kspring q^2 / 2)
driving a slow variable E' = eps p^2 / I0: the full system and the averaged one through the
generated C, over 1000 fast periods, and the first-order averaging bound on their difference.

    python3 examples/variable_inertia.py [--order N] [--eps EPS] [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

import lieavg


def run(order: int = 8, eps: float = 1e-3, q0: float = 0.3, periods: float = 1000.37) -> dict:
    system = lieavg.systems.variable_inertia(eps=eps)
    averaged = system.averaged(order)
    J, psi = averaged.to_mean(q0, 0.0)
    omega = averaged.frequency(J)
    t_end = periods * 2 * math.pi / omega
    ts = np.linspace(0.0, t_end, 2001)
    start = {"q": q0, "p": 0.0, "E": 0.0}
    full = system.simulate("full", initial=start, t_end=t_end, tol=1e-11, t_eval=ts)
    avg = system.simulate("averaged", order=order, initial=start, t_end=t_end, tol=1e-11,
                          t_eval=ts)  # fmt: skip
    E_full = full.states[:, full.state_names.index("E")]
    E_avg = avg.states[:, avg.state_names.index("E")]
    # E - E_avg = (eps / omega) * (integral of the oscillating part of p^2 / I0 over psi)
    angles = 2 * np.pi * np.arange(512) / 512
    _, p = averaged.osculating_on_torus(J, angles)
    g = p**2  # I0 = 1
    bound = eps / omega * math.pi * float(np.max(np.abs(g - g.mean())))
    return {"system": "variable_inertia", "order": order, "eps": eps, "J": J, "omega": omega,
            "t_end": t_end, "E_full_end": float(E_full[-1]), "E_averaged_end": float(E_avg[-1]),
            "max_difference": float(np.max(np.abs(E_full - E_avg))), "first_order_bound": bound,
            "full_steps": full.steps, "averaged_steps": avg.steps}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--order", type=int, default=8, help="averaging order N (default 8)")
    ap.add_argument("--eps", type=float, default=1e-3, help="slow rate eps (default 1e-3)")
    ap.add_argument("--out", help="write the results as JSON here")
    args = ap.parse_args(argv)
    r = run(args.order, args.eps)
    print(f"E at the end: full {r['E_full_end']:.10f}, averaged {r['E_averaged_end']:.10f}")
    print(
        f"max |E_full - E_averaged| = {r['max_difference']:.2e} "
        f"(first-order bound {r['first_order_bound']:.2e})"
    )
    print(f"steps: full {r['full_steps']}, averaged {r['averaged_steps']}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(r, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
