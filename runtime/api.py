"""The public Python API, re-exported by ``import lieavg`` (docs/api.md).

Each function takes a `Case` (None: the paper's) and returns a `Result`: the fields of the
matching CLI command's JSON output as attributes, its arrays, and ``to_dict()``. The CLI
commands are thin layers over these functions.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from pathlib import Path

import numpy as np

from lieavg.runtime import validate
from lieavg.runtime.case import Case, CaseError, paper
from lieavg.runtime.errors import UsageError
from lieavg.symbolic.parameters import YEAR_S
from lieavg.symbolic.registry import USER_NAMES

MODEL_KINDS = USER_NAMES  # the users' model names and their kinds (`registry.USER_NAMES`)
INTEGRATORS = ("auto", "dop853", "taylor")


class Result:
    """A command's result: ``r.A_eff``, ``r["A_eff"]``, ``r.arrays["records"]``, ``r.to_dict()``."""

    task: object = None  # the validated `ensemble.Task` a simulate result came from

    def __init__(self, fields: dict, arrays: dict[str, np.ndarray] | None = None, tables=None):
        self._fields = dict(fields)
        self.arrays = dict(arrays or {})
        self._tables = tables  # a function of the result that builds its named tables

    @property
    def tables(self) -> dict:
        """The result's named tables (`tables.Table`: columns with units, SI values): for a
        run, ``records`` (crossings of Sigma) and, with t_eval, ``samples``."""
        if self._tables is None:
            return {}
        if callable(self._tables):
            self._tables = self._tables(self)
        return self._tables

    def _table(self, table: str | None):
        from lieavg.runtime.tables import pick

        tables = self.tables
        return pick(tables, table, "samples" if "samples" in tables else "records")

    def to_dataframe(self, table: str | None = None):
        """One table as a pandas DataFrame (default: ``samples`` if t_eval was given, else
        ``records``); ``df.attrs`` holds the units and the run's case and settings."""
        return self._table(table).to_dataframe()

    def to_xarray(self, table: str | None = None):
        """One table as an xarray Dataset along t [s], with units and descriptions as the
        variables' attributes and the run's case and settings as the Dataset's."""
        return self._table(table).to_xarray()

    def __getattr__(self, name: str):
        fields = self.__dict__.get("_fields", {})
        if name in fields:
            return fields[name]
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(f"no field {name!r}; fields: {', '.join(fields)}")

    def __getitem__(self, name: str):
        return self._fields[name]

    def __dir__(self):
        return [*super().__dir__(), *self._fields, *self.arrays]

    def keys(self):
        return self._fields.keys()

    def to_dict(self) -> dict:
        """The JSON-able fields (what ``--json`` prints)."""
        return dict(self._fields)

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={v!r}" for k, v in list(self._fields.items())[:6])
        return f"Result({shown}, ...)"


def _case(case: Case | None) -> Case:
    if case is None:
        return paper()
    if not isinstance(case, Case):
        raise TypeError(f"case must be a lieavg.Case, not {type(case).__name__}")
    return case


def make_task(
    case: Case | None = None,
    model: str = "full",
    *,
    order: int = 8,
    phi0: float | None = None,
    j: int | None = None,
    years: float = 1.0,
    tol: float = 1e-12,
    gravity_gradient: bool = True,
    integrator: str = "auto",
    gg: bool = False,
    eps_order: int = 0,
    resonance="off",
):
    """The `ensemble.Task` of one trajectory, validated (what `simulate` runs). ``gg``: the
    averaged model with the series' gravity-gradient terms; ``eps_order``: their slow-rate
    corrections (averaged model) or the order of the mean-action map (full models' J_mean_drift);
    ``resonance``: "off" (default), "auto" or (k, m) / "k:m", the commensurability of the
    attitude with the orbit whose terms the averaged gg model keeps (`symbolic.resonant_model`;
    "auto": the zone the initial state lies in, if any)."""
    from lieavg.runtime.ensemble import Task
    from lieavg.runtime.experiment import N_PAPER_ICS, phi0_of_index

    case = _case(case)
    if model not in MODEL_KINDS:
        raise UsageError(f"model {model!r}: allowed {', '.join(MODEL_KINDS)}")
    if integrator not in INTEGRATORS:
        raise UsageError(f"integrator {integrator!r}: allowed {', '.join(INTEGRATORS)}")
    validate.order(order, "order", minimum=1 if model == "averaged" else 0)
    alpha = case.sail.alpha
    if (phi0 is None) == (j is None):
        raise UsageError("give exactly one of phi0 (initial attitude [rad]) or j (Eq. 36 index)")
    if j is not None:
        if not 0 <= j < N_PAPER_ICS:
            raise UsageError(f"j={j} is outside 0..{N_PAPER_ICS - 1}")
        phi0 = phi0_of_index(j, alpha)
    elif not (isinstance(phi0, int | float) and math.isfinite(phi0)):
        raise CaseError("phi0", phi0, "a finite number [rad]")
    elif model != "piecewise":
        case.check_attitude(phi0)
    elif not abs(phi0) <= math.pi:
        raise CaseError("phi0", phi0, "an angle in [-pi, pi] rad")
    validate.years(years, "years")
    validate.tolerance(tol, "tol")
    if gg and model != "averaged":
        raise UsageError("gg=True selects the averaged model's gravity-gradient terms: use it "
                         "with model='averaged'")  # fmt: skip
    if gg and not gravity_gradient:
        raise UsageError("gg=True and gravity_gradient=False contradict each other")
    validate.eps_order(
        eps_order, "eps_order", gg=gravity_gradient, fix="not with gravity_gradient=False"
    )
    validate.eps_order(eps_order, "eps_order", gg=gg or model != "averaged", fix="add gg=True")
    form = validate.resonance(resonance, "resonance", gg=gg, fix="add gg=True")
    validate.resonant_orbit(case, form)
    kind = MODEL_KINDS[model]
    task = Task(model=kind, case=case, phi0=float(phi0), years=float(years), tol=float(tol),
                order=order, gravity_gradient=bool(gravity_gradient), integrator=integrator,
                averaged_gg=bool(gg), eps_order=int(eps_order),
                key=f"{kind}_a{case.alpha_deg:g}_phi{phi0:.12g}")  # fmt: skip
    if form == "off":
        return task
    if form == "auto":
        from lieavg.runtime.studies import initial_resonance

        form = initial_resonance(case, float(phi0), order, int(eps_order))
    return dataclasses.replace(task, resonance=form)


def simulate(
    case: Case | None = None,
    model: str = "full",
    *,
    order: int = 8,
    phi0: float | None = None,
    phi0_deg: float | None = None,
    j: int | None = None,
    years: float = 1.0,
    tol: float = 1e-12,
    gravity_gradient: bool = True,
    integrator: str = "auto",
    gg: bool = False,
    eps_order: int = 0,
    resonance="off",
    t_eval=None,
    progress=None,
) -> Result:
    """One trajectory of the case's sail, with its analysis against the series.

    model: "full" (region G), "piecewise" (both panels' shadowing) or "averaged".
    order: the averaging order N of the series and of the averaged model (default 8).
    phi0 [rad], phi0_deg [deg] or j (the Eq. 36 index 0..479): the initial attitude, Phi0 = 0;
    give exactly one. years: the span (default 1). tol: rtol = atol (default 1e-12).
    gravity_gradient: the torque of the gravity gradient (c2; default True).
    integrator: "auto" (the faster one for this model), "dop853" or "taylor".
    gg: the averaged model with the series' gravity-gradient terms; eps_order: their slow-rate
    corrections (a full run: the order of J_mean_drift's mean-action map); resonance: "off",
    "auto" or "k:m", the commensurability whose terms the averaged gg model keeps.
    t_eval: output times [s] from the start, nondecreasing, within the span: the state there by
    the integrator's dense output (``result.tables["samples"]``).
    progress: True (a bar on a terminal), False, or a callable(stage, done, total).

    Returns a `Result`: the fields of ``lieavg simulate --json``; arrays records (one row per
    crossing of Sigma, in the model's units, columns named by ``record_columns``), elements
    (a, e, gamma there), y_end and, with t_eval, samples; ``tables`` in SI units, with
    ``to_dataframe()`` and ``to_xarray()``. A full run also reports J_mean_drift."""
    from lieavg.runtime.simulate import simulate as run_task
    from lieavg.runtime.simulate import with_mean_action_drift
    from lieavg.symbolic.progress import reporting

    if phi0_deg is not None:
        if phi0 is not None:
            raise UsageError("give phi0 [rad] or phi0_deg [deg], not both")
        if not _finite(phi0_deg):
            raise CaseError("phi0_deg", phi0_deg, "a finite number [deg]")
        phi0 = math.radians(phi0_deg)
    task = make_task(case, model, order=order, phi0=phi0, j=j, years=years, tol=tol,
                     gravity_gradient=gravity_gradient, integrator=integrator, gg=gg,
                     eps_order=eps_order, resonance=resonance)  # fmt: skip
    ts = None if t_eval is None else validate.output_times(t_eval, years * YEAR_S, "t_eval")
    with reporting(progress):
        summary, arrays = with_mean_action_drift(task, *run_task(task, t_eval=ts))
    if resonance == "auto":
        from lieavg.runtime.studies import refuse_a_resonance_reached

        refuse_a_resonance_reached(task, summary, arrays["records"])
    result = Result(summary, arrays, tables=_sail_tables(task))
    result.task = task
    return result


def _sail_tables(task):
    def build(result: Result) -> dict:
        from lieavg.runtime.run_tables import sail_tables

        return sail_tables(result.to_dict(), result.arrays, task)

    return build


def area_factors(
    case: Case | None = None,
    order: int = 8,
    J: float = 0.05,
    *,
    delta: float = 0.0,
    theta: float = 0.0,
    delta_weight: str = "1",
    eps_order: int = 0,
    delta_rates=None,
    theta_rates=None,
) -> Result:
    """A_eff, A_perp and omega of the order-N averaged model at mean action J (the case's
    aperture and reflectance), and Eq. 34 at the same J. ``eps_order`` K > 0: with the
    slow-rate corrections at the rates d^k delta/ds^k, d^k theta/ds^k (K each, default 0)."""
    import time

    from lieavg.runtime.commands.series import delta_weight as parse_weight
    from lieavg.symbolic import series_numeric as averaged

    case = _case(case)
    order = validate.order(order, "order")
    if not (isinstance(theta, int | float) and math.isfinite(theta)):
        raise UsageError(f"theta={theta!r}: a finite angle [rad]")
    if not 0 <= delta <= 1:
        raise UsageError(f"delta={delta}: allowed [0, 1] (delta = eps^2 c2 / r^3, a small "
                         "perturbation: negative delta is no gravity gradient)")  # fmt: skip
    w = parse_weight(delta_weight)
    rates = _slow_rates(eps_order, delta, delta_rates, theta_rates)
    a, eta = case.sail.alpha, case.sail.eta
    jmax = averaged.libration_action_limit(a)
    if not 0.0 <= J < jmax:
        raise UsageError(
            f"J={J} is outside the libration domain of G for alpha = "
            f"{case.alpha_deg:g} deg: allowed 0 <= J < {jmax:.10g} (the pendulum orbit "
            "reaching |phi| = alpha)"
        )
    t0 = time.perf_counter()
    A_eff, A_perp, omega = averaged.area_factors_numeric(J, a, eta, order, delta, theta, w, rates)
    slow = {"eps_order": eps_order, "delta_rates": [d for d, _ in rates],
            "theta_rates": [t for _, t in rates]} if eps_order else {}  # fmt: skip
    return Result({
        "alpha_deg": case.alpha_deg, "eta": eta, "order": order, "action": J,
        "delta": delta, "theta": theta, "A_eff": A_eff, "A_perp": A_perp,
        "A_eff_paper": averaged.area_factor_paper(J, a, eta), "omega": omega, "J_max": jmax,
        "seconds": time.perf_counter() - t0, "case": case.to_dict(),
    } | slow)  # fmt: skip


def _slow_rates(eps_order, delta, delta_rates, theta_rates) -> tuple:
    """((d1, t1), ..., (dK, tK)) from the given lists (zeros where not given), checked."""
    K = validate.eps_order(eps_order, "eps_order", gg=delta != 0, fix="give delta > 0")
    if not K:
        if delta_rates or theta_rates:
            raise UsageError("delta_rates= and theta_rates= need eps_order= K > 0")
        return ()
    out = []
    for name, given in (("delta_rates", delta_rates), ("theta_rates", theta_rates)):
        vals = [0.0] * K if given is None else list(given)
        if len(vals) != K or not all(_finite(v) for v in vals):
            raise UsageError(f"{name}={given!r}: {K} finite numbers (k = 1..{K})")
        out.append([float(v) for v in vals])
    return tuple(zip(out[0], out[1], strict=True))


def _finite(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def compare(
    case: Case | None = None,
    orders=(1, 2, 4, 8),
    *,
    ics: int = 6,
    years: float = 0.1,
    tol: float = 1e-12,
    gg: bool = False,
    gravity_gradient: bool = True,
    integrator: str = "auto",
    scheduler: str | None = None,
    out: str | Path | None = None,
    eps_order: int = 0,
    force: bool = False,
    resonance="off",
    progress=None,
) -> Result:
    """The order-truncation study on the case: for each averaging order, the area-factor error
    against the full runs and the averaged-vs-full orbit differences on Sigma, with the paper's
    baselines. ``out``: where the runs are kept (None: a temporary folder, removed after);
    ``force``: into a folder that holds other files or another study's runs (those runs are
    replaced). ``eps_order`` K (with ``gg``): rows for each eps order 0..K of the slow-rate
    corrections. ``resonance`` (with ``gg``): "off" (default), "auto" (each run's zone, from its
    initial state) or "k:m", the commensurability whose terms each averaged model keeps; each
    ``per_ic`` entry names its "normal_form". ``progress``: True, False or a callable(stage,
    done, total) (None: a bar on a terminal)."""
    from lieavg.runtime.studies import Study, compare_orders, spread_indices
    from lieavg.symbolic.progress import reporting

    case = _case(case)
    orders = sorted({validate.order(o, "orders") for o in orders})
    if not orders or any(o < 1 or o > 40 for o in orders):
        raise UsageError(f"orders={orders} must be integers in 1..40")
    if not 1 <= ics <= 480:
        raise UsageError(f"ics={ics} must be in 1..480")
    validate.years(years, "years", maximum=10)
    validate.tolerance(tol, "tol")
    if gg and not gravity_gradient:
        raise UsageError("gg=True and gravity_gradient=False contradict each other")
    validate.eps_order(eps_order, "eps_order", gg=gg, fix="add gg=True")
    form = validate.resonance(resonance, "resonance", gg=gg, fix="add gg=True")
    validate.resonant_orbit(case, form)
    if integrator not in INTEGRATORS:
        raise UsageError(f"integrator {integrator!r}: allowed {', '.join(INTEGRATORS)}")
    validate.scheduler(scheduler)
    if out is not None:
        out = validate.out_folder(out, marker="runs-*/manifest.json", force=force)

    def run(folder: Path) -> dict:
        study = Study(folder, years=years, tol=tol, gravity_gradient=gravity_gradient,
                      scheduler=scheduler, integrator=integrator, case=case,
                      force=force)  # fmt: skip
        with reporting(progress):
            return compare_orders(study, case.alpha_deg, orders, spread_indices(ics), gg,
                                  eps_order, resonance=form)  # fmt: skip

    if out is not None:
        return Result(run(Path(out)))
    with tempfile.TemporaryDirectory(prefix="lieavg-compare-") as tmp:
        return Result(run(Path(tmp)))
