"""One trajectory of the full or averaged system, with its analysis against the series."""

from __future__ import annotations

import math
import time

import numpy as np

from lieavg.runtime import experiment as xp
from lieavg.runtime.columns import quadrature_column
from lieavg.runtime.integrate import integrator
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.registry import AVERAGED_KINDS
from lieavg.symbolic.scaling import constants


def series_predictions(alpha: float, eta: float, phi0: float, Phi0: float, order: int) -> dict:
    """J of the initial attitude and the order-N series at that J (frozen pendulum, no gg)."""
    from lieavg.symbolic import series_numeric as averaged

    J = averaged.mean_action(phi0, Phi0, order)
    A_eff, A_perp, omega = averaged.area_factors_numeric(J, alpha, eta, order)
    return {"J": J, "A_eff_series": A_eff, "A_perp_series": A_perp, "omega_series": omega}


def series_at_mean_phibar(alpha: float, eta: float, mean_phibar: float, order: int) -> dict:
    """The series at the J* whose averaged Phibar is the run's (see symbolic.inversion)."""
    from lieavg.symbolic import series_numeric as averaged
    from lieavg.symbolic.inversion import action_of_mean_phibar

    Js = action_of_mean_phibar(mean_phibar, order, alpha)
    if math.isnan(Js):
        return {"J_star": Js, "A_eff_series_at_J_star": math.nan}
    return {
        "J_star": Js,
        "A_eff_series_at_J_star": averaged.area_factors_numeric(Js, alpha, eta, order)[0],
    }


def averaged_initial_state(task, p: SailParameters, pars: dict) -> tuple[np.ndarray, dict]:
    """Averaged initial state and parameters of the full initial condition of ``task``."""
    from lieavg.symbolic.averaged_model import full_to_averaged

    pars = dict(pars)
    x_full = xp.full_initial_state(p, task.phi0, case=task.case)
    if task.model == "averaged_const":
        if task.A_eff is None:
            raise ValueError("the constant-area model needs an area factor (Task.A_eff)")
        pars["A_eff"] = float(task.A_eff)
        return np.asarray(x_full[2:]), pars
    p_full = [pars[n] for n in ("alpha", "eta", "eps", "c2", "c3", "c4", "nsun")]
    x_avg, p_avg, psi = full_to_averaged(
        x_full, p_full, task.order or 1, gg=task.averaged_gg, eps_order=task.eps_order
    )
    pars["J"] = p_avg[-1]
    if getattr(task, "resonance", None) is not None:  # J and psi are the model's states
        return np.asarray((*x_avg, p_avg[-1], psi)), pars
    return np.asarray(x_avg), pars


def mean_action_drift(task, records: np.ndarray, pars: dict) -> dict:
    """J_mean_drift of a full run: the spread (max - min) over the run of the mean action of
    the full state, by the order-(N, K) osculating-to-mean map with that state's delta, theta
    and slow rates. It is taken on Sigma, once per orbit at the same orbital phase, which does
    what an average over each orbit does: the orbit-phase dependence is the same in every
    sample. What is left is the theory's residual and any secular change of J, the quantity
    the averaged models hold constant. J_mean_trend: the mean of the last tenth of the run
    minus that of the first. NaN where the map does not apply: a run that leaves region G."""
    from lieavg.symbolic import series_numeric

    phi, Phi, x, y, vx, vy, lam = records[:, 1:8].T
    if len(records) < 2 or not np.all(np.abs(phi) < pars["alpha"]):
        return {"J_mean_drift": math.nan, "J_mean": math.nan, "J_mean_trend": math.nan}
    gg = task.gravity_gradient
    eps, c2, c3, nsun = (pars[k] for k in ("eps", "c2", "c3", "nsun"))
    delta = eps**2 * c2 / np.hypot(x, y) ** 3 if gg else np.zeros_like(x)
    theta = np.arctan2(y, x) - lam
    K = task.eps_order if gg else 0
    rates = None
    if K:
        rates = np.array([series_numeric.slow_rates(row, eps, c2, c3, nsun, K)
                          for row in records[:, 3:8]])  # fmt: skip
    order = task.order if task.order is not None else 1
    J = series_numeric.mean_actions(phi, Phi, order, delta, theta, rates)
    tenth = max(1, len(J) // 10)
    return {"J_mean_drift": float(J.max() - J.min()), "J_mean": float(J.mean()),
            "J_mean_trend": float(J[-tenth:].mean() - J[:tenth].mean())}  # fmt: skip


def with_mean_action_drift(task, summary: dict, arrays: dict) -> tuple[dict, dict]:
    """A full run's summary with J_mean_drift and its companions added (simulate's)."""
    if task.model_key.full:
        pars = prepare(task)["pars"]
        summary = summary | {"eps_order": task.eps_order}
        summary |= mean_action_drift(task, arrays["records"], pars)
    return summary, arrays


INTEGRATORS = ("auto", "dop853", "taylor")
# what tasks must share to run in one lane batch (the per-task J, A_eff ride in the parameters)
BATCH_KEYS = ("model", "case", "years", "tol", "order", "averaged_gg", "eps_order",
              "resonance", "gravity_gradient")  # fmt: skip


def resolve_integrator(choice: str, model: str, batch: bool, resonant: bool = False) -> str:
    """The integrator to use: ``auto`` picks the faster one, as bench/integrate.py and
    bench/taylor.py measure it on this kind of machine: for one full-system trajectory the
    generated DOP853 (a single-lane Taylor run costs more at equal tolerance), for ensembles
    the Taylor integrator in SIMD lanes, and for the averaged systems the Taylor integrator
    always (large slow-time steps, where DOP853's global error is ~1e4 x tol), except a
    resonant averaged model (``resonant``), whose forcing harmonics make the Taylor recurrences
    of each step cost ~100x the DOP853 stages it replaces (docs/architecture.md). Without a C
    compiler: DOP853, whose runtime falls back to the CasADi backend."""
    if choice not in INTEGRATORS:
        raise ValueError(f"integrator {choice!r}: allowed {', '.join(INTEGRATORS)}")
    if choice != "auto":
        return choice
    from lieavg.runtime import ccompile

    try:
        ccompile.find_compiler()
    except ccompile.CompilerError:
        return "dop853"
    if resonant:
        return "dop853"
    if model in AVERAGED_KINDS or batch:
        return "taylor"
    return "dop853"


def _integrator(kind: str, key):
    from lieavg.runtime import ccompile

    ccompile.refuse_an_untrusted_cache()  # before the model's derivation, not after it
    if kind == "taylor":
        from lieavg.runtime.taylor import taylor_integrator

        return taylor_integrator(key)
    return integrator(key)


def integrator_for(task, batch: bool):
    """(kind, compiled integrator) that runs ``task`` alone (batch=False) or in an ensemble."""
    kind = resolve_integrator(getattr(task, "integrator", "auto"), task.model, batch,
                              getattr(task, "resonance", None) is not None)  # fmt: skip
    return kind, _integrator(kind, task.model_key)


def prepare(task) -> dict:
    """Initial state, parameters, span and time unit of a task."""
    p = task.case.sail
    c = constants(p)
    pars = xp.model_parameters(p, c, gravity_gradient=task.gravity_gradient)
    if task.model_key.full:
        y0 = xp.full_initial_state(p, task.phi0, case=task.case)
        return {"p": p, "y0": y0, "pars": pars, "t1": task.years * xp.year_fast(c),
                "time_unit": c.time_unit_s}  # fmt: skip
    y0, pars = averaged_initial_state(task, p, pars)
    return {"p": p, "y0": y0, "pars": pars, "t1": task.years * xp.year_slow(c),
            "time_unit": c.T_s}  # fmt: skip


def simulate(task, t_eval=None) -> tuple[dict, dict[str, np.ndarray]]:
    """Integrate one ``ensemble.Task``; returns (JSON-able summary, arrays for the .npz).
    ``t_eval``: output times [s] from the start (checked by `validate.output_times`), where
    the integrator's dense output gives the state (the arrays' ``samples``)."""
    kind, integ = integrator_for(task, batch=False)
    prep = prepare(task)
    t_out = None
    if t_eval is not None:  # in the model's time; the span's end as t1 (a unit change's ulp)
        t_out = np.minimum(np.asarray(t_eval, dtype=float) / prep["time_unit"], prep["t1"])
    start = time.perf_counter()
    traj = integ.run(prep["y0"], prep["pars"], prep["t1"], rtol=task.tol, atol=task.tol,
                     t_out=t_out)  # fmt: skip
    summary, arrays = summarize(task, traj, prep, time.perf_counter() - start, kind)
    if t_out is not None:
        samples = np.array(traj.samples, dtype=float)  # NaN after a stop: not reached
        arrays |= {"t_eval": np.asarray(t_eval, dtype=float), "samples": samples}
        summary["sample_columns"] = [
            "t",
            *traj.state_names,
            *(quadrature_column(q) for q in traj.quad_names),
        ]
    return summary, arrays


def simulate_batch(tasks) -> list[tuple[dict, dict[str, np.ndarray]]]:
    """Integrate tasks that share model, aperture, span and tolerance in SIMD lanes (Taylor);
    per-task parameters (J, A_eff) ride in the rows of a parameter matrix."""
    first = tasks[0]
    if any(getattr(t, k) != getattr(first, k) for t in tasks for k in BATCH_KEYS):
        raise ValueError("a batch must share model, case, span, tolerance and order")
    integ = _integrator("taylor", first.model_key)
    preps = [prepare(t) for t in tasks]
    y0s = np.array([pr["y0"] for pr in preps])
    pm = np.array([integ.params_vector(pr["pars"]) for pr in preps])
    start = time.perf_counter()
    trajs = integ.run_batch(y0s, pm, preps[0]["t1"], rtol=first.tol, atol=first.tol)
    wall = (time.perf_counter() - start) / len(tasks)
    return [
        summarize(t, tr, pr, wall, "taylor") for t, tr, pr in zip(tasks, trajs, preps, strict=True)
    ]


def averaged_area_factor(task, p: SailParameters, pars: dict) -> dict:
    """The A_eff an averaged model flies with: the given one (constant-area model), the
    order-N series at its J (the frozen orbit's model); none for the gravity-gradient model,
    whose area factor moves with delta and theta along the orbit (A_eff_note says so)."""
    if "A_eff" in pars:
        return {"A_eff": float(pars["A_eff"])}
    if task.averaged_gg:
        return {"A_eff": math.nan, "A_eff_note": "varies along the orbit with delta and theta "
                "(the gravity-gradient terms): no single value"}  # fmt: skip
    from lieavg.symbolic import series_numeric

    order = task.order or 1
    return {"A_eff": series_numeric.area_factors_numeric(pars["J"], p.alpha, p.eta, order)[0]}


def summarize(task, traj, prep: dict, wall: float, kind: str) -> tuple[dict, dict]:
    """The summary and arrays of one finished trajectory."""
    p, pars, time_unit = prep["p"], prep["pars"], prep["time_unit"]
    ns = len(traj.state_names)
    rec = traj.records
    ix = 1 + traj.state_names.index("x")  # columns x, y, vx, vy of the records
    elements = xp.osculating_elements(rec[:, ix : ix + 4]) if len(rec) else np.zeros((0, 3))
    summary = {
        "model": traj.model,
        "alpha_deg": task.alpha_deg,
        "case": task.case.to_dict(),
        "phi0": task.phi0,
        "gravity_gradient": task.gravity_gradient,
        "crossings": int(len(rec)),
        "t_end": traj.t_end,
        "t_end_s": traj.t_end * time_unit,
        "stop_reason": traj.stop_reason,
        "final_state": {n: float(v) for n, v in zip(traj.state_names, traj.y_end, strict=False)},
        "steps": traj.steps,
        "rejected": traj.rejected,
        "integrator": kind,
        "wall_s": wall,
        "time_unit_s": time_unit,  # the records' t and the t_end above are in this unit
        "record_columns": [
            "t",
            *traj.state_names,
            *(quadrature_column(q) for q in traj.quad_names),
            *traj.quad_names,
        ],
    }
    if task.model_key.full:
        nq = len(traj.quad_names)
        sigma_a_u = rec[:, 1 + ns + nq + traj.quad_names.index("a_u")] if len(rec) else []
        summary |= {
            "mean_Phibar": traj.quad_average("Phibar"),
            "A_eff_star": -traj.quad_average("a_u"),
            "A_perp_star": traj.quad_average("a_perp"),
            "A_eff_star_periods": -traj.period_average("a_u"),
            "mean_Phibar_periods": traj.period_average("Phibar"),
            "A_eff_star_sigma": float(-np.mean(sigma_a_u)) if len(rec) else math.nan,
            "omega_measured": traj.omega_measured,
        }
        if task.model == "full_piecewise":
            summary["region_switches"] = traj.region_switches
            summary["final_region"] = traj.final_region
        if task.order:
            summary |= series_predictions(p.alpha, p.eta, task.phi0, 0.0, task.order)
            summary |= series_at_mean_phibar(p.alpha, p.eta, summary["mean_Phibar"], task.order)
    else:
        summary["eps_order"] = task.eps_order
        summary["J"] = pars.get("J", math.nan)  # the initial one where J is a state
        if task.model == "averaged":
            from lieavg.symbolic.names import resonance_label

            summary["normal_form"] = resonance_label(getattr(task, "resonance", None))
        summary |= averaged_area_factor(task, p, pars)
    arrays = {"records": rec, "elements": elements, "y_end": traj.y_end}
    return summary, arrays
