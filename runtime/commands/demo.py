"""``lieavg demo``: the README's main job on its embedded default.

Derives the model from first principles, generates and compiles its C code, integrates the full
system and the averaged systems of order 1 and 8 for one aperture over about 0.02 year, and
prints what the series predicts next to what the integration measures. Writes a PNG and the
data under ./lieavg-demo/ (or --out).
"""

from __future__ import annotations

import argparse
import math
import time

from lieavg.runtime.commands._common import (
    add_case_arguments,
    case_from_args,
    finite_float,
    json_text,
)

NAME = "demo"
HELP = "the main job: derive, generate, compile, integrate full and averaged, compare"
ORDER = 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_case_arguments(p, ("alpha",))
    p.add_argument(
        "--j",
        type=int,
        default=300,
        metavar="J",
        help="initial attitude by the Eq. 36 index 0..479 (default: %(default)s)",
    )
    p.add_argument(
        "--years",
        type=finite_float,
        default=0.02,
        help="span [years of 365.25 d] (default: %(default)g: the demo's quick run)",
    )
    p.add_argument("--out", default="lieavg-demo", help="output folder (default: %(default)s)")


def _say(msg: str, start: float) -> None:
    print(f"[{time.perf_counter() - start:6.1f} s] {msg}", flush=True)


def run(args: argparse.Namespace) -> int:
    from lieavg.runtime.ccompile import refuse_an_untrusted_cache

    refuse_an_untrusted_cache()  # a one-line error now, not after the derivation
    from lieavg.runtime import plots
    from lieavg.runtime.errors import UsageError
    from lieavg.runtime.simulate import integrator_for
    from lieavg.runtime.studies import Study, sigma_differences
    from lieavg.symbolic import averaged, model
    from lieavg.symbolic.derivation import torque_coefficients

    case = case_from_args(args)
    alpha_deg = case.alpha_deg
    if not 0 <= args.j < 480:
        raise UsageError(f"--j {args.j} is outside 0..479")
    if not 0 < args.years <= 1:
        raise UsageError(f"--years {args.years} must be in (0, 1]")
    start = time.perf_counter()
    from lieavg.runtime import validate

    out = validate.out_folder(args.out, marker="runs-*/manifest.json")
    tc = torque_coefficients()
    g = model.full_g()
    p = case.sail
    c = case.constants()
    _say(f"derived the SRP torque from Eq. 3: M1 = {tc.M1_both} in G; k11 = {c.k11:.10g} m kg, "
         f"k20 = {c.k20:.10g}, k02 = {c.k02:.10g}", start)  # fmt: skip
    _say(f"model {g.name}: states {', '.join(g.state_names)}; "
         f"params {', '.join(g.param_names)}", start)  # fmt: skip
    _say(f"alpha = {alpha_deg:g} deg: c1 = {c.c1:.12g}, eps = {c.eps:.12g}, "
         f"time unit = {c.time_unit_s:.10g} s", start)  # fmt: skip
    # gravity gradient off: the attitude is then exactly the pendulum the series describes
    study = Study(out, years=args.years, gravity_gradient=False, case=case)
    built = []
    for model_name, order in (("full_g", 8), ("averaged", 1), ("averaged", 8),
                              ("averaged_const", None)):  # fmt: skip
        task = study.task(model_name, alpha_deg, args.j, order=order, A_eff=1.0)
        kind, _ = integrator_for(task, batch=True)  # what the study's ensemble runs
        label = f"averaged_n{order}" if model_name == "averaged" else model_name
        built.append(f"{label} ({kind})")
    _say("generated and compiled the C of " + ", ".join(built) + " (cached)", start)
    full = study.full(alpha_deg, [args.j])[args.j]
    s = full.summary
    _say(f"full system: {s['steps']} steps, {s['crossings']} crossings of Sigma, "
         f"{s['wall_s']:.2f} s", start)  # fmt: skip
    rows, diffs = [], {}
    for order in (1, 8):
        task = study.task("averaged", alpha_deg, args.j, order=order)
        avg = study.run([task], f"averaged order {order}")[task.key]
        J = avg.summary["J"]
        A, _, om = averaged.area_factors_numeric(J, p.alpha, p.eta, order)
        d = sigma_differences(full, avg)
        diffs[f"order {order}"] = d
        rows.append({"row": f"order {order}", "J": J, "omega": om, "A_eff": A,
                     "max_da": d["max_da"], "max_de": d["max_de"],
                     "max_dgamma": d["max_dgamma"]})  # fmt: skip
    a34 = averaged.area_factor_paper(s["mean_Phibar"], p.alpha, p.eta)
    task = study.task("averaged_const", alpha_deg, args.j, A_eff=a34)
    base = study.run([task], "Eq. 38 with Eq. 34")[task.key]
    d = sigma_differences(full, base)
    diffs["Eq. 38 + Eq. 34"] = d
    rows.append({"row": "paper (Eq. 34)", "J": s["mean_Phibar"], "omega": math.nan,
                 "A_eff": a34, "max_da": d["max_da"], "max_de": d["max_de"],
                 "max_dgamma": d["max_dgamma"]})  # fmt: skip
    measured = {"omega": s["omega_measured"], "A_eff": s["A_eff_star_periods"]}
    _say("averaged systems integrated", start)

    print()
    print(f"alpha = {alpha_deg:g} deg, j = {args.j} (phi0 = {s['phi0']:.6f} rad), "
          f"{args.years:g} year, gravity gradient off")  # fmt: skip
    print(f"measured in the full run: omega = {measured['omega']:.12f}, "
          f"A_eff* = {measured['A_eff']:.12f}")  # fmt: skip
    print(f"{'':<16}{'omega err':>12}{'A_eff err':>12}{'max|da|':>11}{'max|de|':>11}"
          f"{'max|dgam|':>11}")  # fmt: skip
    for r in rows:
        om_err = abs(r["omega"] - measured["omega"]) if not math.isnan(r["omega"]) else math.nan
        print(f"{r['row']:<16}{om_err:>12.2e}{abs(r['A_eff'] - measured['A_eff']):>12.2e}"
              f"{r['max_da']:>11.2e}{r['max_de']:>11.2e}{r['max_dgamma']:>11.2e}")  # fmt: skip
    result = {"alpha_deg": alpha_deg, "case": case.to_dict(), "j": args.j, "years": args.years,
              "measured": measured, "rows": rows, "full": s}  # fmt: skip
    from lieavg.runtime.rundir import write_atomic

    write_atomic(out / "demo.json", json_text(result).encode())

    plt = plots.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for label, d in diffs.items():
        axes[0].semilogy(d["de"] + 1e-18, lw=0.8, label=label)
        axes[1].semilogy(d["dgamma"] + 1e-18, lw=0.8, label=label)
    axes[0].set_ylabel("|e_averaged - e_full| on Sigma")
    axes[1].set_ylabel("|gamma_averaged - gamma_full| [rad]")
    for ax in axes:
        ax.set_xlabel("iterate on Sigma")
        ax.legend(fontsize=8)
    fig.suptitle(f"averaged vs full, alpha = {alpha_deg:g} deg, j = {args.j}")
    fig.tight_layout()
    png = plots.save(fig, out / "demo.png")
    plt.close(fig)
    print(f"\nwrote {out / 'demo.json'}, {png} and the runs under {study.rundir().path}")
    _say("done", start)
    return 0
