"""The pendulum forced near its 1:1 resonance (`lieavg.systems.forced_pendulum`): the full run
against the resonant and the non-resonant averaged models over 1000 fast periods, the mean
action of each, and the libration's amplitude and period; a figure of J(t).

    python3 examples/forced_pendulum.py [--order N] [--p0 P] [--out results.json]
                                        [--figure forced_pendulum.png]
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

import lieavg


def libration(t: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """(peak-to-peak amplitude, mean period between upward crossings of the mid level)."""
    y = x - 0.5 * (x.max() + x.min())
    up = np.where((y[:-1] < 0) & (y[1:] >= 0))[0]
    tc = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    return float(np.ptp(x)), float(np.diff(tc).mean()) if len(tc) > 2 else math.nan


def run(order: int = 6, p0: float = 1.05, periods: int = 1000) -> dict:
    S = lieavg.systems.forced_pendulum()
    start = {"q": 0.0, "p": p0, "M": 0.0}
    t_end = 2 * math.pi * periods
    ts = np.linspace(0.0, t_end, 4001)
    full = S.simulate("full", initial=start, t_end=t_end, t_eval=ts, tol=1e-11)
    out: dict = {"system": S.name, "order": order, "start": start, "t": ts.tolist(), "runs": {}}
    for resonance in ("auto", None):
        run = S.simulate("averaged", order=order, resonance=resonance, initial=start,
                         t_end=t_end, t_eval=ts, tol=1e-11)  # fmt: skip
        form = S.averaged(order, resonance=None if run.normal_form == "nonresonant" else (1, 1))
        J_full = form.to_mean(*full.states.T)[0]
        J_avg = run.states[:, run.state_names.index("J")]
        amp_f, per_f = libration(ts, J_full)
        amp_a, per_a = libration(ts, J_avg) if np.ptp(J_avg) > 0 else (0.0, math.nan)
        out["runs"][run.normal_form] = {
            "J_full": J_full.tolist(), "J_averaged": J_avg.tolist(),
            "libration_full": amp_f, "libration_averaged": amp_a,
            "period_full": per_f, "period_averaged": per_a,
            "max_J_difference": float(np.abs(J_full - J_avg).max()),
        }  # fmt: skip
    return out


def figure(result: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(result["t"]) / (2 * math.pi)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=False)
    for ax, (form, r) in zip(axes, result["runs"].items(), strict=True):
        ax.plot(t, r["J_full"], lw=1.0, label="full run, in this form's mean action")
        ax.plot(t, r["J_averaged"], "--", lw=1.2, label=f"averaged model ({form})")
        ax.set_xlabel("t / (2 pi) [linear periods]")
        ax.set_ylabel("mean action J")
        ax.set_title(f"{form}: max |dJ| = {r['max_J_difference']:.1e}")
        ax.legend(fontsize=8)
    fig.suptitle(f"forced pendulum near 1:1, order {result['order']}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--order", type=int, default=6)
    ap.add_argument("--p0", type=float, default=1.05)
    ap.add_argument("--out", default="forced_pendulum.json")
    ap.add_argument("--figure", default="forced_pendulum.png")
    args = ap.parse_args(argv)
    result = run(args.order, args.p0)
    with open(args.out, "w") as f:
        json.dump(result, f)
    figure(result, args.figure)
    for form, r in result["runs"].items():
        print(f"{form}: libration {r['libration_averaged']:.4g} (full {r['libration_full']:.4g}), "
              f"period {r['period_averaged']:.4g} (full {r['period_full']:.4g}), "
              f"max |dJ| {r['max_J_difference']:.2e}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
