"""Adimensionalisation (App. A) and the fast-slow form (Prop. 1), from the derived torque.

Symbolic expressions for c1..c4, eps, T and the time unit in the physical symbols, and their
numerical values for a `SailParameters`. k11 comes from the derivation, D from Eq. 2.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import cache

from .derived_cache import disk_cached
from .parameters import SailParameters

# SymPy is imported only where an expression is built: the constants of a sail are evaluated
# from their expression trees, cached on disk as data (`constant_trees`), so `lieavg constants`
# starts without importing SymPy.


def __getattr__(name: str):
    if name == "PHYSICAL_SYMBOLS":
        return physical_symbols()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def physical_symbols() -> tuple:
    """The symbols of `physical_values`, in the same order."""
    from .symbols import J2, R_E, I_zb, L, alpha, d, eta, h, m_b, m_s, mu, p_SR, w

    return (alpha, d, eta, m_b, m_s, w, h, I_zb, p_SR, mu, J2, R_E, L)


@cache
def symbolic_constants() -> dict:
    """Every constant of the adimensional model as an expression in the physical symbols."""
    import sympy as sp

    from .derivation import A_s, inertia_D, torque_coefficients
    from .symbols import J2, R_E, I_zb, L, h, m_b, m_s, mu, p_SR, w

    tc = torque_coefficients()
    D = inertia_D()
    C = I_zb + D
    mass = m_b + m_s
    T = sp.sqrt(L**3 / mu)
    c1 = A_s / mass * p_SR * tc.k11 * L**3 / (2 * C * mu)
    exprs = {
        "k11": tc.k11,
        "k20": tc.k20,
        "k02": tc.k02,
        "C": C,
        "D": D,
        "c1": c1,
        "c2": 3 * D / C,
        "c3": 3 * R_E**2 * J2 / (2 * L**2),
        "c4": A_s / mass * p_SR * L**2 / mu,
        "T_s": T,
    }
    exprs["eps"] = 1 / sp.sqrt(c1)
    exprs["time_unit_s"] = T * exprs["eps"]
    exprs["d_min_m"] = d_min()
    return {k: v.subs(A_s, w * h) for k, v in exprs.items()}


@disk_cached
def d_min():
    """The offset d where k11 changes sign (Eq. 31), solved from the derived k11 (linear in d)."""
    import sympy as sp

    from .derivation import torque_coefficients
    from .symbols import d

    k11 = torque_coefficients().k11
    (root,) = sp.solve(sp.Eq(k11, 0), d)
    return sp.simplify(root)


@disk_cached
def constant_trees():
    """Every constant as an encoded expression tree in x0..x12 (the physical values in
    `physical_values` order): data that `cache_codec.numeric_function` evaluates."""
    import sympy as sp

    from .cache_codec import RawJSON, tree

    xs = sp.symbols(f"x0:{len(physical_symbols())}")
    sub = dict(zip(physical_symbols(), xs, strict=True))
    return RawJSON({name: tree(e.subs(sub)) for name, e in symbolic_constants().items()})


@cache
def _constant_functions() -> dict:
    from .cache_codec import numeric_function

    args = tuple(f"x{i}" for i in range(13))

    def build(trees):
        return {name: numeric_function(t, args) for name, t in trees.items()}

    from .derived_cache import cached_result

    trees = cached_result("scaling.constant_trees", (), constant_trees.uncached, check=build)
    return build(trees)


@dataclass(frozen=True)
class Constants:
    """Numerical constants of one sail; the keys of ``lieavg constants --json``."""

    alpha_deg: float
    d_m: float
    eta: float
    k11: float
    k20: float
    k02: float
    C: float
    D: float
    c1: float
    c2: float
    c3: float
    c4: float
    eps: float
    T_s: float
    time_unit_s: float
    d_min_m: float
    stable: bool
    nsun: float  # Sun's mean motion in slow-time units, n_sun T

    def as_dict(self) -> dict[str, float | bool]:
        return asdict(self)


def physical_values(p: SailParameters) -> tuple[float, ...]:
    return (p.alpha, p.d, p.eta, p.m_b, p.m_s, p.w, p.h, p.I_zeta_b, p.p_SR, p.mu, p.J2, p.R, p.L)


def constants(p: SailParameters) -> Constants:
    """Evaluate the derived constants. An unstable sail (k11 <= 0) has no real eps: nan."""
    args = physical_values(p)
    vals: dict[str, float] = {}
    for name, fn in _constant_functions().items():
        try:
            vals[name] = float(fn(*args))
        except (ValueError, ZeroDivisionError, OverflowError):  # sqrt of a negative c1, or
            # values too large for double (a Case refuses those by name)
            vals[name] = math.nan
    fields_ = {k: vals[k] for k in ("k11", "k20", "k02", "C", "D", "c1", "c2", "c3", "c4")}
    return Constants(
        alpha_deg=p.alpha_deg,
        d_m=p.d,
        eta=p.eta,
        **fields_,
        eps=vals["eps"],
        T_s=vals["T_s"],
        time_unit_s=vals["time_unit_s"],
        d_min_m=vals["d_min_m"],
        stable=bool(vals["k11"] > 0),
        nsun=p.n_sun * vals["T_s"],
    )
