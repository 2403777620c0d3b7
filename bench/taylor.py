"""Work-precision benchmark of lieavg's Taylor integrator against its DOP853 and heyoka.

    python bench/taylor.py [--quick] [--out DIR]

Same method as bench/integrate.py: seconds per trajectory-year and the position error after a
fixed span of the full system (alpha = 45 deg, 16 initial conditions spread over j), against a
reference run by lieavg's own Taylor integrator in long double at tol 1e-19 (its distance to the
DOP853 reference at tol 3e-15 is reported too). Lines, all on one core:
  lieavg_taylor_batch  generated Taylor, SIMD lanes (one call for the 16 trajectories), on the
                       kernel compiled for the order (-DLIEAVG_FIXED_ORDER: unrolled recurrences)
  lieavg_taylor_batch_any_order  the same on the any-order kernel (loops over orders and terms)
  lieavg_taylor        generated Taylor, one trajectory per call (any-order kernel)
  lieavg_dop853        generated DOP853, one trajectory per call
  heyoka               taylor_adaptive_batch on the model's rhs (heyoka.from_sympy), Sigma as a
                       non-terminal event, one batch for the 16 trajectories
ratio_vs_heyoka: best lieavg line's time at heyoka's error at tol 1e-12 / heyoka's time.
averaged_speedup: full-system Taylor time / averaged-model (order 8) Taylor time per
trajectory-year, the averaged one at the loosest tolerance whose error is <= 1/10 of the full
run's, the two timed alternately (best of 3 each).
paper_experiment_s: 4 apertures x 480 initial conditions x 1 year, full and averaged,
projected from a measured sample (32 initial conditions per aperture evenly over j, each
integrated over the whole year, both cores; --quick: 16 over 0.002 year), at the loosest
Taylor tolerance that reaches heyoka's accuracy at tol 1e-12, on the order-specialized kernels
(what `run_batch` picks for jobs of this size).
fixed_order_speedup: any-order / order-specialized batch time at that tolerance, same run.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import sympy as sp

from lieavg.runtime import experiment as xp
from lieavg.runtime import isa
from lieavg.runtime.integrate import integrator
from lieavg.runtime.taylor import taylor_integrator
from lieavg.symbolic import model
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants

TOLS = (1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15)
# the Taylor integrator's steps hardly depend on the tolerance (they follow the radius of
# convergence), its order does: its line reaches heyoka's accuracy at looser tolerances
# (half decades where the target accuracy lies: the experiment runs at the loosest that meets it)
TAYLOR_TOLS = (1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-15)
APERTURES = (35, 40, 45, 60)
AVG_ORDER = 8


def _err(ends, ref):
    return float(np.mean([np.abs(e[2:4] - r[2:4]).max() for e, r in zip(ends, ref, strict=True)]))


def _best_of(fn, reps, cpu=None):
    """(wall seconds, result) of the fastest of ``reps`` calls; ``cpu`` (a list) gets the
    process CPU seconds of that call (all threads)."""
    best = None
    for _ in range(reps):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        w, cw = time.perf_counter() - t0, time.process_time() - c0
        if best is None or w < best[0]:
            best = (w, out, cw)
    if cpu is not None:
        cpu.append(best[2])
    return best[:2]


def taylor_batch_point(integ, y0s, pars, span, tol, ref, reps, specialize=True):
    def go():
        return integ.run_batch(y0s, pars, span, rtol=tol, atol=tol, threads=1,
                               specialize=specialize)  # fmt: skip

    go()  # builds the kernel for this order outside the timing
    w, trs = _best_of(go, reps)
    return w / len(y0s), _err([t.y_end for t in trs], ref), sum(t.steps for t in trs) / len(trs)


def single_point(integ, y0s, pars, span, tol, ref, reps):
    def go():
        return [integ.run(y0, pars, span, rtol=tol, atol=tol) for y0 in y0s]

    w, trs = _best_of(go, reps)
    return w / len(y0s), _err([t.y_end for t in trs], ref), sum(t.steps for t in trs) / len(trs)


def heyoka_system(pars):
    import heyoka as hy

    m = model.full_g()
    hvars = hy.make_vars(*m.state_names)
    smap = dict(zip(m.states, hvars, strict=True))
    num = {s: sp.Float(pars[s.name], 30) for s in m.params}
    return (
        hy,
        hvars,
        [(smap[s], hy.from_sympy(e.subs(num), smap)) for s, e in zip(m.states, m.rhs, strict=True)],
    )


def heyoka_point(hsys, y0s, span, tol, ref, reps):
    hy, hvars, sys_ = hsys

    def go():
        ev = hy.nt_event_batch(hvars[2], lambda ta, t, d_sgn, bidx: None)
        ta = hy.taylor_adaptive_batch(sys_, np.array(y0s).T.copy(), tol=tol, nt_events=[ev])
        t0 = time.perf_counter()
        ta.propagate_until(span)
        return time.perf_counter() - t0, ta.state.T.copy()

    best = min((go() for _ in range(reps)), key=lambda r: r[0])
    return best[0] / len(y0s), _err(best[1], ref), float("nan")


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


def averaged_point(p, c, pars, y0s, span_fast, full_s, full_err, reps, full_timer=None):
    """Averaged model (Taylor, batch) per trajectory-year at an error <= full_err / 10.

    ``full_timer()`` (seconds per trajectory-year of the full run at its tolerance) is timed
    alternately with the averaged run, best of 3 each, for the speedup: the machine's speed
    drifts over a run, and both sides of the ratio should see the same."""
    integ = taylor_integrator("averaged", AVG_ORDER)
    ld = taylor_integrator("averaged", AVG_ORDER, real="long double")
    prm = np.array([avg_params(integ, pars, y0) for y0 in y0s])
    ya = np.array([[*y0[2:6], y0[6]] for y0 in y0s])
    span = span_fast * c.eps
    integ.run_batch(ya[:1], prm[:1], 1.0, threads=1, specialize=False)  # compile outside timing
    ref = [ld.run(y, pr, span, rtol=1e-19, atol=1e-19).y_end for y, pr in zip(ya, prm, strict=True)]
    best = None
    year_s = xp.year_slow(c)
    for tol in (1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15):
        trs = integ.run_batch(ya, prm, span, rtol=tol, atol=tol, threads=1, specialize=True)
        err = float(
            np.mean([np.abs(t.y_end[:2] - r[:2]).max() for t, r in zip(trs, ref, strict=True)])
        )
        best = {"tol": tol, "pos_error": err}
        if full_timer is None:  # else the chosen tolerance is timed below, alternately
            # timed over a whole year: the short span is too few steps to time fairly
            w, _ = _best_of(
                lambda t=tol: integ.run_batch(
                    ya, prm, year_s, rtol=t, atol=t, threads=1, specialize=True
                ),
                reps,
            )
            best["s_per_traj_year"] = w / len(ya)
        best["meets_tenth_of_full_error"] = err <= full_err / 10
        if err <= full_err / 10:
            break
    best["full_pos_error"] = full_err
    best["full_s_per_traj_year_work_precision_line"] = full_s
    if full_timer is not None:
        t = best["tol"]
        full_s, avg_s = math.inf, math.inf
        for _ in range(3):
            full_s = min(full_s, full_timer())
            w, _ = _best_of(
                lambda: integ.run_batch(
                    ya, prm, year_s, rtol=t, atol=t, threads=1, specialize=True
                ),  # fmt: skip
                1,
            )
            avg_s = min(avg_s, w / len(ya))
        best["s_per_traj_year"] = avg_s
    best["full_s_per_traj_year"] = full_s
    best["speedup"] = full_s / best["s_per_traj_year"]
    return best


def avg_params(avg, pars, y0):
    """The averaged model's parameter vector for the full initial state y0 (J from phi0)."""
    from lieavg.symbolic import averaged

    ap = dict(pars)
    ap["J"] = averaged.mean_action(float(y0[0]), 0.0, AVG_ORDER)
    return [ap[n] for n in avg.param_names]


def paper_experiment(tol_full, tol_avg, span_years, n_per_aperture, reps=2):
    """Seconds for 4 apertures x 480 ICs x 1 year (full + averaged) from a measured sample
    (each aperture's sample timed ``reps`` times, the best kept: the machine is shared)."""
    full = taylor_integrator("full_g")
    avg = taylor_integrator("averaged", AVG_ORDER)
    threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    # one-time costs (loading the batch libraries, thread start-up) outside the timing
    p45 = SailParameters.from_degrees(45)
    y2, pars45 = [xp.full_initial_state(p45, 0.1)] * 2, xp.model_parameters(p45)
    full.run_batch(y2, pars45, 1.0, rtol=tol_full, atol=tol_full, specialize=True)
    avg.run_batch(np.array([[*y2[0][2:6], y2[0][6]]] * 2),
                  np.array([avg_params(avg, pars45, y2[0])] * 2), 1.0, rtol=tol_avg,
                  atol=tol_avg, specialize=True)  # fmt: skip
    out = {"threads": threads, "sample_span_years": span_years, "apertures_deg": APERTURES}
    t_full = t_avg = cpu_s = 0.0
    n_full = 0
    stopped = 0
    for deg in APERTURES:
        p = SailParameters.from_degrees(deg)
        c = constants(p)
        pars = xp.model_parameters(p, c)
        js = np.linspace(0, xp.N_PAPER_ICS - 1, n_per_aperture).astype(int)
        y0s = [xp.full_initial_state(p, xp.phi0_of_index(int(j), p.alpha)) for j in js]
        t_span = span_years * xp.year_fast(c)
        cpu: list[float] = []
        w, trs = _best_of(
            lambda y=y0s, pr=pars, t1=t_span: full.run_batch(
                y, pr, t1, rtol=tol_full, atol=tol_full, threads=threads, specialize=True
            ),
            reps,
            cpu,
        )
        t_full += w / span_years * (xp.N_PAPER_ICS / n_per_aperture)
        cpu_s += cpu[-1] / span_years * (xp.N_PAPER_ICS / n_per_aperture)
        n_full += len(trs)
        stopped += sum(t.stop_reason != "done" for t in trs)
        ya = np.array([[*y0[2:6], y0[6]] for y0 in y0s])
        pa, t_year = np.array([avg_params(avg, pars, y0) for y0 in y0s]), xp.year_slow(c)
        w, _ = _best_of(
            lambda y=ya, pr=pa, t1=t_year: avg.run_batch(
                y, pr, t1, rtol=tol_avg, atol=tol_avg, threads=threads, specialize=True
            ),
            reps,
            cpu,
        )
        t_avg += w * (xp.N_PAPER_ICS / n_per_aperture)
        cpu_s += cpu[-1] * (xp.N_PAPER_ICS / n_per_aperture)
    out |= {
        "measured_trajectories": n_full,
        "stopped_early_in_sample": stopped,
        "tol_full": tol_full,
        "tol_averaged": tol_avg,
        "full_s": t_full,
        "averaged_s": t_avg,
        "total_s": t_full + t_avg,
        # CPU seconds over the cores: the wall time on an otherwise idle machine of this kind
        "total_cpu_s_per_core": cpu_s / threads,
    }
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter span, fewer tolerances")
    ap.add_argument("--out", default="bench/results", help="folder for the JSON")
    args = ap.parse_args(argv)
    p = SailParameters.from_degrees(45)
    c = constants(p)
    pars = xp.model_parameters(p, c)
    year = xp.year_fast(c)
    span = (0.002 if args.quick else 0.01) * year
    reps = 1 if args.quick else 2
    js = np.linspace(0, 400, 16).astype(int)
    y0s = [xp.full_initial_state(p, xp.phi0_of_index(int(j), p.alpha)) for j in js]
    tay = taylor_integrator("full_g")
    ld = taylor_integrator("full_g", real="long double")
    dop = integrator("full_g")
    ref = [ld.run(y0, pars, span, rtol=1e-19, atol=1e-19).y_end for y0 in y0s]
    tay.run_batch(y0s[:1], pars, 1.0, threads=1)  # compile the batch library outside the timing
    ref_dop = [dop.run(y0, pars, span, rtol=3e-15, atol=3e-15).y_end for y0 in y0s]
    tols = TOLS[::2] if args.quick else TOLS
    ttols = TAYLOR_TOLS[::2] if args.quick else TAYLOR_TOLS
    per_year = year / span
    out: dict = {
        "span_years": span / year,
        "n_initial_conditions": len(y0s),
        "reference": "lieavg Taylor, long double, tol 1e-19",
        "reference_vs_dop853_3e-15": _err(ref_dop, ref),
        "lanes": tay.lanes,
        "averaged_lanes": taylor_integrator("averaged", AVG_ORDER).lanes,
        "machine_note": "shared 2-core machine; ratios measured in the same run, one core each",
        # absolute seconds depend on the processor (the same code has run 3-4x apart here)
        "cpu": isa.cpu_model(),
        "isa": isa.describe(),
    }
    fns = {
        "lieavg_taylor_batch": (
            ttols,
            lambda t: taylor_batch_point(tay, y0s, pars, span, t, ref, reps),
        ),
        "lieavg_taylor_batch_any_order": (
            ttols,
            lambda t: taylor_batch_point(tay, y0s, pars, span, t, ref, reps, specialize=False),
        ),
        "lieavg_taylor": (ttols, lambda t: single_point(tay, y0s, pars, span, t, ref, reps)),
        "lieavg_dop853": (tols, lambda t: single_point(dop, y0s, pars, span, t, ref, 1)),
    }
    lines: dict[str, list] = {}
    wp: dict[str, list] = {}
    for name, (tl, fn) in fns.items():
        pts = [fn(t) for t in tl]
        lines[name] = [(w * per_year, e) for w, e, _ in pts]
        wp[name] = [
            {
                "tol": t,
                "s_per_traj_year": w * per_year,
                "pos_error": e,
                "steps_per_traj_year": st * per_year,
            }
            for t, (w, e, st) in zip(tl, pts, strict=True)
        ]
    heyoka_12 = None
    try:
        hsys = heyoka_system(pars)
        pts = [heyoka_point(hsys, y0s, span, t, ref, reps) for t in tols]
        lines["heyoka"] = [(w * per_year, e) for w, e, _ in pts]
        wp["heyoka"] = [
            {"tol": t, "s_per_traj_year": w * per_year, "pos_error": e}
            for t, (w, e, _) in zip(tols, pts, strict=True)
        ]
        h = heyoka_point(hsys, y0s, span, 1e-12, ref, max(reps, 2))
        heyoka_12 = (h[0] * per_year, h[1])
    except ImportError as exc:
        out["heyoka"] = f"not available: {exc}"
    out["work_precision"] = wp
    lieavg_lines = [k for k in lines if k.startswith("lieavg")]
    # the accuracy the comparisons are made at: heyoka's at tol 1e-12 (else DOP853's)
    target = heyoka_12[1] if heyoka_12 else lines["lieavg_dop853"][tols.index(1e-12)][1]
    if heyoka_12 is not None:
        h_s, h_err = heyoka_12
        at = {k: interp_time(lines[k], h_err) for k in lieavg_lines}
        best = min(at, key=at.get)
        out["heyoka_tol_1e-12"] = {"s_per_traj_year": h_s, "pos_error": h_err}
        out["lieavg_at_heyoka_error"] = at
        out["best_lieavg_integrator"] = best
        out["ratio_vs_heyoka"] = at[best] / h_s
    # the loosest Taylor tolerance that reaches the target accuracy: used for the experiment
    batch_pts = wp["lieavg_taylor_batch"]
    ok = [q for q in batch_pts if q["pos_error"] <= target] or [batch_pts[-1]]
    tol_full = max(q["tol"] for q in ok)
    full = next(q for q in batch_pts if q["tol"] == tol_full)
    out["full_tol_at_target_accuracy"] = {"target_pos_error": target, **full}
    anyo = next(q for q in wp["lieavg_taylor_batch_any_order"] if q["tol"] == tol_full)
    out["fixed_order_speedup"] = anyo["s_per_traj_year"] / full["s_per_traj_year"]
    out["averaged"] = averaged_point(
        p,
        c,
        pars,
        y0s,
        span,
        full["s_per_traj_year"],
        full["pos_error"],
        reps,
        full_timer=lambda: taylor_batch_point(tay, y0s, pars, span, tol_full, ref, 1)[0] * per_year,
    )

    out["averaged_speedup"] = out["averaged"]["speedup"]
    # whole years in the full run: the steps lengthen over a year (the secular angle nu enters
    # the relative step scale; 6033 against 7135 steps per 0.01 year at the end and the start),
    # so a sample from the year's start overstates the cost; --quick keeps a short sample
    if args.quick:
        out["paper_experiment"] = paper_experiment(tol_full, out["averaged"]["tol"], 0.002, 16)
    else:
        out["paper_experiment"] = paper_experiment(tol_full, out["averaged"]["tol"], 1.0, 32, 1)
    out["paper_experiment_s"] = out["paper_experiment"]["total_s"]
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "taylor.json").write_text(json.dumps(out, indent=2))
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
