"""What the slowly varying gravity-gradient series cost from a cold cache: the normal form
alone (`lieavg series --gg --order N --eps-order K`, as a user runs it) and the whole averaged
model as `compare` builds it (normal form, both area factors, <Phibar>, both maps).

    python bench/series_engine.py [--cases 12:3,8:4] [--repeat 1] [--out bench/results]

Each measurement is a new process with its own empty cache folder (XDG_CACHE_HOME), timed
with its peak memory by /usr/bin/time. Writes ``<out>/series_engine.json`` (CPU and
instruction set recorded) and prints a table.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from report import write_report  # noqa: E402

WHOLE = r"""
import sys
from lieavg.symbolic import averaged
from lieavg.symbolic.averaged_model import averaged_model
N, K = int(sys.argv[1]), int(sys.argv[2])
averaged_model(N, gg=True, eps_order=K)
averaged.coordinate_maps(N, gg=True, eps_order=K)
"""


def timed(cmd: list[str]) -> dict:
    """Wall seconds and peak resident MB of ``cmd`` on an empty cache."""
    with tempfile.TemporaryDirectory() as cache, tempfile.NamedTemporaryFile() as out:
        env = dict(os.environ, XDG_CACHE_HOME=cache)
        subprocess.run(["/usr/bin/time", "-f", "%e %M", "-o", out.name, *cmd], env=env,
                       check=True, capture_output=True)  # fmt: skip
        wall, kb = Path(out.name).read_text().split()[-2:]
    return {"wall_s": float(wall), "peak_mb": int(kb) / 1024}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="12:3,8:4", help="order:eps_order pairs")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    args = ap.parse_args(argv)
    result: dict = {"runs": []}
    for case in args.cases.split(","):
        N, K = (int(v) for v in case.split(":"))
        for _ in range(args.repeat):
            nf = timed(["lieavg", "series", "--gg", "--order", str(N), "--eps-order", str(K),
                        "--json"])  # fmt: skip
            whole = timed([sys.executable, "-c", WHOLE, str(N), str(K)])
            result["runs"].append({"order": N, "eps_order": K, "normal_form": nf,
                                   "whole_model": whole})  # fmt: skip
            print(
                f"order {N} K {K}: normal form {nf['wall_s']:.1f} s ({nf['peak_mb']:.0f} MB), "
                f"whole model {whole['wall_s']:.1f} s ({whole['peak_mb']:.0f} MB)"
            )
    write_report("series_engine", args.out, result)  # with the date, CPU and instruction set
    return 0


if __name__ == "__main__":
    sys.exit(main())
