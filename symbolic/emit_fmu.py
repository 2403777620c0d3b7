"""A source FMU (FMI 3.0 or 2.0, Model Exchange and Co-Simulation) of one model.

The FMU's independent variable is time in seconds. Its states are the model's (adimensional:
lengths in L, slow-time velocities in L / T_s, fast-time rates in 1 / time unit), and every
SI quantity a system simulation needs is an output. The physical parameters of the sail and
the orbit's environment are tunable; the model's constants (eps, c2, c3, c4, nsun, ...) are
calculated parameters, computed in C from the same SymPy expressions as `scaling.constants`,
so setting alpha or m_s changes every constant that depends on it, as ``lieavg simulate
--alpha`` does. Co-Simulation steps with the runtime's DOP853 integrator (the same generated
translation unit, events located on its dense output); Model Exchange reports Sigma, the G
guard and the piecewise switching functions as event indicators.

Everything that names a variable (the C glue and both model descriptions) is rendered from
one table, `variables`.

The same glue serves a user's `lieavg.System` (setup key ``profile`` = "system"): its states,
its parameters (tunable, with their defaults), its observables as outputs, one event indicator
and one Int32 counter ``n_<name>`` per declared crossing, its guard; time is the system's own
time, taken as seconds.
"""

from __future__ import annotations

import uuid
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import sympy as sp

from . import __version__
from .codegen_common import cse_program
from .emit_c import CPrinter, render
from .emit_integrator import integrator_source, with_quadratures
from .hashing import sha256_text
from .model import OdeModel
from .names import has_attitude
from .scaling import physical_symbols, symbolic_constants

GLUE = "lieavg_fmu.c"
FMI_VERSIONS = (3, 2)

# the sail's physical parameters: (FMU name, symbol name in `physical_symbols`, SI unit,
# description); names as in a case file's [sail] table, alpha in radians
PHYSICAL = (
    ("alpha", "alpha", "rad", "aperture angle of the two panels"),
    ("d", "d", "m", "offset of the bus from the panels' hinge"),
    ("eta", "eta", "1", "reflectance of the panels"),
    ("m_b", "m_b", "kg", "mass of the bus"),
    ("m_s", "m_s", "kg", "mass of the sail"),
    ("w", "w", "m", "width of a panel"),
    ("h", "h", "m", "height of a panel"),
    ("I_zeta_b", "I_zeta_b", "kg.m2", "moment of inertia of the bus about its axis"),
    ("p_SR", "p_SR", "Pa", "solar radiation pressure at 1 au"),
    ("mu", "mu", "m3/s2", "gravitational parameter of the Earth"),
    ("J2", "J2", "1", "the Earth's J2"),
    ("R", "R_E", "m", "the Earth's equatorial radius"),
    ("L", "L", "m", "length unit of the adimensional states"),
)
# the physical parameters' ranges (low, high, open): a value outside is refused by fmiSet
# with a message, as a case file's would be
RANGES = {
    "alpha": (0.0, 1.5707963267948966, True),
    "eta": (0.0, 1.0, True),
    **{n: (0.0, None, True) for n in ("m_b", "m_s", "w", "h", "I_zeta_b", "p_SR", "mu", "R", "L")},
    "J2": (0.0, None, False),
    "n_sun": (0.0, None, False),
    "tolerance": (1e-15, 1e-3, False),
}
# fixed, not tunable: the length unit and mu set the states' units (T_s = sqrt(L^3 / mu)), so
# changing them during a run would move the orbit the adimensional states stand for
FIXED = {"L": "fixed", "mu": "fixed"}
# calculated parameters, in the order they are computed (name, unit, description)
CALCULATED = (
    ("k11", "1", "torque coefficient k11 (positive for a helio-stable sail)"),
    ("k20", "1", "torque coefficient k20"),
    ("k02", "1", "torque coefficient k02"),
    ("eps", "1", "ratio of attitude to orbit time scales"),
    ("c2", "1", "gravity-gradient constant (0 with gravity_gradient false)"),
    ("c3", "1", "J2 constant"),
    ("c4", "1", "SRP acceleration constant"),
    ("T_s", "s", "slow (orbit) time unit sqrt(L^3 / mu)"),
    ("time_unit_s", "s", "fast (attitude) time unit eps T_s"),
    ("nsun", "1", "the Sun's mean motion in slow-time units"),
    ("k20_k11", "1", "k20 / k11"),
    ("k02_k11", "1", "k02 / k11"),
)
STATE_UNITS = {
    "phi": ("rad", "attitude angle phi = varphi - lam (the sail axis from the Sun direction)"),
    "Phi": ("rad/t_unit", "attitude rate d phi / dt in fast time"),
    "x": ("L", "position x in the orbit plane"),
    "y": ("L", "position y in the orbit plane"),
    "vx": ("L/T_s", "velocity x in slow time"),
    "vy": ("L/T_s", "velocity y in slow time"),
    "lam": ("rad", "longitude of the Sun"),
}
OUTPUTS = (
    ("r_x_m", "m", "position x"),
    ("r_y_m", "m", "position y"),
    ("v_x_mps", "m/s", "velocity x"),
    ("v_y_mps", "m/s", "velocity y"),
    ("a_m", "m", "osculating semi-major axis (Kepler, mu)"),
    ("e", "1", "osculating eccentricity"),
    ("gamma", "rad", "osculating longitude of the perigee omega + Omega"),
    (
        "a_srp_x_mps2",
        "m/s2",
        "SRP acceleration x (the acceleration other than the Earth's point mass and J2)",
    ),
    ("a_srp_y_mps2", "m/s2", "SRP acceleration y"),
)


@dataclass(frozen=True)
class Variable:
    """One FMU variable; ``vr`` is its value reference (unique over all types, as FMI 3
    requires; FMI 2 uses the same numbers)."""

    name: str
    vr: int
    type: str  # "Float64", "Int32" or "Boolean"
    causality: str
    variability: str
    initial: str | None
    start: float | int | bool | None
    unit: str | None
    description: str
    derivative: int | None = None  # vr of the state this is the derivative of
    range: tuple[float | None, float | None, bool] | None = None  # (min, max, open)


@dataclass(frozen=True)
class Units:
    """Adimensional units named as such, with their SI factors at the export's case."""

    factors: dict[str, tuple[dict[str, int], float]]

    @staticmethod
    def of(L: float, T_s: float, time_unit_s: float) -> Units:
        base = {
            "s": ({"s": 1}, 1.0),
            "m": ({"m": 1}, 1.0),
            "m/s": ({"m": 1, "s": -1}, 1.0),
            "m/s2": ({"m": 1, "s": -2}, 1.0),
            "kg": ({"kg": 1}, 1.0),
            "kg.m2": ({"kg": 1, "m": 2}, 1.0),
            "Pa": ({"kg": 1, "m": -1, "s": -2}, 1.0),
            "m3/s2": ({"m": 3, "s": -2}, 1.0),
            "rad": ({"rad": 1}, 1.0),
            "1": ({}, 1.0),
            "L": ({"m": 1}, L),
            "L/T_s": ({"m": 1, "s": -1}, L / T_s),
            "rad/t_unit": ({"rad": 1, "s": -1}, 1.0 / time_unit_s),
        }
        for name in {u for u, _ in STATE_UNITS.values()}:  # the derivatives' units
            dims, f = base[name]
            base[_per_second(name)] = ({**dims, "s": dims.get("s", 0) - 1}, f)
        return Units(base)


def _per_second(unit: str) -> str:
    return "1/s" if unit == "1" else f"{unit}/s"


SAIL, SYSTEM = "sail", "system"


def profile(setup: dict) -> str:
    """Whose variables the FMU carries: the sail's (physical parameters, calculated constants,
    orbit outputs) or a System's (its own parameters and observables)."""
    kind = setup.get("profile", SAIL)
    if kind not in (SAIL, SYSTEM):
        raise ValueError(f"FMU profile {kind!r}: offered {SAIL}, {SYSTEM}")
    return kind


def variables(model: OdeModel, setup: dict) -> list[Variable]:
    """Every variable of the FMU of ``model`` with the start values of ``setup`` (keys
    ``x0`` {state: value}, ``tolerance``; the sail's ``physical`` {FMU name: value}, ``J``,
    ``gg``; a System's ``parameters`` {name: value}; optionally ``doc`` {FMU name:
    description}, the case file's)."""
    out: list[Variable] = []

    # the sail's physical ranges for the sail's FMU; a System's from its setup alone
    ranges = dict(RANGES) if profile(setup) == SAIL else {"tolerance": RANGES["tolerance"]}
    ranges |= setup.get("ranges", {})

    def add(*args, **kw) -> Variable:
        if args[2] == "parameter" and args[0] in ranges:
            kw.setdefault("range", ranges[args[0]])
        v = Variable(args[0], len(out), *args[1:], **kw)
        out.append(v)
        return v

    sail = profile(setup) == SAIL
    doc = setup.get("doc", {})
    add("time", "Float64", "independent", "continuous", None, None, "s", "time")
    for name in model.state_names:
        unit, desc = STATE_UNITS[name] if sail else (None, doc.get(name, f"state {name}"))
        st = add(
            name, "Float64", "output", "continuous", "exact", float(setup["x0"][name]), unit, desc
        )
        add(
            f"der({name})",
            "Float64",
            "local",
            "continuous",
            "calculated",
            None,
            _per_second(unit) if unit else None,
            f"time derivative of {name}",
            derivative=st.vr,
        )
    if not sail:
        _system_variables(model, setup, add)
        twice = sorted({v.name for v in out if [w.name for w in out].count(v.name) > 1})
        if twice:
            raise ValueError(
                f"{model.name}: the FMU variable name {', '.join(twice)} is "
                "used twice (an observable named as a state or parameter?)"
            )
        return out
    for name, _, unit, desc in PHYSICAL:
        desc = doc.get(name, desc)
        add(
            name,
            "Float64",
            "parameter",
            FIXED.get(name, "tunable"),
            "exact",
            float(setup["physical"][name]),
            unit,
            desc,
        )
    add(
        "n_sun",
        "Float64",
        "parameter",
        "tunable",
        "exact",
        float(setup["physical"]["n_sun"]),
        "rad/s",
        doc.get("n_sun", "mean motion of the Sun"),
    )
    if "J" in model.param_names:
        add(
            "J",
            "Float64",
            "parameter",
            "tunable",
            "exact",
            float(setup["J"]),
            "1",
            "mean action of the attitude libration (the averaged model's invariant)",
        )
    add(
        "tolerance",
        "Float64",
        "parameter",
        "tunable",
        "exact",
        float(setup["tolerance"]),
        "1",
        "Co-Simulation: rtol = atol of the DOP853 steps inside doStep",
    )
    for name, unit, desc in CALCULATED:
        add(name, "Float64", "calculatedParameter", "tunable", "calculated", None, unit, desc)
    for name, unit, desc in OUTPUTS:
        add(name, "Float64", "output", "continuous", "calculated", None, unit, desc)
    for name, desc in event_indicators(model):
        add(name, "Float64", "local", "continuous", "calculated", None, "1", desc)
    _add_counters(model, add)
    add(
        "gravity_gradient",
        "Boolean",
        "parameter",
        "tunable",
        "exact",
        bool(setup["gg"]),
        None,
        "gravity-gradient torque on (c2 as derived) or off (c2 = 0)",
    )
    return out


def _system_variables(model: OdeModel, setup: dict, add) -> None:
    """A System's variables after its states: its parameters, the tolerance, its observables
    (outputs), the event indicators and one counter per crossing."""
    doc = setup.get("doc", {})
    for name in model.param_names:
        add(name, "Float64", "parameter", "tunable", "exact", float(setup["parameters"][name]),
            None, doc.get(name, f"parameter {name}"))  # fmt: skip
    add("tolerance", "Float64", "parameter", "tunable", "exact", float(setup["tolerance"]),
        "1", "Co-Simulation: rtol = atol of the DOP853 steps inside doStep")  # fmt: skip
    for name, expr in model.observables.items():
        add(name, "Float64", "output", "continuous", "calculated", None, None,
            doc.get(name, f"{name} = {expr}"))  # fmt: skip
    for name, desc in event_indicators(model):
        add(name, "Float64", "local", "continuous", "calculated", None, "1", desc)
    _add_counters(model, add)


def _add_counters(model: OdeModel, add) -> None:
    for c in model.crossings:
        cond = f", {c.where} {'<' if c.where_sign < 0 else '>'} 0" if c.where else ""
        add(f"n_{c.name}", "Int32", "output", "discrete", "calculated", None, None,
            f"number of crossings of {c.name} ({c.state} = 0{cond}) since the start")  # fmt: skip


def event_indicators(model: OdeModel) -> list[tuple[str, str]]:
    """(variable name, description) of the Model Exchange event indicators, in order: read
    from the model's declaration (its crossings, its guard, its switching functions)."""
    out = []
    for c in model.crossings:
        cond = f" with {c.where} {'<' if c.where_sign < 0 else '>'} 0" if c.where else ""
        out.append((f"z_{c.name}", f"{c.state}: the line of {c.name}; a crossing{cond} "
                                   f"counts in n_{c.name}"))  # fmt: skip
    g = model.guard
    if g is not None:
        out += [
            ("z_guard_plus", f"{g.limit} - {g.state}: the guard (the simulation ends at 0)"),
            ("z_guard_minus", f"{g.limit} + {g.state}: the guard (the simulation ends at 0)"),
        ]
    if model.switching:
        out += [
            (f"z_switch_{k}", f"switching function s{k} (a panel turns lit or dark)")
            for k in range(len(model.switching))
        ]
    return out


def _crossing_contexts(model: OdeModel) -> list[dict]:
    """The crossings as the glue template reads them, in declaration order: each one's state
    index, indicator and counter names, and the C condition (in ``xp``, the new side, and the
    state ``y``) under which a sign change counts (direction and where)."""
    out = []
    for row in model.crossing_table():
        conds = {0: [], 1: ["!xp"], 2: ["xp"]}[row["kind"]]
        if row["where"] >= 0:
            conds.append(f"y[{row['where']}] {'<' if row['sign'] < 0 else '>'} 0")
        name = row["name"]
        out.append({"i": row["i"], "name": name, "indicator": f"z_{name}",
                    "counter": f"n_{name}", "counts": " && ".join(conds) or "1"})  # fmt: skip
    return out


def observables_c(model: OdeModel, vr: dict[str, int]) -> list[str]:
    """C statements: each observable of ``model`` from the state ``y``, the parameters
    ``c->p`` and the time ``t`` (model time), CSE'd, assigned to its output variable."""
    if not model.observables:
        return []
    names = {s: f"y[{i}]" for i, s in enumerate(model.states)}
    names |= {s: f"c->p[{i}]" for i, s in enumerate(model.params)}
    names[model.time] = "t"
    pr = CPrinter(names)
    defs, reduced = cse_program([], list(model.observables.values()), "o")
    lines = [f"const double {s.name} = {pr.doprint(e)};" for s, e in defs]
    lines += [f"c->v[{vr[n]}] = {pr.doprint(e)};"
              for n, e in zip(model.observables, reduced, strict=True)]  # fmt: skip
    return lines


def constants_c(names: dict[str, str]) -> list[str]:
    """C statements: the calculated parameters from the physical ones (``names``: symbol name
    -> C expression of its value), CSE'd; each result assigned to ``out_<name>``."""
    exprs = symbolic_constants()
    wanted = ("k11", "k20", "k02", "eps", "c2", "c3", "c4", "T_s", "time_unit_s")
    syms = {s: names[s.name] for s in physical_symbols()}
    pr = CPrinter(syms)
    defs, reduced = cse_program([], [exprs[k] for k in wanted], "u")
    lines = [f"const double {s.name} = {pr.doprint(e)};" for s, e in defs]
    lines += [f"out_{k} = {pr.doprint(e)};" for k, e in zip(wanted, reduced, strict=True)]
    return lines


def _sail_outputs(model: OdeModel, rhs: tuple[sp.Expr, ...]) -> dict[str, sp.Expr]:
    """The sail's SI outputs as expressions in the state, with L, T (T_s), c3 and the
    model-to-slow time scale as symbols (what `update_values` computes in C)."""
    from .symbols import vx, vy, x, y

    L, T, c3, scale = _GLUE_SYMBOLS
    r = sp.sqrt(x**2 + y**2)
    hh = x * vy - y * vx
    ex, ey = vy * hh - x / r, -vx * hh - y / r
    i = model.states.index
    acc = [rhs[i(v)] / scale + q / r**3 + c3 * q / r**5 for q, v in ((x, vx), (y, vy))]
    return {"r_x_m": x * L, "r_y_m": y * L, "v_x_mps": vx * L / T, "v_y_mps": vy * L / T,
            "a_m": L / (2 / r - vx**2 - vy**2), "e": sp.sqrt(ex**2 + ey**2),
            "gamma": sp.atan2(ey, ex), "a_srp_x_mps2": acc[0] * L / T**2,
            "a_srp_y_mps2": acc[1] * L / T**2}  # fmt: skip


# the glue's own quantities in the sail's output expressions: L, T_s, c3 and d(model time)/d tau
_GLUE_SYMBOLS = sp.symbols("_glue_L _glue_T _glue_c3 _glue_scale", positive=True)


def unknown_exprs(model: OdeModel, table: list[Variable]) -> list[tuple[int, dict]]:
    """[(region index, {unknown name: expression in the states and parameters})]: the state
    derivatives (the rhs, its named intermediates substituted) and the Float64 outputs other
    than the states (the sail's SI outputs, a System's observables), per region of a
    piecewise model; what the directional derivatives and `ModelStructure` are built from."""
    sail = any(v.name == "gravity_gradient" for v in table)
    states = list(model.state_names)
    outputs = [v.name for v in table if v.causality == "output" and v.type == "Float64"
               and v.name not in states]  # fmt: skip
    regions = [(r.index, r.rhs) for r in model.regions] or [(0, model.rhs)]
    out = []
    for index, rhs in regions:
        rhs = tuple(model.closed(e) for e in rhs)  # in the states and parameters alone
        extra = _sail_outputs(model, rhs) if sail else dict(model.observables)
        exprs = {f"der({n})": rhs[k] for k, n in enumerate(states)}
        out.append((index, exprs | {n: extra[n] for n in outputs}))
    return out


def gradient_rows(model: OdeModel, table: list[Variable], unknowns: list) -> dict:
    """The rows of d(unknown)/d(state) the FMU's directional derivatives read: the states'
    derivatives (the generated Jacobian over the time unit), the states as outputs (one), and
    the other outputs, each differentiated symbolically here (per region for a piecewise
    model; ``unknowns`` from `unknown_exprs`). Returns the template's context: ``row_vrs``
    and C ``gradient_rows`` per region."""
    vr = {v.name: v.vr for v in table}
    states = list(model.state_names)
    outputs = [n for n in unknowns[0][1] if not n.startswith("der(")]
    names = {sym: f"y[{k}]" for k, sym in enumerate(model.states)}
    names |= {sym: f"c->p[{k}]" for k, sym in enumerate(model.params)}
    names[model.time] = "t"
    names |= dict(zip(_GLUE_SYMBOLS, ("c->v[VR_P_L]", "c->v[VR_T_S]", "c->v[VR_C3]", "scale"),
                      strict=True))  # fmt: skip
    pr = CPrinter(names)
    ns = len(states)
    base = 2 * ns  # rows 0..ns-1: der(state); ns..2ns-1: the states themselves

    def rows_for(exprs: dict) -> list[str]:
        grads = [sp.diff(exprs[n], s) for n in outputs for s in model.states]
        defs, reduced = cse_program([], grads, "g")
        lines = [f"const double {d.name} = {pr.doprint(e)};" for d, e in defs]
        k = 0
        for r in range(len(outputs)):
            for j in range(ns):
                if reduced[k] != 0:
                    lines.append(f"G[{(base + r) * ns + j}] = {pr.doprint(reduced[k])};")
                k += 1
        return lines

    by_region = [(index, rows_for(exprs)) for index, exprs in unknowns]
    row_vrs = [vr[f"der({n})"] for n in states] + [vr[n] for n in states]
    row_vrs += [vr[n] for n in outputs]
    return {"row_vrs": row_vrs, "gradient_rows": by_region}


def dependencies(model: OdeModel, table: list[Variable], unknowns: list) -> dict[int, list[int]]:
    """{vr of a state derivative or Float64 output: vrs of the states (and the time) it
    depends on}: the structural nonzeros of its gradient (any region's, for a piecewise
    model; ``unknowns`` from `unknown_exprs`), what `ModelStructure` declares."""
    vr = {v.name: v.vr for v in table}
    states = list(model.state_names)
    used: dict[str, set[int]] = {}
    for _, exprs in unknowns:
        for name, e in exprs.items():
            deps = used.setdefault(name, set())
            deps |= {vr[n] for n, sym in zip(states, model.states, strict=True) if e.has(sym)}
            if e.has(model.time):
                deps.add(vr["time"])
    out = {vr[n]: sorted(d) for n, d in used.items()}
    out |= {vr[n]: [vr[n]] for n in states}
    return out


def instantiation_token(model: OdeModel, table: list[Variable], fmi: int, unit_hash: str) -> str:
    """The FMU's token (FMI 2: guid): a hash of its variables and of its integrator's source."""
    digest = sha256_text(model.name, fmi, [(v.name, v.vr, v.type, v.start) for v in table],
                         unit_hash)  # fmt: skip
    return "{" + str(uuid.UUID(digest[:32])) + "}"


def _c_bound(b: float | None) -> str:
    return "NAN" if b is None else repr(float(b))


def _fmt(v: float | int | bool) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def glue_source(
    model: OdeModel,
    table: list[Variable],
    fmi: int,
    identifier: str,
    token: str,
    unknowns: list | None = None,
) -> str:
    """The C of the FMI functions (``lieavg_fmu.c``), which includes the integrator's unit
    (``unknowns``: `unknown_exprs`, computed when not given)."""
    vr = {v.name: v.vr for v in table}
    floats = [v for v in table if v.type == "Float64"]
    assert [v.vr for v in floats] == list(range(len(floats)))  # Float64 vrs come first
    quad, _ = with_quadratures(model)
    indicators = event_indicators(model)
    states = list(model.state_names)
    crossings = _crossing_contexts(model)
    sail = "gravity_gradient" in vr
    ctx = {
        "version": __version__,
        "fmi": fmi,
        "identifier": identifier,
        "token": token,
        "model": model.name,
        "amodel": f"{model.name}_q" if quad else model.name,
        "unit": f"lieavg_{model.name}_dop853.c",
        "ns": len(states),
        "nq": len(quad),
        "np": len(model.param_names),
        "nv": len(floats),
        "vr": vr,
        "state_vrs": [vr[s] for s in states],
        "der_vrs": [vr[f"der({s})"] for s in states],
        "starts": [(v.vr, _fmt(v.start)) for v in floats if v.start is not None],
        "settable": [
            int(v.causality == "parameter" or v.name in model.state_names) for v in floats
        ],
        "ranges": [
            (v.vr, v.name, _c_bound(v.range[0]), _c_bound(v.range[1]), int(v.range[2]))
            for v in floats
            if v.range is not None
        ],  # fmt: skip
        "params": [(i, vr[n]) for i, n in enumerate(model.param_names)],
        "indicators": [n for n, _ in indicators],
        "guard": model.guard_table(),
        "crossings": crossings,
        "counter_vrs": [vr[c["counter"]] for c in crossings],
        "piecewise": bool(model.regions),
        "n_switch": len(model.switching),
        "sail": sail,
        **gradient_rows(model, table, unknowns or unknown_exprs(model, table)),
    }
    if sail:
        names = {sym: f"c->v[{vr[fmu]}]" for fmu, sym, _, _ in PHYSICAL}
        ctx |= {
            "gg_start": "1"
            if next(v for v in table if v.name == "gravity_gradient").start
            else "0",
            "constants": constants_c(names),
            "calculated": [n for n, _, _ in CALCULATED],
            "outputs": [n for n, _, _ in OUTPUTS],
            "slow": model.time.name == "tau",
            "ix": states.index("x"),
            "iy": states.index("y"),
            "ivx": states.index("vx"),
            "ivy": states.index("vy"),
            "iphi": states.index("phi") if has_attitude(states) else -1,
            "iPhi": states.index("Phi") if has_attitude(states) else -1,
            "gg_vr": vr["gravity_gradient"],
        }
    else:
        ctx |= {"calculated": [], "outputs": [], "observables": observables_c(model, vr),
                "iphi": -1}  # fmt: skip
    return render("fmu.c.j2", **ctx)


def _unit_definitions(root: ET.Element, units: Units, used: set[str]) -> None:
    if not used:
        return
    defs = ET.SubElement(root, "UnitDefinitions")
    for name in sorted(used):
        dims, factor = units.factors[name]
        u = ET.SubElement(defs, "Unit", name=name)
        attrs = {k: str(v) for k, v in dims.items()}
        if factor != 1.0:
            attrs["factor"] = repr(factor)
        ET.SubElement(u, "BaseUnit", attrs)


def model_description(
    model: OdeModel,
    table: list[Variable],
    fmi: int,
    identifier: str,
    token: str,
    units: Units,
    experiment: dict,
    unknowns: list | None = None,
) -> bytes:
    """modelDescription.xml for FMI ``fmi`` (``unknowns``: `unknown_exprs`, computed when not
    given)."""
    common = {
        "fmiVersion": "3.0" if fmi == 3 else "2.0",
        "modelName": identifier,
        "description": model.description,
        "generationTool": f"lieavg {__version__}",
        "variableNamingConvention": "structured",
    }
    n_ind = len(event_indicators(model))
    if fmi == 3:
        root = ET.Element("fmiModelDescription", {**common, "instantiationToken": token})
        ET.SubElement(
            root,
            "ModelExchange",
            modelIdentifier=identifier,
            needsCompletedIntegratorStep="true",
            providesDirectionalDerivatives="true",
            providesAdjointDerivatives="true",
            canGetAndSetFMUState="true",
            canSerializeFMUState="true",
        )
        ET.SubElement(
            root,
            "CoSimulation",
            modelIdentifier=identifier,
            canHandleVariableCommunicationStepSize="true",
            providesDirectionalDerivatives="true",
            providesAdjointDerivatives="true",
            canGetAndSetFMUState="true",
            canSerializeFMUState="true",
            hasEventMode="false",
            mightReturnEarlyFromDoStep="true",
        )
    else:
        root = ET.Element(
            "fmiModelDescription", {**common, "guid": token, "numberOfEventIndicators": str(n_ind)}
        )
        state = {
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "true",
        }
        for kind, extra in (
            ("ModelExchange", state),
            ("CoSimulation", {"canHandleVariableCommunicationStepSize": "true", **state}),
        ):
            el = ET.SubElement(root, kind, modelIdentifier=identifier, **extra)
            ET.SubElement(ET.SubElement(el, "SourceFiles"), "File", name=GLUE)
    _unit_definitions(root, units, {v.unit for v in table if v.unit})
    ET.SubElement(
        root,
        "DefaultExperiment",
        startTime="0.0",
        stopTime=repr(float(experiment["stop_time"])),
        tolerance=repr(float(experiment["tolerance"])),
    )
    mv = ET.SubElement(root, "ModelVariables")
    index = {}  # FMI 2: 1-based index in ModelVariables
    for v in table:
        attrs = {
            "name": v.name,
            "valueReference": str(v.vr),
            "description": v.description,
            "causality": v.causality,
            "variability": v.variability,
        }
        if v.initial and not (fmi == 2 and v.causality == "independent"):
            attrs["initial"] = v.initial
        typed = {}
        if v.unit and v.type == "Float64":
            typed["unit"] = v.unit
        if v.range is not None:
            for attr, bound in zip(("min", "max"), v.range[:2], strict=True):
                if bound is not None:
                    typed[attr] = repr(float(bound))
        if v.start is not None:
            typed["start"] = _fmt(v.start)
        if v.derivative is not None:
            typed["derivative"] = str(v.derivative if fmi == 3 else index[v.derivative])
        if fmi == 3:
            ET.SubElement(mv, v.type, {**attrs, **typed})
        else:
            sv = ET.SubElement(mv, "ScalarVariable", attrs)
            ET.SubElement(
                sv, {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}[v.type], typed
            )
        index[v.vr] = len(index) + 1
    ms = ET.SubElement(root, "ModelStructure")
    deps = dependencies(model, table, unknowns or unknown_exprs(model, table))
    indicator_names = {n for n, _ in event_indicators(model)}
    outputs = [v for v in table if v.causality == "output"]
    derivs = [v for v in table if v.derivative is not None]
    initial = [
        v
        for v in table
        if v.initial == "calculated" and v.causality != "local" or v.derivative is not None
    ]
    if fmi == 3:
        for tag, vs in (
            ("Output", outputs),
            ("ContinuousStateDerivative", derivs),
            ("InitialUnknown", initial),
            ("EventIndicator", [v for v in table if v.name in indicator_names]),
        ):
            for v in vs:
                attrs = {"valueReference": str(v.vr)}
                if tag in ("Output", "ContinuousStateDerivative") and v.vr in deps:
                    attrs["dependencies"] = " ".join(map(str, deps[v.vr]))
                ET.SubElement(ms, tag, attrs)
    else:
        for tag, vs in (
            ("Outputs", outputs),
            ("Derivatives", derivs),
            ("InitialUnknowns", initial),
        ):
            group = ET.SubElement(ms, tag)
            for v in vs:
                attrs = {"index": str(index[v.vr])}
                known = [index[d] for d in deps.get(v.vr, [])]
                if tag in ("Outputs", "Derivatives") and v.vr in deps:
                    attrs["dependencies"] = " ".join(map(str, known))
                ET.SubElement(group, "Unknown", attrs)
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def build_description(identifier: str) -> bytes:
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    bc = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    fs = ET.SubElement(bc, "SourceFileSet", language="C99")
    ET.SubElement(fs, "SourceFile", name=GLUE)
    ET.indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def fmu_files(model: OdeModel, setup: dict, fmi: int = 3) -> dict[str, bytes]:
    """{path inside the .fmu: bytes} of the source FMU of ``model``."""
    if fmi not in FMI_VERSIONS:
        raise ValueError(f"FMI {fmi}: offered {', '.join(map(str, FMI_VERSIONS))}")
    identifier = f"lieavg_{model.name}"
    table = variables(model, setup)
    unit = integrator_source(model)
    token = instantiation_token(model, table, fmi, unit.input_hash)
    ((unit_name, unit_text),) = unit.sources.items()
    if profile(setup) == SAIL:
        c = setup["constants"]
        units = Units.of(setup["physical"]["L"], c["T_s"], c["time_unit_s"])
    else:  # no adimensional units: the system's own
        units = Units.of(1.0, 1.0, 1.0)
    unknowns = unknown_exprs(model, table)  # both files' derivative structure: built once
    files = {
        "modelDescription.xml": model_description(
            model, table, fmi, identifier, token, units, setup["experiment"], unknowns
        ),
        f"sources/{GLUE}": glue_source(model, table, fmi, identifier, token, unknowns).encode(),
        f"sources/{unit_name}": unit_text.encode(),
    }
    if fmi == 3:
        files["sources/buildDescription.xml"] = build_description(identifier)
    return files
