"""Markdown table of the agreement checks recorded by `bounds.agree` (see docs/testing.md).

    LIEAVG_TOLERANCE_AUDIT=audit.json python3 -m pytest -q -m "slow or not slow"
    python3 tests/tolerance_report.py audit.json > table.md

Exit status 1 where a check breaks the audit's rules (bounds.py): a tolerance more than
MAX_SLACK times its bound, a tolerance without a bound within MIN_MARGIN of its measurement, or a
measurement above its own bound.
"""

from __future__ import annotations

import json
import sys

from bounds import MAX_SLACK, MIN_MARGIN


def _g(x):
    return "-" if x is None else f"{x:.2g}"


def verdict(r: dict) -> str:
    b, m, t = r["bound"], r["measured"], r["tol"]
    if b is None:
        return "ok" if t >= MIN_MARGIN * m else f"tolerance within {MIN_MARGIN:g}x, no bound"
    if m > b:
        return "measured above its bound"
    return "ok" if t <= MAX_SLACK * b else f"tolerance over {MAX_SLACK:g}x its bound"


def main(path: str) -> int:
    with open(path) as fh:
        records = json.load(fh)
    worst: dict[tuple, dict] = {}
    for r in records:  # one row per check: its largest measured/tolerance over repetitions
        key = (r["test"], r["label"])
        old = worst.get(key)
        if old is None or r["measured"] / r["tol"] > old["measured"] / old["tol"]:
            worst[key] = r
    print("| test | check | bound from | bound | measured | tolerance | audit |")
    print("|---|---|---|---|---|---|---|")
    bad = 0
    for (test, label), r in sorted(worst.items()):
        v = verdict(r)
        bad += v != "ok"
        name = test.split("::", 1)[-1]
        print(f"| `{name}` | {label} | {r['why']} | {_g(r['bound'])} | {_g(r['measured'])} | "
              f"{_g(r['tol'])} | {v} |")  # fmt: skip
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
