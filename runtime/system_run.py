"""Running and exporting a `lieavg.System`: its full and averaged models through the generated
C integrators (DOP853 or Taylor; the CasADi fallback only without a compiler), the C bundle,
the CasADi Functions."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lieavg.runtime import ccompile
from lieavg.symbolic import system as _symbolic
from lieavg.symbolic.system import SystemDefinitionError

MODELS = ("full", "averaged")
INTEGRATORS = ("dop853", "taylor")
EXPORT_FORMATS = ("c", "casadi", "fmu")


@dataclass
class SystemResult:
    """One run of a System's model: the final state by name, the recorded crossings and the
    states at the requested times, in the system's own time."""

    system: str
    model: str
    averaging_order: int | None
    state_names: tuple[str, ...]
    initial_state: dict[str, float]
    final_state: dict[str, float]
    t_end: float
    stop_reason: str
    steps: int
    rejected: int
    integrator: str
    t_eval: np.ndarray
    states: np.ndarray  # (len(t_eval), n_states)
    records: dict[str, np.ndarray] = field(default_factory=dict)  # crossing -> (t, states...)
    eps_order: int = 0  # the averaged model's order in the small parameter
    units: dict[str, str] = field(default_factory=dict)  # the System's declared units
    # a forced system's averaged model: "nonresonant" or "resonant K:L" (else None)
    normal_form: str | None = None

    @property
    def tables(self) -> dict:
        """Named tables (`tables.Table`): ``samples`` (the states at t_eval, when given) and
        one per declared crossing, by its name; columns t and the states, with the System's
        units (``System(units=...)``; psi in rad)."""
        from lieavg.runtime.columns import Column
        from lieavg.runtime.tables import Table

        def col(name: str) -> Column:
            unit = "rad" if name in ("psi", "phi") and self.model == "averaged" else \
                self.units.get(name, "")  # fmt: skip
            what = "time" if name == "t" else f"state {name}"
            return Column(name, unit, what, "1")

        cols = tuple(col(n) for n in ("t", *self.state_names))
        attrs = {"system": self.system, "model": self.model, "integrator": self.integrator,
                 "averaging_order": self.averaging_order, "eps_order": self.eps_order,
                 "stop_reason": self.stop_reason, "normal_form": self.normal_form}  # fmt: skip
        attrs = {k: v for k, v in attrs.items() if v is not None}
        out = {}
        if len(self.t_eval):
            out["samples"] = Table(
                "samples",
                "the states at the requested times (t_eval)",
                cols,
                np.column_stack([self.t_eval, self.states]),
                attrs,
            )
        for name, rows in self.records.items():
            out[name] = Table(name, f"one row per crossing {name}", cols, rows, attrs)
        return out

    def _table(self, table: str | None):
        from lieavg.runtime.tables import pick

        tables = self.tables
        return pick(tables, table, next(iter(tables), None))

    def to_dataframe(self, table: str | None = None):
        """One table as a pandas DataFrame (default: samples, else the first crossing's)."""
        return self._table(table).to_dataframe()

    def to_xarray(self, table: str | None = None):
        """One table as an xarray Dataset along t, with the System's units as attributes."""
        return self._table(table).to_xarray()

    def to_dict(self) -> dict:
        """JSON-able: every field, arrays as lists."""
        return {
            "system": self.system, "model": self.model, "averaging_order": self.averaging_order,
            "eps_order": self.eps_order,
            "state_names": list(self.state_names), "initial_state": self.initial_state,
            "final_state": self.final_state, "t_end": self.t_end,
            "stop_reason": self.stop_reason, "steps": self.steps, "rejected": self.rejected,
            "integrator": self.integrator, "t_eval": self.t_eval.tolist(),
            "states": self.states.tolist(),
            "records": {k: v.tolist() for k, v in self.records.items()},
            "record_columns": ["t", *self.state_names],
            **({"normal_form": self.normal_form} if self.normal_form else {}),
        }  # fmt: skip


def _model(system: _symbolic.System, model: str, order: int | None, parameters: dict,
           eps_order: int = 0, resonance=None, fourier_order=None):  # fmt: skip
    if model not in MODELS:
        raise SystemDefinitionError(f"model must be one of {', '.join(MODELS)}, not {model!r}")
    if model == "full":
        if order is not None or eps_order:
            raise SystemDefinitionError(
                "order and eps_order are the averaged model's; the full model takes neither"
            )
        if resonance is not None or fourier_order is not None:
            raise SystemDefinitionError(
                "resonance and fourier_order are the averaged model's; the full model takes neither"
            )
        return system.full_model(), None
    if order is None:
        raise SystemDefinitionError("the averaged model needs its averaging order (order=N)")
    av = system.averaged(
        order,
        {k: v for k, v in parameters.items() if k in {p.name for p in system.parameters}},
        eps_order=eps_order,
        **(
            {"resonance": resonance, "fourier_order": fourier_order}
            if resonance is not None or fourier_order is not None
            else {}
        ),
    )
    return av.model, av


def _refuse_a_resonance_reached(system, av, names, traj, ts) -> None:
    """A run that `auto` started in the non-resonant form, whose slow states carried it where
    that form needs a resonance (checked at the end and at up to 20 of the output times), is
    refused: its averaged model stopped describing it there."""
    from lieavg.symbolic.forced_system import needed_resonance

    inside = [z for z in system.slow if z in system.hamiltonian.free_symbols]
    if not inside:
        return  # J and the sizes are constant along a non-resonant run
    rows = np.asarray(traj.samples)[:, : len(names)] if len(ts) else np.zeros((0, len(names)))
    picks = list(range(0, len(rows), max(1, len(rows) // 20)))
    checks = [(float(ts[i]), rows[i]) for i in picks] + [(float(traj.t_end), traj.y_end)]
    for t, row in checks:
        state = dict(zip(names, (float(v) for v in row), strict=False))
        if not all(math.isfinite(v) for v in state.values()):
            continue
        kl = needed_resonance(av, state["J"], {z.name: state[z.name] for z in inside})
        if kl is not None:
            raise SystemDefinitionError(
                f"the run started outside any resonance but its slow states reached the "
                f"{kl[0]}:{kl[1]} resonance by t = {t:.6g}, where the non-resonant form no "
                f"longer holds: run it with resonance={kl}"
            )


def _resolve_resonance(system, model: str, order, initial, values: dict, resonance,
                       fourier_order):  # fmt: skip
    """resonance as `System.averaged` takes it: "auto" becomes the one the initial full state
    needs (`forced_system.choose_resonance`)."""
    if not isinstance(resonance, str):
        return resonance
    if resonance != "auto" or system.forcing_angle is None or model != "averaged":
        raise SystemDefinitionError(
            f"resonance {resonance!r}: give (k, l), None, or 'auto' (a forced system's "
            "averaged model)"
        )
    from lieavg.symbolic.forced_system import choose_resonance

    return choose_resonance(system, order, initial or {}, values, fourier_order)


_COMPILED: dict = {}  # (model fingerprint, integrator) -> its integrator, in this process


def _compiled(m, integrator: str):
    """The compiled integrator of an OdeModel (its source and library cached on disk by its
    equations, and kept here for the process)."""
    key = (m.fingerprint(), integrator)
    if key in _COMPILED:
        return _COMPILED[key]
    ccompile.refuse_an_untrusted_cache()
    from lieavg.runtime.integrate import Integrator
    from lieavg.runtime.source_cache import cached_source

    if integrator == "taylor":
        if not (m.crossings or m.guard or m.period):
            raise SystemDefinitionError(
                "the Taylor integrator needs at least one declared event (a crossing, guard or "
                "period); use integrator='dop853' for this model"
            )
        from lieavg.runtime.taylor import model_taylor_integrator

        out = model_taylor_integrator(m)
    else:
        try:
            out = Integrator(cached_source(m))
        except ccompile.CompilerError as exc:
            if "no C compiler" not in str(exc):
                raise
            from lieavg.runtime.fallback import FallbackIntegrator

            out = FallbackIntegrator(m, reason=str(exc))
    _COMPILED[key] = out
    return out


def _initial(system: _symbolic.System, m, av, initial: dict, values: dict) -> dict[str, float]:
    """The model's initial state from ``initial`` by name; for the averaged model a full state
    (q, p and the slow states) is mapped to (J, psi) by `to_mean`, and psi defaults to 0."""
    names = m.state_names
    given = {str(getattr(k, "name", k)): float(v) for k, v in initial.items()}
    fast = (system.q.name, system.p.name)
    forced = getattr(av, "forced", False)
    if system.forcing_angle is not None:  # the forcing angle starts at 0 unless given
        given.setdefault(system.forcing_angle.name, 0.0)
    if forced and "J" not in given and set(fast) & set(given):
        missing = [n for n in (*fast, *(z.name for z in system.slow)) if n not in given]
        if missing:
            raise SystemDefinitionError(f"initial lacks {', '.join(missing)}")
        slow = {z.name: given.pop(z.name) for z in system.slow}
        q, p = given.pop(fast[0]), given.pop(fast[1])
        Mv = given.pop(system.forcing_angle.name)
        unknown = set(given)
        given = {**slow, **av.mean_state(q, p, Mv, **values, **slow)}
    elif av is not None and "J" not in given and set(fast) & set(given):
        missing = [n for n in (*fast, *(z.name for z in system.slow)) if n not in given]
        if missing:
            raise SystemDefinitionError(f"initial lacks {', '.join(missing)}")
        slow = {z.name: given.pop(z.name) for z in system.slow}
        J, psi = av.to_mean(given.pop(fast[0]), given.pop(fast[1]), **values, **slow)
        unknown = set(given)
        given = {**slow, "J": J, "psi": psi}
    else:
        if av is not None:
            given.setdefault(av.angle.name if forced else "psi", 0.0)
        unknown = set(given) - set(names)
    if unknown:
        raise SystemDefinitionError(
            f"initial names {', '.join(sorted(unknown))}, which is not "
            f"a state of {m.name} ({', '.join(names)})"
        )
    missing = [n for n in names if n not in given]
    if missing:
        raise SystemDefinitionError(f"initial lacks {', '.join(missing)}")
    for n, v in given.items():
        if not math.isfinite(v):
            raise SystemDefinitionError(f"initial {n} = {v} is not finite")
    return {n: given[n] for n in names}


def simulate(
    system: _symbolic.System,
    model: str = "full",
    *,
    order: int | None = None,
    initial: dict,
    t_end: float,
    parameters: dict | None = None,
    tol: float = 1e-10,
    integrator: str = "dop853",
    t_eval=None,
    eps_order: int = 0,
    resonance=None,
    fourier_order: int | None = None,
) -> SystemResult:
    """Integrate the full or the averaged (averaging order ``order``) model of ``system`` from
    ``initial`` ({state name: value}; for the averaged model either its own state, slow states
    with J and psi, or the full state, mapped by `to_mean`) over [0, t_end], with rtol = atol =
    tol. ``parameters`` overrides the defaults; ``t_eval``: times to report the state at;
    ``eps_order``: the averaged model's order in the small parameter (`System.averaged`).
    A forced system's averaged model takes ``resonance`` (None, (k, l) or "auto": the
    resonance the initial state is in, `forced_system.choose_resonance`) and
    ``fourier_order``; the result's ``normal_form`` says which form ran."""
    if integrator not in INTEGRATORS:
        raise SystemDefinitionError(
            f"integrator must be one of {', '.join(INTEGRATORS)}, not {integrator!r}"
        )
    _check_t_end(t_end)
    ts = _output_times(t_eval, t_end)  # refused before the derivation
    if not (isinstance(tol, (int, float)) and 0 < tol <= 1e-3):
        raise SystemDefinitionError(f"tol must be in (0, 1e-3], not {tol!r}")
    values = {k.name: v for k, v in system.resolve(parameters or {}, need_slow=False).items()}
    auto = resonance == "auto"
    resonance = _resolve_resonance(system, model, order, initial, values, resonance,
                                   fourier_order)  # fmt: skip
    m, av = _model(system, model, order, values, eps_order, resonance, fourier_order)
    y0 = _initial(system, m, av, initial, values)
    integ = _compiled(m, integrator)
    pars = {n: values[n] for n in m.param_names}
    traj = integ.run(list(y0.values()), pars, float(t_end), rtol=tol, atol=tol, t_out=ts)
    ns = len(m.state_names)
    if auto and resonance is None:
        _refuse_a_resonance_reached(system, av, m.state_names, traj, ts)
    records = {}
    if m.crossings:
        records[m.crossings[0].name] = traj.records[:, : 1 + ns]
        for name, rows in traj.event_records.items():
            records[name] = rows[:, : 1 + ns]
    return SystemResult(
        system=system.name, model=model, averaging_order=order, state_names=m.state_names,
        initial_state=y0,
        final_state={n: float(v) for n, v in zip(m.state_names, traj.y_end, strict=False)},
        t_end=float(traj.t_end), stop_reason=traj.stop_reason, steps=traj.steps,
        rejected=traj.rejected, integrator=integrator, t_eval=ts,
        states=np.asarray(traj.samples)[:, :ns], records=records, eps_order=eps_order,
        units=dict(getattr(system, "units", {})),
        normal_form=getattr(av, "normal_form_label", None),
    )  # fmt: skip


def export(
    system: _symbolic.System,
    format: str = "c",
    out: str | Path = "export",
    *,
    model: str = "full",
    order: int | None = None,
    parameters: dict | None = None,
    initial: dict | None = None,
    t_end: float | None = None,
    force: bool = False,
    fmi: int = 3,
    binary: bool = False,
    tol: float | None = None,
    eps_order: int = 0,
    resonance=None,
    fourier_order: int | None = None,
) -> list[str]:
    """Write the C bundle (``format="c"``: model C, DOP853 and Taylor integrators, drivers,
    CasADi Functions, Makefile) or the CasADi Functions (``"casadi"``) of a System's model
    into the folder ``out``, or its FMU (``"fmu"``: FMI ``fmi`` 3 or 2, Model Exchange and
    Co-Simulation, ``binary`` adds one for this platform) to the file ``out`` (PATH.fmu);
    returns the file names. The events are the model's declaration; ``initial`` and
    ``parameters`` are the start values, ``tol`` the FMU's Co-Simulation tolerance; a forced
    system's averaged model takes ``resonance`` ((k, l) or None) and ``fourier_order``."""
    if format not in EXPORT_FORMATS:
        raise SystemDefinitionError(
            f"format must be one of {', '.join(EXPORT_FORMATS)}, not {format!r}"
        )
    values = {k.name: v for k, v in system.resolve(parameters or {}, need_slow=False).items()}
    resonance = _resolve_resonance(system, model, order, initial, values, resonance,
                                   fourier_order)  # fmt: skip
    m, av = _model(system, model, order, values, eps_order, resonance, fourier_order)
    if format == "fmu":
        y0 = _initial(system, m, av, _rest_state(system, av, values) if initial is None
                      else initial, values)  # fmt: skip
        return _export_fmu(system, m, y0, values, Path(out), t_end=t_end, fmi=fmi,
                           binary=binary, tol=tol, force=force)  # fmt: skip
    out = Path(out)
    if format == "casadi":
        from lieavg.runtime.commands.generate import ensure_writable
        from lieavg.symbolic.emit_casadi import casadi_functions, serialized
        from lieavg.symbolic.files import write_atomic

        ensure_writable(out, force, marker=f"{m.name}_rhs.casadi")
        files = serialized(casadi_functions(m))
        for name, data in files.items():
            write_atomic(out / name, data)
        return sorted(files)
    from lieavg.runtime.commands.export import export_bundle

    y0 = _initial(system, m, av, _rest_state(system, av, values) if initial is None
                  else initial, values)  # fmt: skip
    setup = {
        "params": [(n, values[n]) for n in m.param_names],
        "x0": list(y0.items()),
        "t_end": _default_t_end(system, values, t_end),
        "n_steps": 200000,
        "n_print": 100,
    }
    return export_bundle(m, out, setup, force=force)


def _rest_state(system: _symbolic.System, av, values: dict) -> dict:
    """At rest at the equilibrium (J = 0 for the averaged model), the slow states at 0."""
    import sympy as sp

    pt = system.resolve(values, need_slow=False) | {z: 0.0 for z in system.slow}
    initial = {z.name: 0.0 for z in system.slow}
    if system.forcing_angle is not None:
        initial[system.forcing_angle.name] = 0.0
    if getattr(av, "forced", False):
        return initial | {"J": 0.0, av.angle.name: 0.0}
    if av is not None:
        return initial | {"J": 0.0, "psi": 0.0}
    return initial | {system.q.name: float(sp.sympify(system.q0).evalf(subs=pt)),
                      system.p.name: float(sp.sympify(system.p0).evalf(subs=pt))}  # fmt: skip


def _default_t_end(system: _symbolic.System, values: dict, t_end: float | None) -> float:
    """t_end, or 100 linear periods of the fast motion."""
    if t_end is not None:
        return _check_t_end(t_end)
    return 100 * 2 * math.pi / max(_omega0(system, values), 1e-300)


def _output_times(t_eval, t_end: float) -> np.ndarray:
    """t_eval as `validate.output_times` checks it (none: an empty array)."""
    from lieavg.runtime import validate
    from lieavg.runtime.errors import UsageError

    if t_eval is None or np.size(t_eval) == 0:
        return np.zeros(0)
    try:
        return validate.output_times(t_eval, float(t_end), "t_eval", unit=" (the system's time)")
    except UsageError as exc:
        raise SystemDefinitionError(str(exc)) from None


def _check_t_end(t_end: object) -> float:
    if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
        raise SystemDefinitionError(f"t_end must be a finite time > 0, not {t_end!r}")
    return float(t_end)


def _export_fmu(system, m, y0: dict, values: dict, out: Path, *, t_end, fmi: int,
                binary: bool, tol: float | None, force: bool) -> list[str]:  # fmt: skip
    """The FMU of a System's model (`symbolic.emit_fmu`, profile "system") written to ``out``."""
    from lieavg.runtime import fmu, validate
    from lieavg.runtime.errors import UsageError

    if fmi not in (2, 3):
        raise SystemDefinitionError(f"fmi must be 3 or 2, not {fmi!r}")
    kind = "averaged" if "J" in m.state_names else "full"
    tol = fmu.TOLERANCE[kind] if tol is None else tol
    if not (isinstance(tol, (int, float)) and 1e-15 <= tol <= 1e-3):
        raise SystemDefinitionError(f"tol must be in [1e-15, 1e-3], not {tol!r}")
    try:
        validate.out_file(out, "out", suffix=".fmu",
                          ours=lambda path: force or fmu.is_lieavg_fmu(path))  # fmt: skip
    except UsageError as exc:
        raise SystemDefinitionError(str(exc)) from None
    start = {
        "profile": "system",
        "x0": y0,
        "parameters": {n: values[n] for n in m.param_names},
        "tolerance": float(tol),
        "experiment": {
            "stop_time": _default_t_end(system, values, t_end),
            "tolerance": fmu.ME_TOLERANCE,
        },  # fmt: skip
        "doc": {
            system.q.name: f"fast coordinate {system.q.name}",
            system.p.name: f"fast momentum {system.p.name}",
            "J": "mean action of the fast motion (constant in the averaged model)",
            "psi": "mean angle of the fast motion",
            "phi": "resonant angle k psi - l M of the mean motion",
        }
        | {z.name: f"slow state {z.name}" for z in system.slow}
        | (
            {system.forcing_angle.name: "forcing angle"} if system.forcing_angle is not None else {}
        ),  # fmt: skip
    }
    return fmu.export_fmu(m, out, start, fmi=fmi, binary=binary)


def _omega0(system: _symbolic.System, values: dict) -> float:
    import sympy as sp

    pt = system.resolve(values, need_slow=False)
    pt |= {z: 0.0 for z in system.slow if z not in pt}
    return float(sp.sympify(system.omega0).evalf(20, subs=pt))


class System(_symbolic.System):
    __doc__ = _symbolic.System.__doc__

    # the functions above, as methods: one signature each, with its keywords for help()
    simulate = simulate
    export = export
