"""The paper's §4 experiment and the order-truncation study, on top of the ensemble runner.

Every trajectory goes to its own file in a run directory (resumable); the studies read them
back, compare the averaged systems with the full one on Sigma, and return plain dicts that the
commands write as JSON/CSV and plot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lieavg.runtime.case import Case, paper
from lieavg.runtime.ensemble import Task, Timings, run_ensemble
from lieavg.runtime.errors import UsageError
from lieavg.runtime.experiment import N_PAPER_ICS, phi0_of_index
from lieavg.runtime.rundir import RunDir
from lieavg.symbolic.names import resonance_label

PAPER_ALPHAS = (35.0, 40.0, 45.0, 60.0)


def spread_indices(n: int) -> list[int]:
    """n Eq. 36 indices spread over 0..479 (always including 0)."""
    if not 1 <= n <= N_PAPER_ICS:
        raise ValueError(f"number of initial conditions {n} outside 1..{N_PAPER_ICS}")
    return sorted({int(round(v)) for v in np.linspace(0, N_PAPER_ICS - 1, n)})


@dataclass
class Run:
    """A finished trajectory: its summary in memory, its arrays read from disk when asked
    (a paper-size study holds thousands of them)."""

    summary: dict
    path: Path

    def _array(self, name: str) -> np.ndarray:
        with np.load(self.path) as z:
            return z[name]

    @property
    def records(self) -> np.ndarray:
        return self._array("records")

    @property
    def elements(self) -> np.ndarray:
        return self._array("elements")


@dataclass
class Study:
    """Where the runs of one study live, and how they are integrated."""

    out: Path
    years: float = 1.0
    tol: float = 1e-12
    gravity_gradient: bool = True
    integrator: str = "auto"
    workers: int | None = None
    scheduler: str | None = None
    case: Case | None = None  # the sail and orbit (None: the paper's); tasks set alpha
    force: bool = False  # a runs folder of another study is started again (RunDir's force)
    timings: Timings = field(default_factory=Timings)  # of its ensembles (copies share it)

    def base_case(self) -> Case:
        return self.case if self.case is not None else paper()

    def case_at(self, alpha_deg: float) -> Case:
        """The study's case at aperture ``alpha_deg``."""
        base = self.base_case()
        return base if base.alpha_deg == alpha_deg else base.replace(alpha_deg=alpha_deg)

    def rundir(self) -> RunDir:
        identity = {"years": self.years, "tol": self.tol, "gravity_gradient":
                    self.gravity_gradient, "integrator": self.integrator,
                    "case": self.base_case().to_dict()}  # fmt: skip
        gg = "gg" if self.gravity_gradient else "nogg"
        tag = f"{self.years:g}y-tol{self.tol:g}-{gg}-{self.integrator}"
        return RunDir(self.out / f"runs-{tag}", identity, force=self.force)

    def run(self, tasks: list[Task], label: str) -> dict[str, Run]:
        rd = self.rundir()
        run_ensemble(tasks, rd, workers=self.workers, scheduler=self.scheduler, label=label,
                     timings=self.timings)  # fmt: skip
        return {t.key: Run(rd.load_summary(t.key), rd.file(t.key)) for t in tasks}

    def task(self, model: str, alpha_deg: float, j: int, **kw) -> Task:
        phi0 = phi0_of_index(j, math.radians(alpha_deg))
        named = {k: ("{}_{}".format(*v) if k == "resonance" and v else v) for k, v in kw.items()}
        tag = "_".join(f"{k}{v}" for k, v in sorted(named.items()) if v not in (None, False))
        key = f"{model}_a{alpha_deg:g}_j{j:03d}" + (f"_{tag}" if tag else "")
        return Task(model=model, case=self.case_at(alpha_deg), phi0=phi0, years=self.years,
                    tol=self.tol,
                    gravity_gradient=self.gravity_gradient, integrator=self.integrator, key=key,
                    **kw)  # fmt: skip

    def full(self, alpha_deg: float, js: list[int], order: int = 8) -> dict[int, Run]:
        tasks = [self.task("full_g", alpha_deg, j, order=order) for j in js]
        runs = self.run(tasks, f"full system, alpha {alpha_deg:g}")
        return {j: runs[t.key] for j, t in zip(js, tasks, strict=True)}


def wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def sigma_differences(full: Run, avg: Run) -> dict[str, float | np.ndarray]:
    """|Delta a|, |Delta e|, |Delta gamma| iterate by iterate on Sigma, and their maxima."""
    fe, ae = full.elements, avg.elements
    n = min(len(fe), len(ae))
    d = np.abs(fe[:n] - ae[:n])
    d[:, 2] = np.abs(wrap(fe[:n, 2] - ae[:n, 2]))
    return {"n": n, "da": d[:, 0], "de": d[:, 1], "dgamma": d[:, 2],
            "max_da": float(d[:, 0].max()) if n else math.nan,
            "max_de": float(d[:, 1].max()) if n else math.nan,
            "max_dgamma": float(d[:, 2].max()) if n else math.nan,
            "crossings_full": len(fe), "crossings_avg": len(ae)}  # fmt: skip


# A run whose attitude makes within this many cycles of an integer number per orbit sits at a
# k:1 commensurability of the attitude with the orbit (Fig. 10's plateaus): there the orbital
# harmonics drive the attitude resonantly, which no normal form in powers of eps removes. Such
# runs are reported separately (never dropped); docs/results.md gives how far the other runs
# of its studies lie from a commensurability.
RESONANCE_HALF_WIDTH = 0.05


def attitude_cycles_per_orbit(run: Run) -> float:
    """The measured attitude frequency times the mean interval between Sigma crossings / 2 pi."""
    rec = run.records
    if len(rec) < 2:
        return math.nan
    return run.summary["omega_measured"] * float(np.diff(rec[:, 0]).mean()) / (2 * math.pi)


def resonance_of(cycles: float) -> int | None:
    """k when ``cycles`` per orbit lie within RESONANCE_HALF_WIDTH of the integer k."""
    if not math.isfinite(cycles):
        return None
    k = round(cycles)
    return int(k) if abs(cycles - k) < RESONANCE_HALF_WIDTH else None


def compare_orders(
    study: Study,
    alpha_deg: float,
    orders: list[int],
    js: list[int],
    gg_terms: bool,
    eps_order: int = 0,
    resonance: str | tuple[int, int] = "off",
) -> dict:
    """The order-truncation study: area factor and Sigma differences per order (and, with the
    gg terms, per eps order 0..K of their slow-rate corrections), and the paper's baseline
    (Eq. 38 with A_eff* of the full run, and with Eq. 34 at <Phibar>)."""
    from lieavg.symbolic import averaged

    full = study.full(alpha_deg, js)
    sail = study.case_at(alpha_deg).sail  # the sail the runs integrate
    alpha, eta = sail.alpha, sail.eta
    cycles = {j: attitude_cycles_per_orbit(full[j]) for j in js}
    resonant = {j: resonance_of(cycles[j]) for j in js}
    rows = []
    for k, order in [(k, o) for k in range(eps_order + 1) for o in orders]:
        forms = {j: _normal_form(study, alpha_deg, j, order, k, resonance) if gg_terms else None
                 for j in js}  # fmt: skip
        tasks = [study.task("averaged", alpha_deg, j, order=order, averaged_gg=gg_terms,
                            eps_order=k, resonance=forms[j]) for j in js]  # fmt: skip
        label = f"averaged order {order}" + (f", eps order {k}" if k else "")
        avg = study.run(tasks, label)
        if resonance == "auto" and gg_terms:
            for t in tasks:
                refuse_a_resonance_reached(t, avg[t.key].summary, avg[t.key].records, study=True)
        errs, errs_window, diffs = [], [], []
        for j, t in zip(js, tasks, strict=True):
            s = full[j].summary
            J = avg[t.key].summary["J"]
            a_series = averaged.area_factors_numeric(J, alpha, eta, order)[0]
            errs.append(abs(a_series - s["A_eff_star_periods"]))
            errs_window.append(abs(a_series - s["A_eff_star"]))
            diffs.append(sigma_differences(full[j], avg[t.key]))
        row = _row({"order": order, "eps_order": k}, errs, diffs)
        row["area_factor_error_window"] = float(np.mean(errs_window))
        row |= _nonresonant(js, resonant, diffs)
        row["per_ic"] = [{"j": j, **{key: d[key] for key in ("max_da", "max_de", "max_dgamma")},
                          "normal_form": resonance_label(forms[j])}
                         for j, d in zip(js, diffs, strict=True)]  # fmt: skip
        rows.append(row)
    base_tasks = [study.task("averaged_const", alpha_deg, j, A_eff=full[j].summary["A_eff_star"])
                  for j in js]  # fmt: skip
    base = study.run(base_tasks, "baseline Eq. 38 with A_eff*")
    eq34_tasks, eq34_errs = [], []
    for j in js:
        s = full[j].summary
        a34 = averaged.area_factor_paper(s["mean_Phibar"], alpha, eta)
        eq34_errs.append(abs(a34 - s["A_eff_star_periods"]))
        eq34_tasks.append(study.task("averaged_const", alpha_deg, j, A_eff=a34))
    eq34 = study.run(eq34_tasks, "baseline Eq. 38 with Eq. 34")
    base_diffs = [sigma_differences(full[j], base[t.key])
                  for j, t in zip(js, base_tasks, strict=True)]  # fmt: skip
    baseline = _row(
        {"method": "Eq. 38 with A_eff* of the full run (the paper's comparison)"},
        [0.0] * len(js),
        base_diffs,
    ) | _nonresonant(js, resonant, base_diffs)
    eq34_diffs = [sigma_differences(full[j], eq34[t.key])
                  for j, t in zip(js, eq34_tasks, strict=True)]  # fmt: skip
    baseline_eq34 = _row(
        {"method": "Eq. 38 with Eq. 34 at <Phibar>"}, eq34_errs, eq34_diffs
    ) | _nonresonant(js, resonant, eq34_diffs)
    per_ic = [{"j": j, "A_eff_star": full[j].summary["A_eff_star"],
               "A_eff_star_periods": full[j].summary["A_eff_star_periods"],
               "mean_Phibar": full[j].summary["mean_Phibar"],
               "stop_reason": full[j].summary["stop_reason"],
               "attitude_cycles_per_orbit": cycles[j], "resonance": resonant[j]}
              for j in js]  # fmt: skip
    return {"alpha_deg": alpha_deg, "case": study.case_at(alpha_deg).to_dict(),
            "years": study.years, "js": js, "gg_terms": gg_terms, "eps_order": eps_order,
            "resonance": resonance if isinstance(resonance, str) else "{}:{}".format(*resonance),
            "gravity_gradient": study.gravity_gradient, "orders": rows, "baseline": baseline,
            "baseline_eq34": baseline_eq34, "initial_conditions": per_ic}  # fmt: skip


def _normal_form(
    study: Study,
    alpha_deg: float,
    j: int,
    order: int,
    eps_order: int,
    resonance: str | tuple[int, int],
) -> tuple[int, int] | None:
    """The resonance a run's averaged gg model keeps: none ("off"), the one named, or the
    one `resonance_zones.choose_resonance` picks from its initial state ("auto")."""
    if resonance == "off":
        return None
    if resonance != "auto":
        return tuple(resonance)  # type: ignore[return-value]
    phi0 = phi0_of_index(j, math.radians(alpha_deg))
    return initial_resonance(study.case_at(alpha_deg), phi0, order, eps_order)


def _full_g_parameters(case: Case) -> list[float]:
    from lieavg.runtime import experiment as xp
    from lieavg.symbolic.scaling import constants

    pars = xp.model_parameters(case.sail, constants(case.sail))
    return [pars[n] for n in ("alpha", "eta", "eps", "c2", "c3", "c4", "nsun")]


def initial_resonance(case: Case, phi0: float, order: int, eps_order: int):
    """`resonance_zones.choose_resonance` at the case's full initial state with attitude phi0."""
    from lieavg.runtime import experiment as xp
    from lieavg.symbolic.resonance_zones import choose_resonance

    x_full = xp.full_initial_state(case.sail, phi0, case=case)
    return choose_resonance(x_full, _full_g_parameters(case), order, eps_order)


# crossings of Sigma at which an `auto` run's path is looked at, besides its end: the mean
# frequency drifts smoothly, and a commensurability crossed between two looks is caught too
PATH_LOOKS = 12


def refuse_a_resonance_reached(task: Task, summary: dict, records: np.ndarray,
                               study: bool = False) -> None:  # fmt: skip
    """An averaged gg run whose form `auto` chose from its initial state, and whose slow states
    carried it to another commensurability (into its zone, or across it: checked on up to
    PATH_LOOKS of its crossings of Sigma and at its end, `resonance_zones.resonance_reached`),
    is refused: the form it ran in stopped describing it there. The run is not rerun in the
    other form on its own: a run through two zones has no single form, and which one to keep
    is the user's choice."""
    from lieavg.symbolic.parameters import YEAR_S
    from lieavg.symbolic.resonance_zones import resonance_reached

    names = summary["record_columns"][1:]
    rec = np.asarray(records)
    picks = sorted({int(i) for i in np.linspace(0, len(rec) - 1, PATH_LOOKS).round()})
    picks = picks if len(rec) else []
    times = [float(rec[i, 0]) for i in picks] + [float(summary["t_end"])]
    states = [dict(zip(names, rec[i, 1:], strict=False)) for i in picks]
    states.append(summary["final_state"])
    orbits = [[float(st[n]) for n in ("x", "y", "vx", "vy", "lam")] for st in states]
    actions = [float(st.get("J", summary["J"])) for st in states]
    try:
        found = resonance_reached(times, orbits, actions, _full_g_parameters(task.case),
                                  task.order or 1, task.eps_order, task.resonance)  # fmt: skip
    except ValueError as exc:  # the orbit left where the zones are computed (e, a bound orbit)
        raise UsageError(
            f"the run (phi0 = {task.phi0:.6g} rad) could not be checked for the resonances its "
            f"path meets: {exc}; choose the form yourself (--resonance K:M or off)"
        ) from None
    if found is None:
        return
    t, (k, m) = found
    years = t * summary["time_unit_s"] / YEAR_S
    if study:
        fix = (f"run the study with --resonance {k}:{m} (every run then keeps that term, which "
               "holds off its zone too), or over a shorter span")  # fmt: skip
    else:
        fix = f"run it with --resonance {k}:{m} (resonance='{k}:{m}'), or over a shorter span"
    raise UsageError(
        f"the run (phi0 = {task.phi0:.6g} rad) started in the {resonance_label(task.resonance)} "
        f"form that --resonance auto chose from its initial state, but its orbit reached the "
        f"{k}:{m} commensurability by {years:.4g} years, where that form no longer holds: {fix}"
    )


def _nonresonant(js: list[int], resonant: dict, diffs: list[dict]) -> dict:
    """The maxima over the runs outside the k:1 resonances (NaN when every run is in one)."""
    kept = [d for j, d in zip(js, diffs, strict=True) if resonant[j] is None]
    return {f"{key}_nonresonant": float(max(d[key] for d in kept)) if kept else math.nan
            for key in ("max_da", "max_de", "max_dgamma")}  # fmt: skip


def _row(head: dict, errs: list[float], diffs: list[dict]) -> dict:
    return head | {
        "area_factor_error": float(np.mean(errs)),
        "area_factor_error_max": float(np.max(errs)),
        "max_da": float(max(d["max_da"] for d in diffs)),
        "max_de": float(max(d["max_de"] for d in diffs)),
        "max_dgamma": float(max(d["max_dgamma"] for d in diffs)),
        "mean_max_da": float(np.mean([d["max_da"] for d in diffs])),
        "mean_max_de": float(np.mean([d["max_de"] for d in diffs])),
        "mean_max_dgamma": float(np.mean([d["max_dgamma"] for d in diffs])),
    }
