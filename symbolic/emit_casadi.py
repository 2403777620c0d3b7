"""SymPy to CasADi: a tree-walking translator and the casadi.Function objects of each model.

The translator maps each SymPy node class to a CasADi SX operation (no string evaluation);
an unsupported node raises ValueError naming it. The functions built per model, all with
inputs (t, x, p):

    <model>_rhs  -> dxdt                      (piecewise: also region, switching)
    <model>_jac  -> d dxdt / d x              (CasADi's own differentiation of the same graph)
    <model>_obs  -> a, e, gamma, Phibar, J    (osculating Kepler elements with mu = 1 in slow
                                               units; gamma = omega + Omega; averaged models
                                               also give the averaged attitude frequency)

The translation uses the model's expressions as they are (with atan2), so comparing these
functions with the emitted C also checks the C rewrites.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import casadi as ca
import sympy as sp

from . import orbit_forcing
from .derived_cache import derived
from .model import OdeModel

_UNARY: dict[type, Callable] = {
    sp.sin: ca.sin,
    sp.cos: ca.cos,
    sp.tan: ca.tan,
    sp.asin: ca.asin,
    sp.acos: ca.acos,
    sp.atan: ca.atan,
    sp.sinh: ca.sinh,
    sp.cosh: ca.cosh,
    sp.tanh: ca.tanh,
    sp.exp: ca.exp,
    sp.log: ca.log,
    sp.Abs: ca.fabs,
    sp.sign: ca.sign,
    sp.floor: ca.floor,
    sp.ceiling: ca.ceil,
}


class CasadiTranslator:
    """Translate SymPy expressions into CasADi SX given a symbol -> SX mapping."""

    def __init__(self, mapping: Mapping[sp.Symbol, ca.SX]):
        self.mapping = dict(mapping)
        self._memo: dict[sp.Basic, ca.SX] = {}

    def __call__(self, expr: sp.Basic) -> ca.SX:
        expr = sp.sympify(expr)
        if expr in self._memo:
            return self._memo[expr]
        out = self._translate(expr)
        self._memo[expr] = out
        return out

    def _translate(self, e: sp.Basic) -> ca.SX:
        if e.is_Symbol:
            if e not in self.mapping:
                raise ValueError(f"symbol {e} has no CasADi counterpart")
            return self.mapping[e]
        if e is sp.true:
            return ca.SX(1)
        if e is sp.false:
            return ca.SX(0)
        if e.is_Number or e.is_NumberSymbol:
            return ca.SX(float(e))
        if isinstance(e, sp.Add):
            terms = [self(a) for a in e.args]
            out = terms[0]
            for t in terms[1:]:
                out = out + t
            return out
        if isinstance(e, sp.Mul):
            factors = [self(a) for a in e.args]
            out = factors[0]
            for f in factors[1:]:
                out = out * f
            return out
        if isinstance(e, sp.Pow):
            b, n = e.args
            if n == sp.S.Half:
                return ca.sqrt(self(b))
            if n.is_Integer:
                return ca.constpow(self(b), int(n))
            return ca.power(self(b), self(n))
        if isinstance(e, sp.atan2):
            return ca.atan2(self(e.args[0]), self(e.args[1]))
        if isinstance(e, sp.Min | sp.Max):
            fn = ca.fmin if isinstance(e, sp.Min) else ca.fmax
            vals = [self(a) for a in e.args]
            out = vals[0]
            for v in vals[1:]:
                out = fn(out, v)
            return out
        for cls, fn in _UNARY.items():
            if isinstance(e, cls):
                return fn(self(e.args[0]))
        if isinstance(e, sp.Piecewise):
            out = None
            for val, cond in reversed(e.args):
                v = self(val)
                out = v if out is None and cond is sp.true else ca.if_else(self(cond), v, out)
            if out is None:  # pragma: no cover - Piecewise has at least one branch
                raise ValueError(f"empty Piecewise {e}")
            return out
        rel = {
            sp.StrictGreaterThan: lambda a, b: a > b,
            sp.StrictLessThan: lambda a, b: a < b,
            sp.GreaterThan: lambda a, b: a >= b,
            sp.LessThan: lambda a, b: a <= b,
            sp.Equality: lambda a, b: a == b,
            sp.Unequality: lambda a, b: a != b,
        }
        for cls, fn in rel.items():
            if isinstance(e, cls):
                return fn(self(e.args[0]), self(e.args[1]))
        if isinstance(e, sp.And | sp.Or):
            fn = ca.logic_and if isinstance(e, sp.And) else ca.logic_or
            vals = [self(a) for a in e.args]
            out = vals[0]
            for v in vals[1:]:
                out = fn(out, v)
            return out
        if isinstance(e, sp.Not):
            return ca.logic_not(self(e.args[0]))
        raise ValueError(f"no CasADi translation for {type(e).__name__}: {e}")


def kepler_elements(x: sp.Expr, y: sp.Expr, vx: sp.Expr, vy: sp.Expr) -> dict[str, sp.Expr]:
    """Osculating a, e, gamma = omega + Omega of a planar orbit with mu = 1 (the observables)."""
    el = orbit_forcing.kepler_elements(x, y, vx, vy)
    return {"a": el["a"], "e": el["e"], "gamma": el["varpi"]}


def _symbols(model: OdeModel) -> tuple[ca.SX, ca.SX, ca.SX, dict[sp.Symbol, ca.SX]]:
    t = ca.SX.sym("t")
    xs = ca.SX.sym("x", len(model.states))
    ps = ca.SX.sym("p", len(model.params))
    mapping = {model.time: t}
    mapping.update({s: xs[i] for i, s in enumerate(model.states)})
    mapping.update({s: ps[i] for i, s in enumerate(model.params)})
    return t, xs, ps, mapping


def observable_exprs(model: OdeModel) -> dict[str, sp.Expr]:
    """Kepler elements plus the model's own observables, and J where the model declares its
    order (`OdeModel.mean_action_order`)."""
    # the orbit's elements where the model declares an orbit among its states
    by_name = dict(zip(model.state_names, model.states, strict=True))
    orbit = [by_name[n] for n in model.orbit_states]
    obs = dict(kepler_elements(*orbit)) if orbit else {}
    obs.update(model.observables)
    if model.mean_action_order and "J" not in obs:
        # the sail's series maps, derived in a later stage: named, not imported (`derived`)
        obs["J"] = derived("averaged.mean_action_expr", (model.mean_action_order, True))
    return obs


def casadi_functions(model: OdeModel) -> dict[str, ca.Function]:
    """{'<model>_rhs', '<model>_jac', '<model>_obs'}: casadi.Function(t, x, p) of the model."""
    t, xs, ps, mapping = _symbols(model)
    tr = CasadiTranslator(mapping)
    for sym, e in model.definitions:  # each named intermediate once in the graph
        tr.mapping[sym] = tr(e)
    dxdt = ca.vertcat(*[tr(e) for e in model.rhs])
    names_in = ["t", "x", "p"]
    outs = [dxdt]
    names_out = ["dxdt"]
    if model.regions:
        sw = ca.vertcat(*[tr(s) for s in model.switching])
        region = ca.SX(-1)
        for r in reversed(model.regions):
            cond = ca.SX(1)
            for k, lit in enumerate(r.lit):
                cond = ca.logic_and(cond, sw[k] > 0 if lit else ca.logic_not(sw[k] > 0))
            region = ca.if_else(cond, ca.SX(r.index), region)
        outs += [region, sw]
        names_out += ["region", "switching"]
    fns = {
        f"{model.name}_rhs": ca.Function(
            f"{model.name}_rhs", [t, xs, ps], outs, names_in, names_out
        ),
        f"{model.name}_jac": ca.Function(
            f"{model.name}_jac", [t, xs, ps], [ca.jacobian(dxdt, xs)], names_in, ["jac"]
        ),
    }
    obs = observable_exprs(model)
    fns[f"{model.name}_obs"] = ca.Function(
        f"{model.name}_obs",
        [t, xs, ps],
        [tr(obs[k]) for k in obs],
        names_in,
        list(obs),
    )
    return fns


def save_functions(functions: Mapping[str, ca.Function], out_dir: Path) -> dict[str, Path]:
    """Function.save each into out_dir/<name>.casadi, atomically (`files.atomic_target`)."""
    from .files import atomic_target

    out_dir = Path(out_dir)
    paths = {}
    for name in sorted(functions):
        target = out_dir / f"{name}.casadi"
        with atomic_target(target) as tmp:
            functions[name].save(tmp)
        paths[name] = target
    return paths


def serialized(functions: Mapping[str, ca.Function]) -> dict[str, bytes]:
    """{<name>.casadi: bytes} exactly as Function.save writes them."""
    import tempfile

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in save_functions(functions, Path(tmp)).items():
            out[f"{name}.casadi"] = path.read_bytes()
    return out


def evaluate(fn: ca.Function, *args: Sequence[float]) -> list:
    """Numerical outputs of a casadi.Function as numpy arrays."""
    import numpy as np

    res = fn(*args)
    if not isinstance(res, tuple | list):
        res = [res]
    return [np.array(r.full()).ravel() for r in res]
