"""One-year work-precision benchmark of the paper's experiment: lieavg against heyoka at
accuracy matched over the run's own span.

    python bench/experiment.py [--years 1] [--ics 16] [--alphas 45] [--reproduce-ics N]
                               [--quick] [--taylor-tols 1e-6,1e-12] [--out bench/results]

For each aperture: ``--ics`` initial conditions evenly over Eq. 36's j, the full system (full_g,
gravity gradient on) over ``--years``, the largest position error over the initial conditions
at the end of the span against a long-double reference (lieavg's Taylor integrator in long
double at tol 1e-19), every line on one core:
  lieavg_taylor_batch  the generated Taylor integrator in SIMD lanes (what ensembles run)
  lieavg_dop853        the generated DOP853, one trajectory per call
  heyoka               taylor_adaptive_batch at heyoka's native batch size (recommended SIMD
                       width), Sigma as a non-terminal event; with and without fast_math, the
                       faster kept per tolerance
ratio_vs_heyoka_1yr: lieavg's time at the accuracy heyoka reaches at tol 1e-12 over the same
span, read off lieavg's work-precision line (log-log interpolation), over heyoka's time.
The references take minutes (about 20 s per trajectory-year); they are kept in
``<out>/references/`` keyed by the hash of the long-double integrator's source, the
parameters, the initial conditions and the span, and reused.
``--reproduce-ics N`` also times ``lieavg reproduce all --ics N`` with every default, as a user
runs it, in a separate process (wall and CPU seconds).
Writes ``<out>/experiment.json`` and prints it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from taylor import heyoka_system, interp_time  # noqa: E402  (this folder's work-precision tools)

from lieavg.runtime import experiment as xp  # noqa: E402
from lieavg.runtime import isa  # noqa: E402
from lieavg.runtime.integrate import integrator  # noqa: E402
from lieavg.runtime.taylor import taylor_integrator  # noqa: E402
from lieavg.symbolic.parameters import SailParameters  # noqa: E402
from lieavg.symbolic.scaling import constants  # noqa: E402

TAYLOR_TOLS = (1e-6, 3e-7, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13)
DOP853_TOLS = (1e-10, 1e-12, 1e-14)
HEYOKA_TOLS = (1e-10, 1e-12, 1e-14)
REFERENCE_TOL = 1e-19


def aperture(alpha_deg: float, years: float):
    """(sail, model parameters, span in fast time) of the paper's case at ``alpha_deg``."""
    p = SailParameters.from_degrees(alpha_deg)
    c = constants(p)
    return p, xp.model_parameters(p, c), years * xp.year_fast(c)


def initial_conditions(p, ics: int) -> tuple[np.ndarray, np.ndarray]:
    """(js, initial states) of ``ics`` runs evenly over Eq. 36's j at the sail ``p``."""
    js = np.linspace(0, xp.N_PAPER_ICS - 1, ics).astype(int)
    return js, np.array([xp.full_initial_state(p, xp.phi0_of_index(int(j), p.alpha)) for j in js])


def max_position_error(ends, ref) -> float:
    return float(max(np.abs(e[2:4] - r[2:4]).max() for e, r in zip(ends, ref, strict=True)))


def reference(y0s, pars, span, folder: Path, model: str = "full_g") -> np.ndarray:
    """Final states of ``model``'s long-double runs, from ``folder`` when computed before."""
    ld = taylor_integrator(model, real="long double")
    key = hashlib.sha256(
        repr((ld.source.input_hash, REFERENCE_TOL, float(span), sorted(pars.items()))).encode()
        + np.ascontiguousarray(y0s).tobytes()
    ).hexdigest()[:24]
    path = folder / f"{model}_{key}.npz"
    if path.exists():
        with np.load(path) as z:
            return z["y_end"]
    start = time.perf_counter()
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        ends = list(
            pool.map(
                lambda y0: ld.run(y0, pars, span, rtol=REFERENCE_TOL, atol=REFERENCE_TOL).y_end, y0s
            )
        )
    ends = np.array(ends, dtype=float)
    folder.mkdir(parents=True, exist_ok=True)
    np.savez(path, y_end=ends, y0s=np.asarray(y0s), span=span)
    print(
        f"references: {len(y0s)} in {time.perf_counter() - start:.0f} s -> {path}", file=sys.stderr
    )
    return ends


def timed(fn):
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, time.process_time() - c0, out


def taylor_line(y0s, pars, span, ref, per_year, tols=TAYLOR_TOLS):
    tay = taylor_integrator("full_g")
    pts = []
    for tol in tols:

        def go(tol=tol):
            return tay.run_batch(y0s, pars, span, rtol=tol, atol=tol, threads=1, specialize=True)

        tay.run_batch(
            y0s[:1], pars, span * 1e-3, rtol=tol, atol=tol, threads=1, specialize=True
        )  # builds this order's kernel outside the timing
        w, _, trs = timed(go)
        pts.append(
            {
                "tol": tol,
                "s_per_traj_year": w / len(y0s) * per_year,
                "pos_error": max_position_error([t.y_end for t in trs], ref),
                "steps_per_traj_year": sum(t.steps for t in trs) / len(trs) * per_year,
            }
        )
        print(f"  taylor {tol:g}: {pts[-1]}", file=sys.stderr)
    return pts


def dop853_line(y0s, pars, span, ref, per_year):
    dop = integrator("full_g")
    pts = []
    for tol in DOP853_TOLS:
        w, _, trs = timed(
            lambda tol=tol: [dop.run(y0, pars, span, rtol=tol, atol=tol) for y0 in y0s]
        )
        pts.append(
            {
                "tol": tol,
                "s_per_traj_year": w / len(y0s) * per_year,
                "pos_error": max_position_error([t.y_end for t in trs], ref),
            }
        )
        print(f"  dop853 {tol:g}: {pts[-1]}", file=sys.stderr)
    return pts


def heyoka_line(y0s, pars, span, ref, per_year):
    """Each tolerance at the native batch size, with and without fast_math (faster kept)."""
    hy, hvars, sys_ = heyoka_system(pars)
    batch = int(hy.recommended_simd_size())
    n = len(y0s)
    chunks = [np.array(y0s[i : i + batch]) for i in range(0, n, batch)]
    pts = []
    for tol in HEYOKA_TOLS:
        best = None
        for fast in (False, True):

            def go(fast=fast, tol=tol):
                ends, t_total = [], 0.0
                for ch in chunks:
                    pad = np.vstack([ch] + [ch[-1:]] * (batch - len(ch)))  # a full last batch
                    ev = hy.nt_event_batch(hvars[2], lambda ta, t, d_sgn, bidx: None)
                    ta = hy.taylor_adaptive_batch(
                        sys_, pad.T.copy(), tol=tol, nt_events=[ev], fast_math=fast
                    )
                    t0 = time.perf_counter()
                    ta.propagate_until(span)
                    t_total += time.perf_counter() - t0
                    ends += list(ta.state.T.copy()[: len(ch)])
                return t_total, ends

            try:
                t_int, ends = go()
            except TypeError:  # a heyoka without fast_math
                continue
            pt = {
                "tol": tol,
                "fast_math": fast,
                "batch": batch,
                "s_per_traj_year": t_int / n * per_year,
                "pos_error": max_position_error(ends, ref),
            }
            print(f"  heyoka {tol:g}: {pt}", file=sys.stderr)
            if best is None or pt["s_per_traj_year"] < best["s_per_traj_year"]:
                best = pt
        pts.append(best)
    return pts


def reproduce_timing(ics: int) -> dict:
    """``lieavg reproduce all --ics N`` with its defaults, in a separate process."""
    with tempfile.TemporaryDirectory(prefix="lieavg-bench-") as tmp:
        cmd = [
            sys.executable,
            "-m",
            "lieavg.runtime.cli",
            "reproduce",
            "all",
            "--ics",
            str(ics),
            "--out",
            str(Path(tmp) / "out"),
        ]
        r0 = os.times()
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        r1 = os.times()
    return {
        "command": " ".join(cmd[2:-2]),
        "returncode": proc.returncode,
        "wall_s": wall,
        "cpu_s": (r1.children_user - r0.children_user) + (r1.children_system - r0.children_system),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--years", type=float, help="span (default 1 year; 0.05 with --quick)")
    ap.add_argument("--ics", type=int, help="initial conditions per aperture (default 16; 8 "
                    "with --quick)")  # fmt: skip
    ap.add_argument("--alphas", default="45", help="apertures in degrees, comma separated")
    ap.add_argument(
        "--reproduce-ics",
        type=int,
        default=0,
        help="also time `lieavg reproduce all --ics N` (0: skip)",
    )
    ap.add_argument("--quick", action="store_true",
                    help="0.05 year, 8 initial conditions (unless --years, --ics say)")  # fmt: skip
    ap.add_argument("--taylor-tols", help="the Taylor line's tolerances, comma separated "
                    "(default: nine, 1e-6 to 1e-13; each builds a kernel)")  # fmt: skip
    ap.add_argument("--out", default="bench/results", help="folder for the JSON")
    args = ap.parse_args(argv)
    taylor_tols = (tuple(float(t) for t in args.taylor_tols.split(",")) if args.taylor_tols
                   else TAYLOR_TOLS)  # fmt: skip
    years = args.years if args.years is not None else (0.05 if args.quick else 1.0)
    ics = args.ics if args.ics is not None else (8 if args.quick else 16)
    out: dict = {
        "span_years": years,
        "n_initial_conditions": ics,
        "cpu": isa.cpu_model(),
        "isa": isa.describe(),
        "reference": "lieavg Taylor, long double, tol 1e-19",
        "error": "max over initial conditions of the final position error (L)",
        "one_core_each": True,
        "apertures": {},
    }
    for alpha in (float(a) for a in args.alphas.split(",")):
        p, pars, span = aperture(alpha, years)
        per_year = 1.0 / years
        js, y0s = initial_conditions(p, ics)
        print(f"alpha {alpha:g}: {ics} initial conditions, {years:g} year", file=sys.stderr)
        ref = reference(y0s, pars, span, Path(args.out) / "references")
        entry = {
            "js": [int(j) for j in js],
            "lieavg_taylor_batch": taylor_line(y0s, pars, span, ref, per_year, taylor_tols),
            "lieavg_dop853": dop853_line(y0s, pars, span, ref, per_year),
        }
        try:
            entry["heyoka"] = heyoka_line(y0s, pars, span, ref, per_year)
        except ImportError as exc:
            entry["heyoka"] = f"not available: {exc}"
        if isinstance(entry["heyoka"], list):
            h12 = next(q for q in entry["heyoka"] if q["tol"] == 1e-12)
            line = [(q["s_per_traj_year"], q["pos_error"]) for q in entry["lieavg_taylor_batch"]]
            errs = [e for _, e in line]
            at = interp_time(line, h12["pos_error"])
            entry["heyoka_tol_1e-12"] = h12
            entry["lieavg_taylor_at_heyoka_error_s_per_traj_year"] = at
            entry["heyoka_error_within_lieavg_line"] = min(errs) <= h12["pos_error"] <= max(errs)
            entry["ratio_vs_heyoka_1yr"] = at / h12["s_per_traj_year"]
        out["apertures"][f"{alpha:g}"] = entry
    ratios = [
        a["ratio_vs_heyoka_1yr"] for a in out["apertures"].values() if "ratio_vs_heyoka_1yr" in a
    ]
    if ratios:
        out["ratio_vs_heyoka_1yr"] = max(ratios)
    if args.reproduce_ics:
        out["reproduce_all"] = reproduce_timing(args.reproduce_ics)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "experiment.json").write_text(json.dumps(out, indent=2))
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
