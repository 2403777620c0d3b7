"""Work-precision benchmark of the integrators on the full system (and the averaged one).

    python bench/integrate.py [--quick] [--json] [--out DIR]

All numbers come from one run on this machine: seconds per trajectory-year and the position
error after a fixed span against a tighter reference.
Integrators: lieavg (generated C DOP853; the generated Taylor integrator in SIMD lanes), heyoka
(taylor_adaptive_batch, Sigma as a non-terminal event; optional), scipy DOP853 with a Python
rhs (short span, extrapolated). Reference: lieavg's Taylor integrator in long double.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from lieavg.runtime import experiment as xp
from lieavg.runtime import isa
from lieavg.runtime.integrate import integrator
from lieavg.symbolic import model
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants

TOLS = (1e-9, 1e-10, 1e-11, 1e-12, 1e-13)


def lieavg_point(integ, y0s, pars, span, tol, ref):
    t0 = time.perf_counter()
    ends = [integ.run(y0, pars, span, rtol=tol, atol=tol).y_end[:7] for y0 in y0s]
    wall = (time.perf_counter() - t0) / len(y0s)
    err = float(np.mean([np.abs(e[2:4] - r[2:4]).max() for e, r in zip(ends, ref, strict=True)]))
    return wall, err


def heyoka_point(y0s, pars, span, tol, ref):
    import heyoka as hy

    m = model.full_g()
    names = [s.name for s in m.states]
    hvars = hy.make_vars(*names)
    smap = {s: v for s, v in zip(m.states, hvars, strict=True)}
    num = {s: sp.Float(pars[s.name], 30) for s in m.params}
    sys_ = []
    for s, e in zip(m.states, m.rhs, strict=True):
        sys_.append((smap[s], hy.from_sympy(e.subs(num), smap)))
    batch = len(y0s)
    counter = [0]

    def cb(ta, t, d_sgn, bidx):
        counter[0] += 1

    ev = hy.nt_event_batch(hvars[2], cb)
    ta = hy.taylor_adaptive_batch(sys_, np.array(y0s).T.copy(), tol=tol, nt_events=[ev])
    t0 = time.perf_counter()
    ta.propagate_until(span)
    wall = (time.perf_counter() - t0) / batch
    ends = ta.state.T
    err = float(np.mean([np.abs(e[2:4] - r[2:4]).max() for e, r in zip(ends, ref, strict=True)]))
    return wall, err


def scipy_point(y0, pars, span, tol, ref):
    m = model.full_g()
    f = sp.lambdify(m.states + m.params, list(m.rhs), "math")
    pv = [pars[n] for n in m.param_names]
    t0 = time.perf_counter()
    sol = solve_ivp(lambda t, y: f(*y, *pv), (0, span), y0, method="DOP853", rtol=tol, atol=tol)
    wall = time.perf_counter() - t0
    return wall, float(np.abs(sol.y[2:4, -1] - ref[2:4]).max())


def interp_time(line, err):
    """Seconds at a given error, read off a work-precision line (log-log interpolation)."""
    pts = sorted((e, w) for w, e in line if e > 0)
    le = [math.log(e) for e, _ in pts]
    lw = [math.log(w) for _, w in pts]
    x = math.log(err)
    if x <= le[0]:
        return math.exp(lw[0])
    if x >= le[-1]:
        return math.exp(lw[-1])
    return math.exp(float(np.interp(x, le, lw)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer initial conditions and tolerances")
    ap.add_argument("--json", action="store_true", help="print JSON only")
    ap.add_argument("--out", default="bench/results", help="folder for the JSON and the PNG")
    args = ap.parse_args(argv)

    p = SailParameters.from_degrees(45)
    c = constants(p)
    pars = xp.model_parameters(p, c)
    year = xp.year_fast(c)
    span = 0.002 * year if args.quick else 0.01 * year
    n_ics = 4 if args.quick else 16
    js = np.linspace(0, 400, n_ics).astype(int)
    y0s = [xp.full_initial_state(p, xp.phi0_of_index(int(j), p.alpha)) for j in js]
    integ = integrator("full_g")
    from lieavg.runtime.taylor import taylor_integrator

    # reference: the Taylor integrator in long double at tol 1e-19
    ld = taylor_integrator("full_g", real="long double")
    ref = [ld.run(y0, pars, span, rtol=1e-19, atol=1e-19).y_end[:7] for y0 in y0s]
    tols = TOLS[1::2] if args.quick else TOLS
    per_year = year / span
    out: dict = {"span_years": span / year, "n_initial_conditions": n_ics, "machine_note":
                 "shared 2-core machine; ratios are measured in the same run",
                 "reference": "lieavg Taylor, long double, tol 1e-19"}  # fmt: skip
    lines: dict[str, list] = {}
    for name, fn in (("lieavg", lambda tol: lieavg_point(integ, y0s, pars, span, tol, ref)),
                     ("lieavg_j0", lambda tol: lieavg_point(integ, y0s[:1], pars, span, tol,
                                                             ref[:1]))):  # fmt: skip
        lines[name] = [(w * per_year, e) for w, e in (fn(t) for t in tols)]
    # lanes want >= 8 trajectories per thread: the batch line always uses 16 initial conditions
    taylor = taylor_integrator("full_g")
    y0b = [xp.full_initial_state(p, xp.phi0_of_index(int(j), p.alpha))
           for j in np.linspace(0, 400, 16).astype(int)]  # fmt: skip
    refb = [ld.run(y0, pars, span, rtol=1e-19, atol=1e-19).y_end[:7] for y0 in y0b]
    batch_tols = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-12)
    batch_line = [batch_point(taylor, y0b, pars, span, t, refb) for t in batch_tols]
    lines["lieavg_taylor_batch"] = [(w * per_year, e) for w, e in batch_line]
    try:
        lines["heyoka"] = [
            (w * per_year, e) for w, e in (heyoka_point(y0s, pars, span, t, ref) for t in tols)
        ]
        heyoka_12 = heyoka_point(y0s, pars, span, 1e-12, ref)
    except ImportError as exc:
        lines["heyoka"], heyoka_12 = [], None
        out["heyoka"] = f"not available: {exc}"
    short = span / 20
    ref_short = ld.run(y0s[0], pars, short, rtol=1e-19, atol=1e-19).y_end[:7]
    lines["scipy_dop853"] = [
        (w * year / short, e)
        for w, e in (scipy_point(y0s[0], pars, short, t, ref_short) for t in (1e-8, 1e-10))
    ]
    line_tols = {"scipy_dop853": (1e-8, 1e-10), "lieavg_taylor_batch": batch_tols}
    out["work_precision"] = {
        k: [{"tol": t, "s_per_traj_year": w, "pos_error": e} for t, (w, e) in zip(
            line_tols.get(k, tols), v, strict=True)]
        for k, v in lines.items()
    }  # fmt: skip
    if heyoka_12 is not None:
        h_s, h_err = heyoka_12[0] * per_year, heyoka_12[1]
        out["ratio_vs_heyoka"] = interp_time(lines["lieavg"], h_err) / h_s
        out["ratio_vs_heyoka_taylor_batch"] = interp_time(lines["lieavg_taylor_batch"],
                                                          h_err) / h_s  # fmt: skip
        out["heyoka_tol_1e-12"] = {"s_per_traj_year": h_s, "pos_error": h_err}
    # matched accuracy on scipy's short span: lieavg's error on that span, its cost per year
    # from the long runs (cost per year does not depend on the span; timing a 1 ms run would
    # measure call overhead instead)
    short_tols = (1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
    short_err = [lieavg_point(integ, y0s[:1], pars, short, t, [ref_short])[1] for t in short_tols]
    cost = [lieavg_point(integ, y0s[:1], pars, span, t, ref[:1])[0] * per_year for t in short_tols]
    lieavg_short_line = list(zip(cost, short_err, strict=True))
    ratios = [s_time / interp_time(lieavg_short_line, s_err)
              for s_time, s_err in lines["scipy_dop853"]]  # fmt: skip
    out["ratio_vs_scipy"] = min(ratios)
    out["ratio_vs_scipy_points"] = ratios
    i12 = list(tols).index(1e-12)
    out["averaged"] = averaged_point(p, c, pars, y0s[0], span, lines["lieavg_j0"][i12])
    # ensemble configuration: the full system in lanes at the loosest tolerance that is as
    # accurate as DOP853 at its default tolerance (1e-12), the averaged one in lanes too
    target = lines["lieavg_j0"][i12][1]
    full_b = next(((w * per_year, e) for w, e in batch_line if e <= target),
                  (batch_line[-1][0] * per_year, batch_line[-1][1]))  # fmt: skip
    out["averaged_batch"] = averaged_batch_point(p, c, pars, y0b, span, full_b)
    met = [a for a in (out["averaged"], out["averaged_batch"]) if a["criterion_met"]]
    # the best lieavg configuration that meets the accuracy criterion (both are reported)
    out["averaged_speedup"] = max((a["speedup"] for a in met), default=float("nan"))
    out["isa"] = isa.describe()  # the Taylor lines' code path (DOP853 is portable -O3 C)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "integrate.json").write_text(json.dumps(out, indent=2))
    plot(lines, Path(args.out) / "integrate_work_precision.png")
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


def batch_point(taylor, y0s, pars, span, tol, ref):
    """Taylor integrator in SIMD lanes over all the initial conditions: seconds per trajectory."""
    t0 = time.perf_counter()
    trs = taylor.run_batch(np.array(y0s), pars, span, rtol=tol, atol=tol)
    wall = (time.perf_counter() - t0) / len(y0s)
    err = float(
        np.mean([np.abs(t.y_end[2:4] - r[2:4]).max() for t, r in zip(trs, ref, strict=True)])
    )
    return wall, err


def averaged_batch_point(p, c, pars, y0s, span_fast, full_point):
    """Ensemble configuration: full and averaged both in Taylor lanes (as sweeps run); the
    averaged run at the loosest tolerance whose mean error is <= 1/10 of the full run's."""
    from lieavg.runtime.taylor import taylor_integrator
    from lieavg.symbolic import averaged

    integ = taylor_integrator("averaged", 8)
    ld = taylor_integrator("averaged", 8, real="long double")
    yas = np.array([[*y0[2:6], y0[6]] for y0 in y0s])
    pm = []
    for y0 in y0s:
        ap = dict(pars)
        ap["J"] = averaged.mean_action(float(y0[0]), 0.0, 8)
        pm.append(integ.params_vector(ap))
    pm = np.array(pm)
    span = span_fast * c.eps
    refs = [ld.run(ya, pp, span, rtol=1e-19, atol=1e-19).y_end[:2] for ya, pp in zip(
        yas, pm, strict=True)]  # fmt: skip
    full_s, full_err = full_point
    per_year = xp.year_slow(c) / span
    best = None
    for tol in (1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15):
        t0 = time.perf_counter()
        trs = integ.run_batch(yas, pm, span, rtol=tol, atol=tol)
        wall = (time.perf_counter() - t0) / len(yas)
        err = float(
            np.mean([np.abs(t.y_end[:2] - r).max() for t, r in zip(trs, refs, strict=True)])
        )
        best = {"integrator": "taylor lanes", "tol": tol, "s_per_traj_year": wall * per_year,
                "pos_error": err}  # fmt: skip
        if err <= full_err / 10:
            break
    best["criterion_met"] = best["pos_error"] <= full_err / 10
    best["full_s_per_traj_year"] = full_s
    best["full_pos_error"] = full_err
    best["speedup"] = full_s / best["s_per_traj_year"]
    return best


def averaged_point(p, c, pars, y0, span_fast, full_point):
    """Averaged model (order 8): the fastest lieavg integrator (DOP853 or Taylor) at a tolerance
    whose error is <= 1/10 of the full run's (tol 1e-12), against a long-double Taylor reference.
    """
    from lieavg.runtime.taylor import taylor_integrator
    from lieavg.symbolic import averaged

    ap = dict(pars)
    ap["J"] = averaged.mean_action(float(y0[0]), 0.0, 8)
    ya = np.array([*y0[2:6], y0[6]])
    span = span_fast * c.eps
    ld = taylor_integrator("averaged", 8, real="long double")
    ref = ld.run(ya, ap, span, rtol=1e-19, atol=1e-19).y_end[:4]
    full_s, full_err = full_point
    per_year = xp.year_slow(c) / span
    candidates = []
    for name, integ in (("dop853", integrator("averaged", 8)),
                        ("taylor", taylor_integrator("averaged", 8))):  # fmt: skip
        for tol in (1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15):
            reps = 10
            t0 = time.perf_counter()
            for _ in range(reps):
                tr = integ.run(ya, ap, span, rtol=tol, atol=tol)
            wall = (time.perf_counter() - t0) / reps
            err = float(np.abs(tr.y_end[:2] - ref[:2]).max())
            candidates.append({"integrator": name, "tol": tol, "s_per_traj_year": wall * per_year,
                               "pos_error": err})  # fmt: skip
    ok = [k for k in candidates if k["pos_error"] <= full_err / 10]
    best = dict(min(ok, key=lambda k: k["s_per_traj_year"]) if ok else
                min(candidates, key=lambda k: k["pos_error"]))  # fmt: skip
    best["criterion_met"] = bool(ok)
    best["full_s_per_traj_year"] = full_s
    best["full_pos_error"] = full_err
    best["speedup"] = full_s / best["s_per_traj_year"]
    best["candidates"] = candidates
    return best


def plot(lines, path):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for name, pts in lines.items():
        if pts:
            ax.loglog([e for _, e in pts], [w for w, _ in pts], "o-", label=name)
    ax.set_xlabel("position error after the span (adimensional)")
    ax.set_ylabel("seconds per trajectory-year")
    ax.set_title("full system, alpha = 45 deg")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
