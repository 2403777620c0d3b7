"""The plain pendulum as a lieavg.System: its frequency to averaging order N at a few
amplitudes, against the exact one from the complete elliptic integral K.

    python3 examples/pendulum.py [--order N] [--out results.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import lieavg


def run(order: int = 20, m: float = 1.0, g: float = 9.81, l: float = 1.0) -> dict:  # noqa: E741
    from scipy.special import ellipk

    system = lieavg.systems.pendulum(m=m, g=g, l=l)
    averaged = system.averaged(order)
    omega0 = math.sqrt(g / l)
    rows = []
    for amplitude in (0.1, 0.5, 1.0, 1.5):
        J, _ = averaged.to_mean(amplitude, 0.0)
        exact = math.pi * omega0 / (2 * ellipk(math.sin(amplitude / 2) ** 2))
        series = averaged.frequency(J)
        rows.append({"amplitude_rad": amplitude, "J": J, "omega_series": series,
                     "omega_exact": exact, "relative_error": series / exact - 1})  # fmt: skip
    return {"system": "pendulum", "order": order, "normal_form": str(averaged.normal_form()),
            "rows": rows}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--order", type=int, default=20, help="averaging order N (default 20)")
    ap.add_argument("--out", help="write the results as JSON here")
    args = ap.parse_args(argv)
    result = run(args.order)
    for r in result["rows"]:
        print(
            f"amplitude {r['amplitude_rad']:4.2f} rad  J {r['J']:.6f}  "
            f"omega {r['omega_series']:.15f}  exact {r['omega_exact']:.15f}  "
            f"rel. error {r['relative_error']:+.1e}"
        )
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
