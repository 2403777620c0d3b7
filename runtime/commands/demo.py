"""``lieavg demo``: the README's main job on its embedded default.

Derives the model from first principles, checks it against the paper's printed formulas where
they are right, and prints Tables 2-3 of the paper recomputed from the derivation.
"""

from __future__ import annotations

import argparse
import time

NAME = "demo"
HELP = "derive the model, print its summary and the paper's Tables 2-3"
ORDER = 0

TABLE_ALPHAS = (35.0, 40.0, 45.0, 60.0)
TABLE_ROWS = ("c1", "c2", "c3", "c4", "eps", "time_unit_s")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--eta", type=float, default=0.8, help="reflectance (default 0.8)")


def model_summary() -> list[str]:
    import sympy as sp

    from lieavg.symbolic import model
    from lieavg.symbolic.derivation import torque_coefficients

    tc = torque_coefficients()
    g = model.full_g()
    a_u, a_perp = model.srp_factors_g()
    lines = [
        "Derived from Eq. 1-3 and the two-panel geometry (docs/model.md):",
        f"  k11 = {sp.factor(tc.k11)}",
        f"  k20 = {sp.factor(tc.k20)}",
        f"  k02 = {sp.factor(tc.k02)}",
        "  M1(phi), both panels lit        = " + str(tc.M1_both),
        "  M1(phi), one panel (alpha<phi<pi-alpha) = " + str(tc.M1_minus_only),
        f"  SRP factor along u (G)   a_u    = {sp.simplify(sp.fu(a_u))}",
        f"  SRP factor along u_perp  a_perp = {sp.simplify(sp.fu(a_perp))}",
        f"  K_eps in G = {model.fast_hamiltonian_g()}",
        f"Model {g.name}: states {', '.join(g.state_names)}; params {', '.join(g.param_names)}",
    ]
    lines += [f"  {s}' = {e}" for s, e in zip(g.state_names, g.rhs, strict=True)][:2]
    return lines


def tables(eta: float) -> list[str]:
    from lieavg.runtime.commands.constants import compute

    cols = [compute(a, 0.0, eta) for a in TABLE_ALPHAS]
    head = "              " + "".join(f"alpha={a:>4.0f} deg, d=0 m   " for a in TABLE_ALPHAS)
    lines = ["Tables 2-3 (recomputed):", head]
    for row in TABLE_ROWS:
        label = "time unit s" if row == "time_unit_s" else row
        lines.append(f"  {label:<12}" + "".join(f"{c[row]:<26.15e}" for c in cols))
    return lines


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    print("\n".join(model_summary()))
    print()
    print("\n".join(tables(args.eta)))
    print(f"\n(done in {time.perf_counter() - start:.1f} s)")
    return 0
