"""The paper's §4 reproduced from the toolkit's own runs: Tables 2-3 and Figures 6, 8-11.

Each ``make_*`` writes a PNG and the data behind it (CSV) into ``out`` and returns the paths.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from lieavg.runtime import isa, plots
from lieavg.runtime.rundir import write_atomic, write_csv_atomic
from lieavg.runtime.studies import PAPER_ALPHAS, Study, sigma_differences
from lieavg.symbolic.parameters import DAY_S, SailParameters
from lieavg.symbolic.scaling import constants

PRINTED = {  # Tables 2-3 as printed: c1, c2, c3, c4, eps, time unit [s]
    35.0: (4.133317062536305e2, 2.014647115843597e0, 1.650597476175750e-4,
           3.738547970136426e-6, 4.918703449585804e-2, 2.203569462524180e2),
    40.0: (5.747509656406245e2, 1.923989341570575e0, 1.650597476175750e-4,
           3.738547970136426e-6, 4.171191657263433e-2, 1.868685651104933e2),
    45.0: (7.624959636935995e2, 1.811184377377631e0, 1.650597476175750e-4,
           3.738547970136426e-6, 3.621439426788271e-2, 1.622397734086550e2),
    60.0: (1.366246396170031e3, 1.297157388066479e0, 1.650597476175750e-4,
           3.738547970136426e-6, 2.705424915355282e-2, 1.212025036217823e2),
}  # fmt: skip
ROWS = ("c1", "c2", "c3", "c4", "eps", "time_unit_s")
# The tolerances the figures need (docs/results.md, "Tolerances of reproduce"). Fig. 10's
# ensemble: 1e-12, because its runs near the commensurabilities amplify the integration error
# (a looser tolerance moves their A_eff* visibly); Figs. 8 and 11 plot orbit elements and the
# differences of two runs down to the first iterates, and never run looser than TIGHT_TOL.
ENSEMBLE_TOL = 1e-12
TIGHT_TOL = 1e-12
MARKER = "lieavg-reproduce.json"  # says the folder is a reproduce output (it may be resumed)
TIMINGS = "timings.json"  # where each item's time went (the last call's)


def _csv(path: Path, header: list[str], rows) -> Path:
    return write_csv_atomic(path, header, rows)


def make_table(which: str, out: Path) -> list[Path]:
    alphas = (35.0, 40.0) if which == "table2" else (45.0, 60.0)
    rows, md = [], [f"| quantity | {' | '.join(f'alpha = {a:g} deg' for a in alphas)} |",
                    "|---|" + "---|" * len(alphas)]  # fmt: skip
    for i, row in enumerate(ROWS):
        vals = []
        for a in alphas:
            v = constants(SailParameters.from_degrees(a)).as_dict()[row]
            printed = PRINTED[a][i]
            vals.append((v, printed, abs(v / printed - 1)))
        rows.append([row] + [x for v in vals for x in v])
        md.append(f"| {row} | " + " | ".join(f"{v:.15e} (rel. diff {r:.1e})" for v, _, r in vals)
                  + " |")  # fmt: skip
    header = ["quantity"] + [
        f"{k}_alpha{a:g}" for a in alphas for k in ("lieavg", "paper", "rel_diff")
    ]
    write_atomic(out / f"{which}.md", ("\n".join(md) + "\n").encode())
    return [_csv(out / f"{which}.csv", header, rows), out / f"{which}.md"]


def make_fig6(out: Path) -> list[Path]:
    plt = plots.pyplot()
    alphas = np.linspace(1.0, 89.0, 89)
    etas = (0.75, 0.80, 0.85, 0.90)
    data = [[constants(SailParameters.from_degrees(a, eta=e)).d_min_m for e in etas]
            for a in alphas]  # fmt: skip
    fig, ax = plt.subplots(figsize=(6, 4))
    for k, e in enumerate(etas):
        ax.plot(alphas, [r[k] for r in data], label=f"eta = {e:.2f}")
    ax.set_xlabel("aperture alpha [deg]")
    ax.set_ylabel("d_min [m]")
    ax.set_title("Fig. 6: minimum offset for a stable Sun-pointing attitude")
    ax.legend()
    ax.grid(alpha=0.3)
    png = plots.save(fig, out / "fig6.png")
    plt.close(fig)
    return [png, _csv(out / "fig6.csv", ["alpha_deg", *(f"d_min_eta{e}" for e in etas)],
                      [[a, *r] for a, r in zip(alphas, data, strict=True)])]  # fmt: skip


def make_fig8(study: Study, alphas, out: Path) -> list[Path]:
    plt = plots.pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    rows = []
    for a in alphas:
        run = study.full(a, [0])[0]
        c = constants(SailParameters.from_degrees(a))
        days = run.records[:, 0] * c.time_unit_s / DAY_S
        el = run.elements
        L_km = SailParameters().L / 1e3
        axes[0].plot(days, el[:, 0] * L_km, label=f"alpha = {a:g} deg")
        axes[1].plot(days, el[:, 1])
        axes[2].plot(days, np.degrees(np.unwrap(el[:, 2])))
        rows += [[a, d, *e] for d, e in zip(days, el, strict=True)]
    axes[0].set_ylabel("a [km]")
    axes[1].set_ylabel("e")
    axes[2].set_ylabel("gamma = omega + Omega [deg]")
    axes[2].set_xlabel("time [days]")
    axes[0].legend(fontsize=8)
    axes[0].set_title("Fig. 8: osculating elements on Sigma, j = 0")
    fig.tight_layout()
    png = plots.save(fig, out / "fig8.png")
    plt.close(fig)
    return [png, _csv(out / "fig8.csv", ["alpha_deg", "t_days", "a", "e", "gamma_rad"], rows)]


def make_fig9(out: Path, order: int = 8) -> list[Path]:
    from lieavg.symbolic import averaged

    plt = plots.pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    rows = []
    for a in (30.0, 35.0, 40.0, 45.0, 50.0, 60.0, 70.0):
        ar = math.radians(a)
        Jmax = averaged.libration_action_limit(ar)
        Js = np.linspace(0, 0.98 * Jmax, 60)
        eta = SailParameters.from_degrees(a).eta
        series = [averaged.area_factors_numeric(J, ar, eta, order)[0] for J in Js]
        paper = [averaged.area_factor_paper(J, ar, eta) for J in Js]
        (line,) = ax.plot(Js, series, label=f"{a:g} deg")
        ax.plot(Js, paper, ls="--", color=line.get_color(), lw=0.8)
        rows += [[a, J, s, pp] for J, s, pp in zip(Js, series, paper, strict=True)]
    ax.set_xlabel("action (Phibar for Eq. 34, mean action J for the series)")
    ax.set_ylabel("area factor A_eff")
    ax.set_title(f"Fig. 9: A_eff, order {order} (solid) and Eq. 34 (dashed)")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    png = plots.save(fig, out / "fig9.png")
    plt.close(fig)
    return [png, _csv(out / "fig9.csv", ["alpha_deg", "action", f"A_eff_order{order}",
                                         "A_eff_eq34"], rows)]  # fmt: skip


def make_fig10(study: Study, alphas, js, out: Path, order: int = 8) -> list[Path]:
    from lieavg.symbolic import averaged

    plt = plots.pyplot()
    fig = plt.figure(figsize=(10, 7))
    top = fig.add_subplot(2, 1, 1)
    left, right = fig.add_subplot(2, 2, 3), fig.add_subplot(2, 2, 4)
    rows = []
    for a in alphas:
        runs = study.full(a, js, order=order)
        ar = math.radians(a)
        mp = np.array([runs[j].summary["mean_Phibar"] for j in js])
        star = np.array([runs[j].summary["A_eff_star"] for j in js])
        eta = SailParameters.from_degrees(a).eta
        eq34 = np.array([averaged.area_factor_paper(v, ar, eta) for v in mp])
        ser = np.array([runs[j].summary["A_eff_series_at_J_star"] for j in js])
        ok = np.array([runs[j].summary["stop_reason"] == "done" for j in js])
        (line,) = top.plot(js, mp, "o-", ms=3, label=f"alpha = {a:g} deg")
        col = line.get_color()
        left.plot(js, star, "-", color=col)
        left.plot(js, eq34, "--", color=col)
        right.semilogy(js, np.abs(star - eq34), "--", color=col)
        right.semilogy(js, np.abs(star - ser), "-", color=col)
        if (~ok).any():
            top.plot(np.array(js)[~ok], mp[~ok], "x", color="k")
        rows += [[a, j, m, s, e, sr, int(o)] for j, m, s, e, sr, o in zip(
            js, mp, star, eq34, ser, ok, strict=True)]  # fmt: skip
    top.set_ylabel("<Phibar> over the run")
    top.set_xlabel("j (Eq. 36)")
    top.legend(fontsize=8)
    top.set_title("Fig. 10: equivalent area; x = left region G before the end")
    left.set_xlabel("j")
    left.set_ylabel("A_eff* (solid), Eq. 34 (dashed)")
    right.set_xlabel("j")
    right.set_ylabel(f"|A_eff* - Eq. 34| (dashed), |A_eff* - order {order}| (solid)")
    right.set_title(
        "both at the run's <Phibar> (series: J* with <Phibar>(J*) = <Phibar>)", fontsize=8
    )
    fig.tight_layout()
    png = plots.save(fig, out / "fig10.png")
    plt.close(fig)
    header = ["alpha_deg", "j", "mean_Phibar", "A_eff_star", "A_eff_eq34",
              f"A_eff_order{order}_at_J_star", "full_year"]  # fmt: skip
    return [png, _csv(out / "fig10.csv", header, rows)]


def make_fig11(study: Study, alphas, js, out: Path) -> list[Path]:
    plt = plots.pyplot()
    alphas = [a for a in alphas if a in (45.0, 60.0)] or list(alphas)[:2]
    js = list(js)[:: max(1, len(js) // 19)]  # about 19 lines a panel, as the paper (j = 0:25:480)
    fig, axes = plt.subplots(3, len(alphas), figsize=(5 * len(alphas), 8), squeeze=False)
    rows = []
    for col, a in enumerate(alphas):
        full = study.full(a, js)
        tasks = [study.task("averaged_const", a, j, A_eff=full[j].summary["A_eff_star"])
                 for j in js]  # fmt: skip
        avg = study.run(tasks, f"Eq. 38, alpha {a:g}")
        for j, t in zip(js, tasks, strict=True):
            d = sigma_differences(full[j], avg[t.key])
            k = np.arange(d["n"])
            for r, key in enumerate(("da", "de", "dgamma")):
                axes[r][col].semilogy(k, np.maximum(d[key], 1e-18), lw=0.6)
            rows += [
                [a, j, int(i), da, de, dg]
                for i, da, de, dg in zip(k, d["da"], d["de"], d["dgamma"], strict=True)
            ][:: max(1, d["n"] // 400)]
        axes[0][col].set_title(f"Fig. 11: Eq. 38 (A_eff*) vs full, alpha = {a:g} deg")
        for r, lab in enumerate(("|a~ - a^|", "|e~ - e^|", "|gamma~ - gamma^| [rad]")):
            axes[r][col].set_ylabel(lab)
        axes[2][col].set_xlabel("iterate on Sigma")
    fig.tight_layout()
    png = plots.save(fig, out / "fig11.png")
    plt.close(fig)
    return [png, _csv(out / "fig11.csv", ["alpha_deg", "j", "iterate", "da", "de", "dgamma"],
                      rows)]  # fmt: skip


def reproduce(what: str, out: Path, *, ics: int, years: float, alphas, workers=None,
              scheduler=None, integrator: str = "auto",
              tol: float = ENSEMBLE_TOL) -> list[Path]:  # fmt: skip
    """Write the tables and figures ``what`` names (or all) into ``out``. ``tol`` is the Fig. 10
    ensemble's tolerance; Figs. 8 and 11 run at min(tol, TIGHT_TOL)."""
    from lieavg.runtime.studies import spread_indices

    out.mkdir(parents=True, exist_ok=True)
    if not (out / MARKER).exists():  # what lets a later reproduce write here again
        write_atomic(out / MARKER, json.dumps({"generator": "lieavg reproduce"}).encode())
    study = Study(out, years=years, tol=tol, workers=workers, scheduler=scheduler,
                  integrator=integrator)  # fmt: skip
    tight = replace(study, tol=min(tol, TIGHT_TOL))
    js = spread_indices(ics)
    # Fig. 10 before Fig. 8: its lane batches run the j = 0 trajectories Fig. 8 plots (at the
    # default tolerance), which Fig. 8 alone runs one lane per aperture
    todo = ["table2", "table3", "fig6", "fig9", "fig10", "fig8", "fig11"] if what == "all" \
        else [what]  # fmt: skip
    paths: list[Path] = []
    clock = _Clock(study)
    for item in todo:
        clock.start()
        if item in ("table2", "table3"):
            paths += make_table(item, out)
        elif item == "fig6":
            paths += make_fig6(out)
        elif item == "fig8":
            paths += make_fig8(tight, alphas, out)
        elif item == "fig9":
            paths += make_fig9(out)
        elif item == "fig10":
            paths += make_fig10(study, alphas, js, out)
        elif item == "fig11":
            paths += make_fig11(tight, alphas, js, out)
        clock.stop(item)
    params = {"what": what, "ics": ics, "years": years, "alphas": list(alphas), "tol": tol,
              "integrator": integrator, "scheduler": scheduler}  # fmt: skip
    return paths + [clock.write(out / TIMINGS, params)]


class _Clock:
    """Wall time of each item, split as the study's `Timings` split its ensembles; the rest of
    an item (reading runs back, CSV, plots) is ``other_s``."""

    def __init__(self, study: Study):
        self.study = study
        self.begin, self.cpu0 = time.perf_counter(), time.process_time()
        self.items: dict[str, dict] = {}

    def start(self) -> None:
        self.t0, self.before = time.perf_counter(), self.study.timings.as_dict()

    def stop(self, item: str) -> None:
        now = self.study.timings.as_dict()
        row = {k: now[k] - self.before[k] for k in now}
        row["wall_s"] = time.perf_counter() - self.t0
        row["other_s"] = row["wall_s"] - row["ensemble_s"]
        self.items[item] = row

    def write(self, path: Path, params: dict) -> Path:
        body = {"generator": "lieavg reproduce", "parameters": params,
                "wall_s": time.perf_counter() - self.begin,
                "cpu_s": time.process_time() - self.cpu0,
                "cpu": isa.cpu_model(), "isa": isa.describe(), "items": self.items,
                "note": "seconds; trajectories already stored are read, not rerun"}  # fmt: skip
        write_atomic(path, (json.dumps(body, indent=2) + "\n").encode())
        return path


__all__ = ["PAPER_ALPHAS", "reproduce"]
