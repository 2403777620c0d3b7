"""Model objects: the adimensional fast-slow equations assembled from the derivation.

Every stage downstream (series, emitters, runtime) consumes these objects; none retypes an
equation. Time is the fast time t (one unit = T eps seconds). States and parameters are named
and ordered explicitly:

    full models:  states (phi, Phi, x, y, vx, vy, lam)
    full_g:       params (alpha, eta, eps, c2, c3, c4, nsun)
    full_piecewise adds the single-panel torque ratios (k20_k11, k02_k11).

Attitude (Eq. 10 in fast time, ERRATA 4-5):
    phi' = Phi,  Phi' = M1(phi) + eps^2 c2 / r^3 sin(2 atan2(y, x) - 2 (phi + lam))
Orbit: x' = eps vx, vx' = eps (-x/r^3 - c3 x/r^5 + c4 a_x), likewise y; lam' = eps nsun,
with the SRP factor a = a_u u + a_perp u_perp, u = (cos lam, sin lam), u_perp = (-sin lam, cos lam).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import sympy as sp

from .cache_codec import cacheable
from .derivation import srp_factor, torque_coefficients
from .derived_cache import disk_cached
from .hashing import sha256_text
from .symbols import (
    FULL_G_PARAMS,
    FULL_STATES,
    PIECEWISE_PARAMS,
    Phi,
    alpha,
    c2,
    c2t,
    c3,
    c4,
    delta,
    eps,
    lam,
    nsun,
    phi,
    s2t,
    slow_rate,
    t,
    theta,
    vx,
    vy,
    x,
    y,
)

# Which panels are lit in each region of the piecewise model, by region index.
REGION_PANELS: dict[str, tuple[int, ...]] = {
    "both": (1, -1),
    "plus_only": (1,),
    "minus_only": (-1,),
    "none": (),
}
REGION_INDEX = {name: i for i, name in enumerate(REGION_PANELS)}


@cacheable
@dataclass(frozen=True)
class Region:
    """One smooth piece of the piecewise model.

    ``lit`` gives, for each switching function s_k (see OdeModel.switching), whether the region
    has s_k > 0 (True) or s_k <= 0 (False).
    """

    name: str
    index: int
    lit: tuple[bool, ...]
    rhs: tuple[sp.Expr, ...]
    M1: sp.Expr
    srp: tuple[sp.Expr, sp.Expr]  # (a_u, a_perp)
    quadratures: tuple[sp.Expr, ...] = ()  # this region's integrands of OdeModel.quadratures


@cacheable
@dataclass(frozen=True)
class Crossing:
    """An event the integrators record: state ``state`` crosses zero (``direction`` 0 either
    way, 1 upward, -1 downward) where state ``where`` has the sign ``where_sign`` (0: anywhere).
    Each integrator records the time, the state and the quadrature integrands there."""

    name: str
    state: str
    direction: int = 0
    where: str = ""
    where_sign: int = 0


@cacheable
@dataclass(frozen=True)
class Bound:
    """A terminal event: the model holds while |state| < limit (a parameter); the integrators
    stop where |state| reaches it (stop reason "guard")."""

    state: str
    limit: str


# Sigma = {x = 0, y < 0}, the paper's Poincare section: every model's first crossing, whose
# records are `Trajectory.records`
SIGMA = Crossing("sigma", "x", 0, "y", -1)

# the full models' J observable: the region-G mean action to this order in the action, with the
# gravity-gradient terms taken from the state
MEAN_ACTION_ORDER = 4


ORBIT_STATES = ("x", "y", "vx", "vy")  # the sail's orbit in its models' states


@cacheable
@dataclass(frozen=True)
class OdeModel:
    """x' = rhs(t, x, p) with named, ordered states and parameters."""

    name: str
    description: str
    time: sp.Symbol
    states: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    rhs: tuple[sp.Expr, ...]
    regions: tuple[Region, ...] = ()
    switching: tuple[sp.Expr, ...] = ()  # n+.u and n-.u: a panel is lit where positive
    guard: Bound | None = None  # where the model ends its validity (region G: |phi| < alpha)
    observables: dict[str, sp.Expr] = field(default_factory=dict)
    # time integrals the integrators carry along (not error-controlled), for averages over a
    # run: {name: integrand}; a piecewise model's regions give their own integrands
    quadratures: dict[str, sp.Expr] = field(default_factory=dict)
    # the events every integrator renders from this declaration: the recorded crossings
    # (Sigma first), the terminal guard, the counted upward zero crossings of `period` (the
    # attitude period: first and last time and the quadratures there) and the switching
    # functions of the regions
    crossings: tuple[Crossing, ...] = (SIGMA,)
    period: str = ""
    # order N of the Lie series behind the J observable (the mean action of the attitude, from
    # the state); 0: the model has none
    mean_action_order: int = 0
    # named intermediate quantities, in order: (symbol, its expression in the states, the
    # parameters and the earlier definitions). rhs, observables and quadratures may use the
    # symbols; emit_c and emit_casadi evaluate each once, the other consumers read the closed
    # forms (`closed`)
    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()
    # what a reader of the generated header needs beyond the description (its time unit, where
    # parameter-only values live); the emitters print it, and it is not part of the input hash
    header_note: str = ""
    # the states (x, y, vx, vy) of an orbit about a unit mass whose osculating Kepler elements
    # the CasADi observables add; () for a model without one
    orbit_states: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = set(self.orbit_states) - set(self.state_names)
        if unknown or len(self.orbit_states) not in (0, 4):
            raise ValueError(f"{self.name}: orbit_states names four states (x, y, vx, vy), not "
                             f"{self.orbit_states}")  # fmt: skip
        defined = [s for s, _ in self.definitions]
        known = set(self.states) | set(self.params) | {self.time}
        if len(set(defined)) != len(defined) or known & set(defined):
            raise ValueError(f"{self.name}: definitions need new, distinct symbols")
        for s, e in self.definitions:
            if not isinstance(s, sp.Symbol) or sp.sympify(e).free_symbols - known:
                raise ValueError(f"{self.name}: definition of {s} uses a symbol that is not a "
                                 "state, a parameter or an earlier definition")  # fmt: skip
            known.add(s)

    def closed(self, expr: sp.Expr) -> sp.Expr:
        """``expr`` in the states and parameters alone: the definitions' symbols replaced by
        their expressions, each closed in the earlier ones (the only ones it uses)."""
        expr = sp.sympify(expr)
        if not self.definitions:
            return expr
        # each definition closed once, in order: one pass over expr, and the closed forms share
        # the earlier ones (a chain of products stays linear, where one xreplace per symbol
        # walks a tree that doubles with each link)
        done: dict[sp.Symbol, sp.Expr] = {}
        for s, e in self.definitions:
            done[s] = sp.sympify(e).xreplace(done)
        return expr.xreplace(done)

    @property
    def state_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.states)

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.params)

    def crossing_table(self) -> list[dict]:
        """The recorded crossings as every integrator reads them: ``i`` the state's index,
        ``kind`` the sign change (0 any, 1 from > 0 to <= 0, 2 from < 0 to >= 0), ``where`` the
        condition's state index (-1: none) and ``sign`` its sign. Checks the declaration."""
        names, rows = self.state_names, []
        if len({c.name for c in self.crossings}) != len(self.crossings):
            raise ValueError(f"{self.name}: crossings need distinct names")
        for c in self.crossings:
            if not c.name.isidentifier() or c.state not in names or c.direction not in (-1, 0, 1):
                raise ValueError(f"{self.name}: bad crossing {c}")
            if (
                (c.where_sign == 0) != (c.where == "")
                or c.where_sign not in (-1, 0, 1)
                or (c.where and c.where not in names)
            ):
                raise ValueError(f"{self.name}: bad condition of crossing {c}")
            rows.append({
                "name": c.name, "i": names.index(c.state), "kind": (0, 2, 1)[c.direction],
                "where": names.index(c.where) if c.where else -1, "sign": c.where_sign,
            })  # fmt: skip
        return rows

    def fingerprint(self) -> str:
        """sha256 of everything the model declares (equations, events, quadratures, names):
        the caches of code generated from it key on this, so a change in any field is a miss."""
        return sha256_text(self)

    def guard_table(self) -> dict | None:
        """The guard as the integrators read it: ``i`` the state's index, ``limit`` the
        parameter's; None without one."""
        g = self.guard
        if g is None:
            return None
        if g.state not in self.state_names or g.limit not in self.param_names:
            raise ValueError(f"{self.name}: bad guard {g}")
        return {"i": self.state_names.index(g.state), "limit": self.param_names.index(g.limit),
                "state": g.state, "limit_name": g.limit}  # fmt: skip

    def period_index(self) -> int:
        """The index of the state whose upward zero crossings are counted, or -1."""
        if self.period and self.period not in self.state_names:
            raise ValueError(f"{self.name}: bad period state {self.period!r}")
        return self.state_names.index(self.period) if self.period else -1

    def region(self, name: str) -> Region:
        for r in self.regions:
            if r.name == name:
                return r
        raise KeyError(name)


def radius() -> sp.Expr:
    return sp.sqrt(x**2 + y**2)


def slow_substitution() -> dict[sp.Symbol, sp.Expr]:
    """delta and theta of the frozen attitude problem as functions of the state."""
    return {delta: eps**2 * c2 / radius() ** 3, theta: sp.atan2(y, x) - lam}


def orbit_drift() -> tuple[sp.Expr, ...]:
    """d/dtau of (x, y, vx, vy, lam) under gravity and J2 alone: the slow flow that moves delta
    and theta (the SRP acceleration, c4 ~ 4e-6 of it, is left out)."""
    r = radius()
    return (vx, vy, -x / r**3 - c3 * x / r**5, -y / r**3 - c3 * y / r**5, nsun)


def slow_rate_substitution(eps_order: int) -> dict[sp.Symbol, sp.Expr]:
    """The slow rates d^k delta/ds^k, d^k theta/ds^k (k <= eps_order, s = sqrt(2) t the
    series' time) as functions of the orbit state, along `orbit_drift`: d/ds = eps/sqrt(2)
    d/dtau."""
    states = (x, y, vx, vy, lam)
    drift = orbit_drift()
    out: dict[sp.Symbol, sp.Expr] = {}
    for name, f in slow_substitution().items():
        for k in range(1, eps_order + 1):
            f = sum((sp.diff(f, q) * v for q, v in zip(states, drift, strict=True)), sp.S.Zero)
            # factored: the raw chain rule is several times longer (x ay - y ax = 0 uncancelled)
            out[slow_rate(name.name, k)] = sp.factor(sp.cancel((eps / sp.sqrt(2)) ** k * f))
    return out


def slow_definitions(eps_order: int) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    """The slow quantities of the averaged gg models as named intermediates: delta, c2t =
    cos 2 theta, s2t = sin 2 theta and the slow rates to ``eps_order``, each in the state."""
    sub = slow_substitution()
    trig = ((c2t, sp.cos(2 * sub[theta])), (s2t, sp.sin(2 * sub[theta])))
    return ((delta, sub[delta]), *trig, *slow_rate_substitution(eps_order).items())


@disk_cached
def slow_rate_trees(eps_order: int):
    """The slow rates of `slow_rate_substitution` as encoded trees (series_numeric.slow_rates),
    ordered delta_s1..delta_sK, theta_s1..theta_sK."""
    from .cache_codec import RawJSON, tree

    sub = slow_rate_substitution(eps_order)
    names = [slow_rate("delta", k) for k in range(1, eps_order + 1)]
    names += [slow_rate("theta", k) for k in range(1, eps_order + 1)]
    return RawJSON([tree(sub[n]) for n in names])


def srp_acceleration_xy(a_u: sp.Expr, a_perp: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """Inertial components of a = a_u u + a_perp u_perp."""
    return (
        a_u * sp.cos(lam) - a_perp * sp.sin(lam),
        a_u * sp.sin(lam) + a_perp * sp.cos(lam),
    )


@disk_cached
def srp_factors_g() -> tuple[sp.Expr, sp.Expr]:
    """(a_u, a_perp) with both panels lit, derived from Eq. 3 (ERRATA item 1)."""
    return srp_factor(REGION_PANELS["both"])


def gravity_gradient_torque() -> sp.Expr:
    """Adimensional gravity-gradient term of Phi' (Eq. 4 scaled, ERRATA item 5)."""
    return eps**2 * c2 / radius() ** 3 * sp.sin(2 * sp.atan2(y, x) - 2 * (phi + lam))


def _rhs(M1: sp.Expr, a_u: sp.Expr, a_perp: sp.Expr) -> tuple[sp.Expr, ...]:
    r = radius()
    ax, ay = srp_acceleration_xy(a_u, a_perp)
    return (
        Phi,
        M1 + gravity_gradient_torque(),
        eps * vx,
        eps * vy,
        eps * (-x / r**3 - c3 * x / r**5 + c4 * ax),
        eps * (-y / r**3 - c3 * y / r**5 + c4 * ay),
        eps * nsun,
    )


def observables() -> dict[str, sp.Expr]:
    """Observables shared by the full models (Poincare action of Eq. 26, beta = sqrt 2)."""
    return {"Phibar": (2 * phi**2 + Phi**2) / (2 * sp.sqrt(2))}


def full_quadratures(a_u: sp.Expr, a_perp: sp.Expr) -> dict[str, sp.Expr]:
    """What the full models integrate along a run: the Poincare action Phibar and the SRP
    factors a_u, a_perp (so A_eff* = -<a_u>, A_perp* = <a_perp>)."""
    return {"Phibar": observables()["Phibar"], "a_u": a_u, "a_perp": a_perp}


def switching_functions() -> tuple[sp.Expr, sp.Expr]:
    """n+.u = sin(alpha - phi) and n-.u = sin(alpha + phi), from the derivation."""
    from .derivation import panel

    return panel(1).cos_incidence, panel(-1).cos_incidence


@disk_cached
def full_g() -> OdeModel:
    """Region G (|phi| < alpha, both panels lit): Eq. 35 with the corrected SRP factor."""
    tc = torque_coefficients()
    a_u, a_perp = srp_factors_g()
    rhs = _rhs(tc.M1_both, a_u, a_perp)
    return OdeModel(
        name="full_g",
        description="full coupled attitude-orbit model in region G (both panels lit), fast time",
        time=t,
        states=FULL_STATES,
        params=FULL_G_PARAMS,
        rhs=rhs,
        guard=Bound("phi", "alpha"),
        period="Phi",
        observables=observables(),
        mean_action_order=MEAN_ACTION_ORDER,
        quadratures=full_quadratures(a_u, a_perp),
        orbit_states=ORBIT_STATES,
    )


@disk_cached
def full_piecewise() -> OdeModel:
    """Eq. 10 over all attitudes: regions by which panels face the Sun."""
    tc = torque_coefficients()
    M1 = {
        "both": tc.M1_both,
        "plus_only": tc.M1_plus_only,
        "minus_only": tc.M1_minus_only,
        "none": sp.S.Zero,
    }
    regions = []
    for name, lit in REGION_PANELS.items():
        a_u, a_perp = srp_factor(lit)
        regions.append(
            Region(
                name=name,
                index=REGION_INDEX[name],
                lit=(1 in lit, -1 in lit),
                rhs=_rhs(M1[name], a_u, a_perp),
                M1=M1[name],
                srp=(a_u, a_perp),
                quadratures=tuple(full_quadratures(a_u, a_perp).values()),
            )
        )
    s_plus, s_minus = switching_functions()
    conds = {
        "both": sp.And(s_plus > 0, s_minus > 0),
        "plus_only": sp.And(s_plus > 0, s_minus <= 0),
        "minus_only": sp.And(s_plus <= 0, s_minus > 0),
        "none": True,
    }
    rhs = tuple(sp.Piecewise(*[(r.rhs[i], conds[r.name]) for r in regions]) for i in range(7))
    return OdeModel(
        name="full_piecewise",
        description="full coupled model over all attitudes (Eq. 10), regions by lit panels",
        time=t,
        states=FULL_STATES,
        params=PIECEWISE_PARAMS,
        rhs=rhs,
        regions=tuple(regions),
        switching=(s_plus, s_minus),
        observables=observables(),
        mean_action_order=MEAN_ACTION_ORDER,
        quadratures=full_quadratures(*srp_factors_g()),  # the regions' own below
        orbit_states=ORBIT_STATES,
    )


# ---------------------------------------------------------------------------------------------
# The fast-subsystem Hamiltonian K_eps (Eq. 24 corrected, ERRATA item 4)


def gravity_gradient_potential() -> sp.Expr:
    """-(delta/2) cos(2 theta - 2 phi): its -d/dphi is the gravity-gradient torque."""
    return -delta / 2 * sp.cos(2 * theta - 2 * phi)


@cache
def attitude_potential_g() -> sp.Expr:
    """V(phi) with -dV/dphi = M1 in G, normalised so that V(0) = -1/2 (the pendulum)."""
    V = -sp.integrate(torque_coefficients().M1_both, phi)
    return sp.simplify(V - V.subs(phi, 0) - sp.Rational(1, 2))


@disk_cached
def fast_hamiltonian_g() -> sp.Expr:
    """K_eps in region G as a function of (phi, Phi; delta, theta)."""
    return Phi**2 / 2 + attitude_potential_g() + gravity_gradient_potential()


@cache
def attitude_potential_piecewise() -> sp.Expr:
    """C^1 primitive of -M1 over phi in [-pi, pi] (Eq. 23 generalised), V(0) = -1/2."""
    tc = torque_coefficients()
    s = sp.Symbol("s", real=True)
    V_g = attitude_potential_g()
    at_a = V_g.subs(phi, alpha)
    V_minus = at_a - sp.integrate(tc.M1_minus_only.subs(phi, s), (s, alpha, phi))
    V_flat = V_minus.subs(phi, sp.pi - alpha)
    # Symmetric: V(-phi) = V(phi), since M1 is odd.
    return sp.Piecewise(
        (V_g, sp.Abs(phi) <= alpha),
        (V_minus.subs(phi, sp.Abs(phi)), sp.Abs(phi) <= sp.pi - alpha),
        (V_flat, True),
    )


@cache
def fast_hamiltonian_piecewise() -> sp.Expr:
    """K_eps over all attitudes, phi taken in [-pi, pi]."""
    return Phi**2 / 2 + attitude_potential_piecewise() + gravity_gradient_potential()


def fast_subsystem_rhs(hamiltonian: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """(dK/dPhi, -dK/dphi) with delta, theta replaced by their state expressions."""
    sub = slow_substitution()
    return (
        sp.diff(hamiltonian, Phi).subs(sub),
        (-sp.diff(hamiltonian, phi)).subs(sub),
    )


MODELS = {"full_g": full_g, "full_piecewise": full_piecewise}
