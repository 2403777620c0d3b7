"""A user's own fast-slow system: one fast degree of freedom averaged out of slow dynamics.

`System` takes a fast Hamiltonian H(q, p; slow states, parameters), the slow states' rates and
the parameters, all as SymPy expressions, and normalizes H about its elliptic equilibrium with
the Lie series of :mod:`lieavg.symbolic.lie`, to any order, with exact coefficients.

Conventions (the user's own variables and time throughout):

- J = (1/2 pi) times the closed integral of p dq over the fast motion (the action), psi its
  conjugate angle (dpsi/dt = omega(J) > 0), time the user's time t;
- the slow states are frozen while the fast motion is normalized (first-order averaging in
  the slow rates): dz/dt is the fast average of the slow rates, and dJ/dt the fast average of
  (dJ/dz at fixed q, p) dz/dt, zero where the slow states that H depends on move on their
  own (J is then an adiabatic invariant);
- floats in the expressions are read as the exact decimals they print as (0.3 is 3/10).

Route to the series engine. About the equilibrium (q0, p0), the quadratic part of H is
(a x^2 + 2 b x y + c y^2) / 2 with omega0^2 = a c - b^2 > 0, c > 0. The linear symplectic map
x = lam Q, y = P / lam - beta lam Q (lam = sqrt(c / omega0), beta = b / c) makes it
omega0 (Q^2 + P^2) / 2. The engine's series are in z = P + i Q = sqrt(I) e^(i psi) with the
Hamiltonian H_e = 2 (H - H(q0, p0)) / omega0 = I + ...: (psi, I) is canonical for H_e in the
time omega0 t, and J = I / 2. Every series coefficient stays rational: the Taylor coefficients
of H_e that are not rational numbers (parameters, slow states, roots of them) are written as
monomials in a few ring variables, each a power of one base (`_Bases`), so
the normal form is exact and its coefficients come back as SymPy expressions.

Slowly moving slow states (``averaged(order, eps_order=K)``, with the small parameter named
``small``): where the slow states the fast motion depends on move on their own, their time
derivatives d^k z/dtau^k (tau = omega0 t, k <= K) become ring variables of eps order k and
grade weight k. The time-dependent linear map adds 2 R / omega0 to H_e (R the remainder of
the moving map, linear and quadratic in Q, P), d/dtau acts on each ring variable by the chain
rule (the ring closed under it, `_Core._closed_bases`; where that does not close, the
functions of the slow states in the ring become slow quantities with opaque derivatives), and
the normalization runs in the extended phase space (`adiabatic.normalize_slow`). In the
averaged model the derivatives are those along the slow rates.

Everything stays exact when H_e's coefficients need at most `MAX_SYMBOLIC_ATOMS` ring
variables, one of them at most a number (2^(1/4) for the sail). Otherwise the numbers
(cos(2/5), sqrt 13) become rationals of `RATIONAL_DIGITS` significant digits, the parameters
staying symbolic; and if that is still too many, the parameters get their values (the defaults,
or those given to `averaged`) first, and the averaged object says so
(``symbolic_parameters``).
"""

from __future__ import annotations

import cmath
import math
import re
from collections.abc import Mapping, Sequence
from fractions import Fraction
from functools import cached_property

import numpy as np
import sympy as sp

from .model import Bound, Crossing, OdeModel
from .series import PoissonSeries
from .series_convert import (
    _taylor_lc,
)
from .system_core import (  # noqa: F401  (the names System users import from here)
    _P,
    _Q,
    AVERAGE_NODES,
    MAX_AVERAGING_ORDER,
    MAX_SYMBOLIC_ATOMS,
    PSI,
    RATIONAL_DIGITS,
    RESERVED_NAMES,
    TIME,
    J,
    SystemDefinitionError,
    _Bases,
    _casadi,
    _Core,
    _doubles,
    _exact,
    _expandable,
    _MeanPoint,
    _rational,
)

# names the generated C gives its own variables: a state or parameter must not take them
_C_WORDS = set(
    [
        "auto",
        "break",
        "case",
        "char",
        "const",
        "continue",
        "default",
        "do",
        "double",
        "else",
        "enum",
        "extern",
        "float",
        "for",
        "goto",
        "if",
        "inline",
        "int",
        "long",
        "register",
        "restrict",
        "return",
        "short",
        "signed",
        "sizeof",
        "static",
        "struct",
        "switch",
        "typedef",
        "union",
        "unsigned",
        "void",
        "volatile",
        "while",
        "sin",
        "cos",
        "tan",
        "exp",
        "log",
        "sqrt",
        "pow",
        "fabs",
        "atan2",
        "floor",
        "ceil",
        "fmin",
        "fmax",
        "NAN",
        "INFINITY",
    ]
)
_C_NAMES = {
    "parameters": (_C_WORDS | {"p", "k"}, re.compile(r"^u\d+$")),
    "state": (
        _C_WORDS | {"t", "xs", "k", "dxdt", "jac_out"},
        re.compile(r"^(t\d+|k\d+|inv\d+|i?r\d*|A\d*|[sc]_.*)$"),
    ),
}


def _name(s: object, what: str) -> str:
    if not isinstance(s, sp.Symbol):
        raise SystemDefinitionError(f"{what} must be SymPy Symbols, not {s!r}")
    if not s.name.isidentifier():
        raise SystemDefinitionError(f"{what}: {s.name!r} is not an identifier (it names C code)")
    words, pattern = _C_NAMES["parameters" if what == "parameters" else "state"]
    if s.name in words or pattern.match(s.name):
        raise SystemDefinitionError(
            f"{what}: the name {s.name!r} is taken by the generated C code; rename the symbol"
        )
    return s.name


class System:
    """A fast degree of freedom (q, p) with Hamiltonian H, and slow states z with dz/dt.

    Keywords:
        fast: (q, p), the SymPy symbols of the fast degree of freedom.
        hamiltonian: H(q, p; slow states, parameters), analytic at an elliptic equilibrium
            (any H, not only p^2/2 + V(q)).
        equilibrium: {q: q0, p: p0} (expressions in the slow states and parameters); omitted:
            the origin, which must then be an equilibrium.
        slow, slow_rhs: the slow states and their rates dz/dt in z, q, p and the parameters.
        parameters: {symbol: default value}.
        crossings, guard, period: the events the integrators record, as `model.OdeModel`
            declares them (`model.Crossing`, `model.Bound`; names of the full model's states).
        name: an identifier for the generated code (default "system").
        small: the small parameter (one of ``parameters``) at whose zero every slow rate
            vanishes; `averaged` expands in it with ``eps_order`` > 0.
        drift: the slow rates without their fast part (free of q, p), which an eps order
            > 0 follows (default: ``slow_rhs``, which must then be free of q, p).
        perturbation: a parameter or slow state whose terms perturb the fast motion (or
            {symbol: grade weight}, weight > 1/2, default 1): the equilibrium and its
            quadratic part are those at 0, and its terms of degree 1 and 2 in the fast
            variables (a shifted equilibrium, a changed frequency) are normalized with the
            rest, each power counting its weight in the grade.

        units: {symbol or name: unit string} of the states, the parameters, the time "t" and
            the action "J" (default: none stated), carried into the result tables (CF/UDUNITS
            strings such as "m s-1"); psi is in rad.
        forcing: (M, Omega), a periodic forcing: H depends on the angle M (a new symbol) only
            through cos and sin of integer multiples of it, M advances at the rate Omega (an
            expression in the parameters, > 0), and M's terms carry the perturbation. The full
            model's states gain M; `averaged` takes a resonance module (`forced`).

    J, psi and time are the user's: see the module's docstring.
    """

    def __init__(
        self,
        *,
        fast: Sequence[sp.Symbol],
        hamiltonian: object,
        equilibrium: Mapping[sp.Symbol, object] | None = None,
        slow: Sequence[sp.Symbol] = (),
        slow_rhs: Sequence[object] = (),
        parameters: Mapping[sp.Symbol, float] | None = None,
        crossings: Sequence[Crossing] = (),
        guard: Bound | None = None,
        period: str = "",
        name: str = "system",
        small: sp.Symbol | None = None,
        perturbation: Mapping[sp.Symbol, object] | sp.Symbol | None = None,
        drift: Sequence[object] | None = None,
        units: Mapping[sp.Symbol | str, str] | None = None,
        forcing: tuple[sp.Symbol, object] | None = None,
    ) -> None:
        fast = tuple(fast)
        if len(fast) != 2:
            raise SystemDefinitionError(f"fast must be the pair (q, p), not {fast!r}")
        self.q, self.p = fast
        self.slow = tuple(slow)
        try:
            self.parameters = {k: float(v) for k, v in dict(parameters or {}).items()}
        except (TypeError, ValueError):
            raise SystemDefinitionError(
                f"parameters must be {{symbol: number}}, not {parameters!r}"
            ) from None
        names = [_name(s, "fast") for s in fast] + [_name(s, "slow") for s in self.slow]
        names += [_name(s, "parameters") for s in self.parameters]
        self.forcing_angle, self.forcing_rate = self._check_forcing(forcing)
        if self.forcing_angle is not None:
            names.append(self.forcing_angle.name)
        both = set(fast) & set(self.slow)
        if both:
            raise SystemDefinitionError(
                f"{', '.join(sorted(s.name for s in both))} is both fast and slow"
            )
        if len(set(names)) != len(names):
            twice = sorted({n for n in names if names.count(n) > 1})
            raise SystemDefinitionError(f"the name {', '.join(twice)} is used twice")
        reserved = sorted(set(names) & set(RESERVED_NAMES))
        if reserved:
            raise SystemDefinitionError(
                f"{', '.join(reserved)} is reserved (the averaged model's J, psi and the time t)"
            )
        if not isinstance(name, str) or not name.isidentifier():
            raise SystemDefinitionError(f"name must be an identifier, not {name!r}")
        for k, v in self.parameters.items():
            if not math.isfinite(v):
                raise SystemDefinitionError(f"parameter {k.name} has no finite default ({v})")
        self.name = name
        self.hamiltonian = _exact(hamiltonian)
        rhs = tuple(slow_rhs)
        if len(rhs) != len(self.slow):
            raise SystemDefinitionError(
                f"slow_rhs has {len(rhs)} rates for {len(self.slow)} slow states"
            )
        self.slow_rhs = tuple(_exact(e) for e in rhs)
        known = set(fast) | set(self.slow) | set(self.parameters)
        if self.forcing_angle is not None:
            self._check_symbols("forcing rate", self.forcing_rate, set(self.parameters))
            known.add(self.forcing_angle)
        self._check_symbols("hamiltonian", self.hamiltonian, known)
        for z, e in zip(self.slow, self.slow_rhs, strict=True):
            self._check_symbols(f"slow_rhs of {z.name}", e, known)
        eq = dict(equilibrium or {})
        if set(eq) - set(fast) or (eq and set(eq) != set(fast)):
            raise SystemDefinitionError("equilibrium must give both q and p: {q: q0, p: p0}")
        self.q0 = _exact(eq.get(self.q, 0))
        self.p0 = _exact(eq.get(self.p, 0))
        for e in (self.q0, self.p0):
            self._check_symbols("equilibrium", e, set(self.slow) | set(self.parameters))
        self.crossings, self.guard, self.period = tuple(crossings), guard, period
        self.units = self._check_units(units, names)
        self.small = self._check_small(small)
        self.drift = self._check_drift(drift, known)
        self.perturbation = self._check_perturbation(perturbation)
        if self.forcing_angle is not None:
            self._check_forced_terms()
        self._check_equilibrium()
        try:  # the events' declaration, checked now
            m = self.full_model()
            m.crossing_table(), m.guard_table(), m.period_index()
        except ValueError as exc:
            raise SystemDefinitionError(f"events: {exc}") from None

    # --- validation ------------------------------------------------------------------------
    @staticmethod
    def _check_forcing(forcing: object) -> tuple[sp.Symbol | None, sp.Expr | None]:
        if forcing is None:
            return None, None
        try:
            M, rate = forcing  # type: ignore[misc]
        except (TypeError, ValueError):
            raise SystemDefinitionError(
                f"forcing must be (angle symbol, its rate), not {forcing!r}"
            ) from None
        if not isinstance(M, sp.Symbol):
            raise SystemDefinitionError(f"the forcing angle must be a SymPy symbol, not {M!r}")
        _name(M, "forcing")
        return M, _exact(rate)

    def _check_forced_terms(self) -> None:
        """M's terms carry the perturbation, and the forcing rate is positive."""
        M = self.forcing_angle
        if not self.hamiltonian.has(M):
            raise SystemDefinitionError(
                f"the Hamiltonian does not depend on the forcing angle {M.name}"
            )
        if self.unperturbed(self.hamiltonian).has(M):
            raise SystemDefinitionError(
                f"the Hamiltonian at perturbation 0 depends on the forcing angle {M.name}: its "
                "terms in the angle must carry the perturbation (perturbation={eps: weight})"
            )
        from .forced import fourier_in

        for z, e in zip(self.slow, self.slow_rhs, strict=True):
            if not e.has(M):
                continue
            if z in self.hamiltonian.free_symbols:
                raise SystemDefinitionError(
                    f"slow_rhs of {z.name} depends on the forcing angle {M.name} and {z.name} "
                    "enters H: a slow state in H must move on its own, free of the forcing"
                )
            try:  # a driven slow state: its rate is averaged harmonic by harmonic in M
                fourier_in(e, M, f"slow_rhs of {z.name}")
            except ValueError as exc:
                raise SystemDefinitionError(str(exc)) from None

        try:  # refuses an H that is not periodic in M; kept for the forced normalization
            self.forcing_harmonics = fourier_in(self.hamiltonian, M)
        except ValueError as exc:
            raise SystemDefinitionError(str(exc)) from None
        rate = self.forcing_rate
        if rate.has(*self.perturbation):
            raise SystemDefinitionError(
                f"the forcing rate {rate} depends on the perturbation: the divisors must not"
            )
        if rate.is_nonpositive or any(v.real <= 0 for v in self._numbers(rate)):
            raise SystemDefinitionError(f"the forcing rate {rate} must be > 0")

    def _check_small(self, small: object) -> sp.Symbol | None:
        """The small parameter: a parameter at whose zero every slow rate vanishes."""
        if small is None:
            return None
        if small not in self.parameters:
            raise SystemDefinitionError(f"small must be one of the parameters, not {small!r}")
        for z, e in zip(self.slow, self.slow_rhs, strict=True):
            at0 = sp.simplify(e.subs(small, 0))
            if at0 != 0 and any(abs(v) > 1e-12 for v in self._numbers(at0.subs(
                    {self.q: 0.21, self.p: -0.17}))):  # fmt: skip
                raise SystemDefinitionError(
                    f"slow_rhs of {z.name} does not vanish at {small.name} = 0 ({at0}): "
                    f"{z.name} is not slow in {small.name}"
                )
        return small

    def _check_drift(self, drift: object, known: set) -> tuple[sp.Expr, ...]:
        """The slow rates that an eps order > 0 follows: the declared ones by default."""
        if drift is None:
            return self.slow_rhs
        rates = tuple(_exact(e) for e in drift)  # type: ignore[union-attr]
        if len(rates) != len(self.slow):
            raise SystemDefinitionError(
                f"drift has {len(rates)} rates for {len(self.slow)} slow states"
            )
        for z, e in zip(self.slow, rates, strict=True):
            self._check_symbols(f"drift of {z.name}", e, known)
            if e.has(self.q, self.p):
                raise SystemDefinitionError(
                    f"drift of {z.name} depends on {self.q.name}, {self.p.name}: the drift is "
                    "the slow motion without its fast part"
                )
        return rates

    def _check_perturbation(self, perturbation: object) -> dict[sp.Symbol, Fraction]:
        """{symbol: grade weight}: parameters or slow states whose terms perturb the fast
        motion (the equilibrium and its quadratic part are those at 0)."""
        if perturbation is None:
            return {}
        pert = perturbation if isinstance(perturbation, Mapping) else {perturbation: 1}
        out = {}
        for sym, w in pert.items():
            if sym not in self.parameters and sym not in self.slow:
                raise SystemDefinitionError(
                    f"perturbation must name parameters or slow states, not {sym!r}"
                )
            try:
                weight = Fraction(str(w))
            except (TypeError, ValueError):
                raise SystemDefinitionError(f"perturbation weight {w!r} is not a number") from None
            if weight <= Fraction(1, 2):
                raise SystemDefinitionError(
                    f"perturbation weight of {sym.name} is {weight}: it must be > 1/2 (its "
                    "term linear in the fast variables must have grade > 1)"
                )
            out[sym] = weight
        return out

    def unperturbed(self, expr: sp.Expr) -> sp.Expr:
        """expr with the perturbation set to 0."""
        return (
            expr.xreplace({k: sp.S.Zero for k in self.perturbation}) if self.perturbation else expr
        )

    def adiabatic_states(self) -> tuple[sp.Symbol, ...]:
        """The slow states that the fast motion depends on (through H or its equilibrium),
        with those their rates depend on in turn: the ones whose time derivatives an eps
        order > 0 expands in."""
        deps = self.hamiltonian.free_symbols | self.q0.free_symbols | self.p0.free_symbols
        rate = dict(zip(self.slow, self.drift, strict=True))
        out: set = set()
        todo = [z for z in self.slow if z in deps]
        while todo:
            z = todo.pop()
            if z in out:
                continue
            out.add(z)
            todo += [w for w in self.slow if w in rate[z].free_symbols]
        return tuple(z for z in self.slow if z in out)

    def _check_symbols(self, what: str, expr: sp.Expr, known: set) -> None:
        unknown = expr.free_symbols - known
        if unknown:
            twins = {s.name for s in unknown} & {k.name for k in known}
            hint = (f" (a symbol named {', '.join(sorted(twins))} with other assumptions than "
                    "the declared one)") if twins else ""  # fmt: skip
            raise SystemDefinitionError(
                f"{what} uses {', '.join(sorted(s.name for s in unknown))}, which is not a "
                f"fast or slow state or a parameter{hint}"
            )

    def _at_equilibrium(self, expr: sp.Expr) -> sp.Expr:
        return expr.xreplace({self.q: self.q0, self.p: self.p0})

    def _sample_points(self) -> list[dict]:
        """Parameter defaults with a few slow states: where a claim that the algebra cannot
        settle is checked in numbers."""
        pts = []
        for k, base in enumerate((0.3137, 0.7211, 1.1931)):
            pt = dict(self.parameters)
            pt.update({z: base + 0.1 * j + 0.01 * k for j, z in enumerate(self.slow)})
            pts.append(pt)
        return pts

    def _numbers(self, expr: sp.Expr) -> list[complex]:
        out = []
        for pt in self._sample_points():
            v = complex(sp.sympify(expr).evalf(30, subs=pt))
            out.append(v)
        return out

    def _check_equilibrium(self) -> None:
        H = _expandable(self.hamiltonian)
        try:
            _taylor_lc(H.xreplace({self.q: self.q0 + _Q, self.p: self.p0 + _P}), 2, _Q, _P)
        except ValueError as exc:
            raise SystemDefinitionError(
                f"the Hamiltonian is not analytic at the equilibrium (or uses a function "
                f"lieavg cannot expand: sums, products, powers, sin, cos, exp): {exc}"
            ) from None
        at0 = " of the unperturbed H" if self.perturbation else ""
        for var in (self.q, self.p):
            g = sp.simplify(self._at_equilibrium(sp.diff(self.unperturbed(self.hamiltonian), var)))
            if g != 0 and any(abs(v) > 1e-12 for v in self._numbers(g)):
                raise SystemDefinitionError(
                    f"({self.q0}, {self.p0}) is not an equilibrium{at0}: dH/d{var.name} = {g} there"
                )
        w2 = self.omega0_squared
        if w2.is_nonpositive or any(v.real <= 0 for v in self._numbers(w2)):
            raise SystemDefinitionError(
                f"the equilibrium is not elliptic: omega0^2 = H_qq H_pp - H_qp^2 = {w2} <= 0 "
                "(hyperbolic or degenerate)"
            )
        c = self._hessian[2]
        if c.is_negative or any(v.real < 0 for v in self._numbers(c)):
            raise SystemDefinitionError(
                "the quadratic part of H is negative definite: use -H and reverse the time"
            )

    @cached_property
    def _hessian(self) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
        H, q, p = self.unperturbed(self.hamiltonian), self.q, self.p
        return tuple(
            sp.simplify(self._at_equilibrium(sp.diff(H, *v))) for v in ((q, q), (q, p), (p, p))
        )  # type: ignore[return-value]

    @property
    def omega0_squared(self) -> sp.Expr:
        a, b, c = self._hessian
        return sp.simplify(a * c - b**2)

    @cached_property
    def omega0(self) -> sp.Expr:
        """The linear frequency at the equilibrium, sqrt(H_qq H_pp - H_qp^2)."""
        return sp.sqrt(self.omega0_squared)

    @cached_property
    def _linear(self) -> tuple[sp.Expr, sp.Expr]:
        """(lam, beta) of the linear symplectic map (module docstring)."""
        _, b, c = self._hessian
        return sp.sqrt(c / self.omega0), b / c

    # --- the models --------------------------------------------------------------------------
    @property
    def states(self) -> tuple[sp.Symbol, ...]:
        """The full model's states: (q, p, *slow), and the forcing angle M if declared."""
        extra = () if self.forcing_angle is None else (self.forcing_angle,)
        return (self.q, self.p, *self.slow, *extra)

    @property
    def param_symbols(self) -> tuple[sp.Symbol, ...]:
        return tuple(self.parameters)

    def full_model(self) -> OdeModel:
        """The full system as an `OdeModel`: q' = dH/dp, p' = -dH/dq, z' = slow_rhs."""
        H = self.hamiltonian
        return OdeModel(
            name=f"{self.name}_full",
            description=f"{self.name}: the full fast-slow system",
            time=TIME,
            states=self.states,
            params=self.param_symbols,
            rhs=(
                sp.diff(H, self.p),
                -sp.diff(H, self.q),
                *self.slow_rhs,
                *(() if self.forcing_angle is None else (self.forcing_rate,)),
            ),  # fmt: skip
            observables={"H": H},
            crossings=self.crossings,
            guard=self.guard,
            period=self.period,
            header_note=f"time: the system's own time t; states {', '.join(map(str, self.states))}",
        )

    @staticmethod
    def _check_units(units, names: list[str]) -> dict[str, str]:
        out: dict[str, str] = {}
        for k, v in dict(units or {}).items():
            name = getattr(k, "name", k)
            if name not in {*names, "t", "J"}:
                raise SystemDefinitionError(
                    f"units: {name!r} is not a state, a parameter, 't' or 'J' of this system"
                )
            if not isinstance(v, str):
                raise SystemDefinitionError(f"units: {name!r} needs a unit string, not {v!r}")
            out[str(name)] = v
        return out

    def averaged(
        self,
        order: int,
        parameters: Mapping[object, float] | None = None,
        eps_order: int = 0,
        *,
        resonance: object = None,
        fourier_order: int | None = None,
    ) -> Averaged:
        """The normalization to averaging order N (1 <= N <= MAX_AVERAGING_ORDER). Parameters
        stay symbolic where the engine can keep them (module docstring); otherwise the values
        in ``parameters`` (by symbol or name; the defaults for the others) are substituted.

        ``eps_order`` K > 0 normalizes in the extended phase space with the slow states'
        time derivatives to order K (module docstring, "Slowly moving slow states"): the mean
        action is then conserved to that order in the small parameter. It needs ``small`` and
        slow states that H depends on whose rates do not depend on q, p.

        With a forcing: ``resonance`` None (the non-resonant form, free of psi and M) or
        (k, l), the module of the resonant angle phi = k psi - l M, and ``fourier_order`` F,
        the highest harmonic of M kept (default: N + 1); returns a `forced_system.
        ForcedAveraged`."""
        if (
            isinstance(order, bool)
            or not isinstance(order, int)
            or not (1 <= order <= MAX_AVERAGING_ORDER)
        ):
            raise SystemDefinitionError(
                f"order must be an integer in 1..{MAX_AVERAGING_ORDER}, not {order!r}"
            )
        K = self._check_eps_order(eps_order)
        values = self.resolve(parameters or {}, need_slow=False)
        if self.forcing_angle is not None:
            from .forced_system import forced_averaged

            return forced_averaged(self, order, values, K, resonance, fourier_order)
        if resonance is not None or fourier_order is not None:
            raise SystemDefinitionError(
                "resonance and fourier_order are those of a forced system (forcing=(M, Omega))"
            )
        return _averaged(self, order, tuple(sorted((k.name, v) for k, v in values.items())), K)

    def _check_eps_order(self, eps_order: object) -> int:
        from .series_numeric import MAX_EPS_ORDER

        if (isinstance(eps_order, bool) or not isinstance(eps_order, int)
                or not 0 <= eps_order <= MAX_EPS_ORDER):  # fmt: skip
            raise SystemDefinitionError(
                f"eps_order must be an integer in 0..{MAX_EPS_ORDER}, not {eps_order!r}"
            )
        if eps_order == 0:
            return 0
        if self.small is None:
            raise SystemDefinitionError(
                "eps_order > 0 expands in the small parameter: name it, System(..., small=eps)"
            )
        rate = dict(zip(self.slow, self.drift, strict=True))
        for z in self.adiabatic_states():
            if rate[z].has(self.q, self.p):
                raise SystemDefinitionError(
                    f"eps_order > 0 needs the slow states the fast motion depends on to move on "
                    f"their own: the rate of {z.name} depends on {self.q.name}, {self.p.name} "
                    "(declare drift=, the rates without their fast part, or use eps_order=0, "
                    "which averages it with the action's drift)"
                )
        return eps_order

    def resolve(self, values: Mapping[object, float], need_slow: bool = True) -> dict:
        """{symbol: value} of the parameters (defaults filled in) and slow states, from names or
        symbols; an unknown name is an error."""
        by_name = {s.name: s for s in (*self.param_symbols, *self.slow)}
        out: dict[sp.Symbol, float] = dict(self.parameters)
        for k, v in values.items():
            key = k.name if isinstance(k, sp.Symbol) else str(k)
            if key not in by_name:
                raise SystemDefinitionError(
                    f"{key!r} is not a parameter or slow state of {self.name} (those are "
                    f"{', '.join(by_name) or 'none'})"
                )
            out[by_name[key]] = float(v)
        if need_slow:
            missing = [z.name for z in self.slow if z not in out]
            if missing:
                raise SystemDefinitionError(f"give the slow states {', '.join(missing)}")
        return out

    def casadi(self) -> dict:
        """{"rhs", "jac", "obs"}: casadi.Function(t, x, p) of the full system."""
        return _casadi(self.full_model())

    def identity(self) -> str:
        """sha256 of the declaration (symbols with their assumptions, H, equilibrium, slow
        rates, parameter names): the disk cache's key of what is derived from it."""
        from .hashing import sha256_text

        decl = (
            self.q,
            self.p,
            self.hamiltonian,
            self.q0,
            self.p0,
            self.slow,
            self.slow_rhs,
            tuple(sorted(self.parameters, key=lambda s: s.name)),
        )
        if self.perturbation:  # (a declaration without one keeps its earlier identity)
            decl += (tuple(sorted((k.name, str(w)) for k, w in self.perturbation.items())),)
        if self.forcing_angle is not None:
            decl += (("forcing", self.forcing_angle, self.forcing_rate),)
        return sha256_text(sp.srepr(decl))

    def __repr__(self) -> str:
        return (
            f"System(name={self.name!r}, fast=({self.q}, {self.p}), slow={self.slow}, "
            f"parameters={[s.name for s in self.parameters]})"
        )


def _expand_atom(e: sp.Expr) -> bool:
    """Whether e is a number, a symbol, a function's value or a product of their powers: what
    `sp.expand` leaves whole, so a product of them is already expanded."""
    return all(
        b.is_Number or b.is_Symbol or isinstance(b, sp.Function) and ex.is_Number
        for f in sp.Mul.make_args(sp.sympify(e))
        for b, ex in [f.as_base_exp()]
    )


def _polynomial_in_J(
    coefficients: Mapping, exprs: Sequence[sp.Expr], scale: sp.Expr, derivative: bool
) -> sp.Expr:
    """`Averaged._in_J`'s sp.expand(scale * sum c I^k prod a^e) built term by term: each
    term's number (the rational c, 2^k, scale's and the numeric ring values' factors) is split
    into a rational and a radical, the rationals of equal (radical, monomial) summed exactly.
    SymPy then only forms one product per distinct term, which is the expanded sum's."""
    numeric = [sp.sympify(a).is_number for a in exprs]
    radicals: dict[tuple, tuple[Fraction, sp.Expr]] = {}
    monomials: dict[tuple, sp.Expr] = {}
    sums: dict[tuple, Fraction] = {}
    scale_number, scale_rest = sp.sympify(scale).as_coeff_Mul()
    for (pw, pexp), c in coefficients.items():
        k = Fraction(pw)
        if derivative:
            if k == 0:
                continue
            c, power = c * k / 2, k - 1
        else:
            power = k
        num = tuple(e if n else 0 for e, n in zip(pexp, numeric, strict=True))
        sym = tuple(0 if n else e for e, n in zip(pexp, numeric, strict=True))
        rkey = (num, k)
        if rkey not in radicals:
            value = sp.Mul(*[a**e for a, e, n in zip(exprs, num, numeric, strict=True) if n])
            value = value * sp.Integer(2) ** sp.Rational(k.numerator, k.denominator)
            q, r = (scale_number * value).as_coeff_Mul()
            radicals[rkey] = (Fraction(q.p, q.q), r)
        q, r = radicals[rkey]
        key = (r, sym, power)
        sums[key] = sums.get(key, Fraction(0)) + q * c
    terms = []
    for (r, sym, power), q in sums.items():
        if q == 0:
            continue
        if sym not in monomials:
            monomials[sym] = sp.Mul(*[a**e for a, e in zip(exprs, sym, strict=True) if e])
        J_power = J ** sp.Rational(power.numerator, power.denominator)
        terms.append(sp.Mul(sp.Rational(q.numerator, q.denominator), r, scale_rest,
                            monomials[sym], J_power))  # fmt: skip
    return sp.Add(*terms)


def _averaged(system: System, order: int, values: tuple, eps_order: int = 0) -> Averaged:
    """The Averaged view for these values; the normalization behind it is built once per
    system, order and eps order (once per values where they had to be substituted)."""
    cores = system.__dict__.setdefault("_cores", {})
    key = (order, eps_order)
    core = cores.get((key, None)) or cores.get((key, values))
    if core is None:
        core = _Core(system, order, dict(values), eps_order)
        cores[(key, None) if not core.substituted else (key, values)] = core
    return Averaged(system, order, dict(values), core)


class Averaged(_MeanPoint):
    """The normalization of a System to averaging order N: the normal form, frequency and
    averages at the mean action J, the maps between (q, p) and (J, psi), and the averaged
    model (states: the slow states, J and psi)."""

    def __init__(
        self, system: System, order: int, values: Mapping[str, float], core: _Core
    ) -> None:
        self.system, self.order, self.core = system, order, core
        self.eps_order = core.eps_order
        self._values = dict(values)
        self.substituted = core.substituted
        self.lattice, self.ring, self.normalization = core.lattice, core.ring, core.normalization
        self.var_exprs, self.rationalized = core.var_exprs, core.rationalized
        self.omega0, self.lam, self.beta = core.omega0, core.lam, core.beta
        self.q0, self.p0, self.H0 = core.q0, core.p0, core.H0
        self._memo = core.memo
        # slow quantities (`_Core._closed_bases`): their derivatives' values are long
        # expressions in the slow states, so results are expanded in the ring variables first
        # and take those values after
        self._opaque = bool(core.quantities)
        self._ring_symbols = [sp.Symbol(f"_ring{k}", real=True) for k in range(len(self.var_exprs))]
        self._ring_substitution = dict(zip(self._ring_symbols, self.var_exprs, strict=True))

    def _series(self, poly: dict) -> list[tuple[sp.Expr, PoissonSeries]]:
        return self.core._series(poly)

    def _taylor(self, expr: sp.Expr, degree: int) -> dict:
        return self.core._taylor(expr, degree)

    # --- SymPy results ---------------------------------------------------------------------------
    @property
    def symbolic_parameters(self) -> tuple[sp.Symbol, ...]:
        """The parameters kept as symbols (the others were given their values)."""
        return tuple(p for p in self.system.parameters if p not in self.substituted)

    def _in_J(
        self,
        series: PoissonSeries,
        scale: sp.Expr = sp.S.One,
        derivative: bool = False,
        exprs: Sequence[sp.Expr] | None = None,
    ) -> sp.Expr:
        """A psi-free series in I as a SymPy expression in J (I = 2 J), times ``scale``
        (``exprs``: what stands for each ring variable, default its value)."""
        if exprs is None and self._opaque:
            e = self._in_J(series, scale, derivative, self._ring_symbols)
            return e.xreplace(self._ring_substitution)
        exprs = self.var_exprs if exprs is None else exprs
        coefficients = series.normalized().action_coefficients()
        if not self.rationalized and all(map(_expand_atom, (*exprs, scale))):
            return _polynomial_in_J(coefficients, exprs, scale, derivative)
        terms = []
        for (pw, pexp), c in coefficients.items():
            k = sp.Rational(pw.numerator, pw.denominator)
            number = sp.Rational(c.numerator, c.denominator)
            if self.rationalized:  # an approximation already: 30 digits, not 500
                number = sp.Float(number, RATIONAL_DIGITS)
            coeff = number * sp.Mul(*[a**e for a, e in zip(exprs, pexp, strict=True)])
            if derivative:
                if k == 0:
                    continue
                terms.append(coeff * k * 2**k / 2 * J ** (k - 1))
            else:
                terms.append(coeff * 2**k * J**k)
        return sp.expand(scale * sp.Add(*terms))

    def normal_form(self) -> sp.Expr:
        """K(J): the Hamiltonian in the mean action, to order N (H(q0, p0) included)."""
        return self.H0 + self._in_J(self.normalization.normal_form, self.omega0 / 2)

    @cached_property
    def frequency_expr(self) -> sp.Expr:
        """omega(J) = dK/dJ, the mean angle's rate in the user's time."""
        return self._in_J(self.normalization.normal_form, self.omega0, derivative=True)

    def averaged_expr(self, expr: object) -> sp.Expr:
        """<f>(J): the fast-motion average at mean action J of f(q, p, slow, parameters)."""
        return self._averaged_in(_exact(expr), None)

    def _averaged_in(self, f: sp.Expr, exprs: Sequence[sp.Expr] | None) -> sp.Expr:
        """`averaged_expr` with ``exprs`` standing for the ring variables."""
        key = ("avg", f, None if exprs is None else tuple(exprs))
        if key not in self._memo and exprs is None and self._opaque:
            e = self._averaged_in(f, self._ring_symbols)
            self._memo[key] = e.xreplace(self._ring_substitution)
        if key not in self._memo:
            total = sp.Add(*[rest * mean for rest, mean in self._averaged_parts(f, exprs)])
            self._memo[key] = sp.expand(total)
        return self._memo[key]

    def averaged_parts(
        self, expr: object, ring_values: Sequence[sp.Expr] | None = None
    ) -> list[tuple[sp.Expr, sp.Expr]]:
        """<f>(J) as [(c_i, <g_i>(J))] with f = sum_i c_i g_i: c_i the factors of f free of
        the fast state and of the ring variables (functions of the parameters), <g_i> expanded
        in J. `averaged_expr` is their expanded sum. ``ring_values``: what stands for each
        ring variable (default: its value, `var_exprs`)."""
        if self._opaque and ring_values is None:
            raise SystemDefinitionError("averaged_parts needs a ring of the slow states")
        return self._averaged_parts(_exact(expr), ring_values)

    def _averaged_parts(self, f: sp.Expr, exprs) -> list[tuple[sp.Expr, sp.Expr]]:
        s = self.system
        s._check_symbols("the expression", f, set(s.states) | set(s.parameters))
        parts = []
        for rest, series in self._series(self._taylor(f, 2 * self.order)):
            mean = self.normalization.to_mean(series, self.order).average()
            parts.append((rest, self._in_J(mean, exprs=exprs)))
        return parts

    # --- numbers -----------------------------------------------------------------------------
    def _number(
        self, expr: sp.Expr, J_value: float | None, values: Mapping, ring: bool = False
    ) -> float:
        """expr at J and ``values``; with ``ring``, expr is in the ring variables
        (`_ring_symbols`), which take their values at the point (`_ring_values`)."""
        extra = tuple(self._ring_symbols) if ring else ()
        key = ("fn", expr, ring)
        if key not in self._memo:
            args = (J, *self.system.slow, *self.system.parameters, *extra)
            used = set(expr.free_symbols)
            if ring:
                used |= set().union(*(sp.sympify(e).free_symbols for e in self.var_exprs))
            needs = [z for z in self.system.slow if z in used]
            # numbers as 20-digit floats: exact rationals print with thousands of digits
            self._memo[key] = (sp.lambdify(args, sp.N(expr, 20), modules="math"), needs)
        fn, needs = self._memo[key]
        pt = self._point(values)
        missing = [z.name for z in needs if z not in pt]
        if missing:
            raise SystemDefinitionError(f"give the slow states {', '.join(missing)}")
        args = [pt.get(z, math.nan) for z in self.system.slow]
        args += [pt[p] for p in self.system.parameters]
        if ring:
            rv = self._ring_values(pt)
            args += [rv[f"a{k}"] for k in range(len(extra))]
        return float(fn(float(J_value or 0.0), *args))

    def frequency(self, J_value: float, **values: float) -> float:
        """omega at mean action J (values: slow states, and parameters other than defaults)."""
        if self._opaque:
            nf = self.normalization.normal_form
            key = ("frequency in the ring",)
            if key not in self._memo:
                self._memo[key] = self._in_J(nf, self.omega0, True, self._ring_symbols)
            return self._number(self._memo[key], J_value, values, ring=True)
        return self._number(self.frequency_expr, J_value, values)

    def average(self, expr: object, J_value: float, **values: float) -> float:
        """<expr> at mean action J: the fast-motion average, (1/2 pi) times the integral over
        psi of expr at the osculating state of (J, psi), by the trapezoidal rule on
        `AVERAGE_NODES` angles (for an integrand analytic and periodic in psi its error falls
        geometrically with the node count). `averaged_expr` gives the same average as a series
        in J."""
        f = _exact(expr)
        s = self.system
        s._check_symbols("the expression", f, set(s.states) | set(s.parameters))
        key = ("numeric", f)
        if key not in self._memo:
            args = (s.q, s.p, *s.slow, *s.parameters)
            self._memo[key] = sp.lambdify(args, f, modules="numpy")
        pt = self._point(values)
        missing = [z.name for z in s.slow if z in f.free_symbols and z not in pt]
        if missing:
            raise SystemDefinitionError(f"give the slow states {', '.join(missing)}")
        psi = 2 * np.pi * np.arange(AVERAGE_NODES) / AVERAGE_NODES
        q, p = self.osculating_on_torus(J_value, psi, pt)
        rest = [pt.get(z, math.nan) for z in s.slow] + [pt[k] for k in s.parameters]
        vals = np.broadcast_to(np.asarray(self._memo[key](q, p, *rest), dtype=float), psi.shape)
        return float(np.mean(vals))

    def osculating_on_torus(self, J_value: float, psi, pt: dict | None = None):
        """(q, p) arrays of the mean action J at the angles psi (an array)."""
        pt = self._point({}) if pt is None else pt
        if J_value < 0:
            raise SystemDefinitionError(f"the mean action must be >= 0, not {J_value}")
        q0, p0, lam, beta = self._linear_values(pt)
        key = ("zmap-terms", tuple(sorted(pt.items(), key=lambda kv: kv[0].name)))
        if key not in self._memo:
            rv = self._ring_values(pt)
            terms = []
            for e, r, i in self._map_series(0).terms():
                c = complex(float(r), float(i))
                for name, x in zip(self.ring.params, e[2:], strict=True):
                    c *= rv[name] ** x
                terms.append((e[0], e[1], c))
            a, b, c = (np.array(v) for v in zip(*terms, strict=True))
            self._memo[key] = (a, b, c)
        a, b, c = self._memo[key]
        I_value = 2 * J_value
        amp = c * I_value ** ((a + b) / 2)
        z_old = amp @ np.exp(1j * np.outer(a - b, np.asarray(psi, dtype=float)))
        Q, P = z_old.imag, z_old.real
        return q0 + lam * Q, p0 + P / lam - beta * lam * Q

    def _map_series(self, which: int) -> PoissonSeries:
        """0: z_old as a series in the mean variables; 1: z_new in the old ones; 2: the mean
        action I_new in the old ones, through grade N + 1 (as the normal form)."""
        from .derived_cache import cached_result

        key = ("map", which)
        if key not in self._memo:
            nf, z = self.normalization, self.ring.z()
            top = nf.order + Fraction(1, 2)

            def compute() -> PoissonSeries:
                if which == 2:
                    return nf.to_osculating(self.ring.action(), nf.order + 1)
                return nf.to_mean(z, top) if which == 0 else nf.to_osculating(z, top)

            self._memo[key] = cached_result("system.map", (*self.core.cache_key, which), compute)
        return self._memo[key]

    def to_mean(self, q: float, p: float, **values: float) -> tuple[float, float]:
        """(J, psi): the mean action and angle of the fast state (q, p)."""
        pt = self._point(values)
        q0, p0, lam, beta = self._linear_values(pt)
        x, y = q - q0, p - p0
        z_old = complex(lam * (y + beta * x), x / lam)
        rv = self._ring_values(pt)
        z_new = self._map_series(1).evaluate_z(z_old, rv)
        return self._map_series(2).evaluate_z(z_old, rv).real / 2, cmath.phase(z_new)

    def to_osculating(self, J_value: float, psi: float, **values: float) -> tuple[float, float]:
        """(q, p) of the mean action and angle (J, psi)."""
        if J_value < 0:
            raise SystemDefinitionError(f"the mean action must be >= 0, not {J_value}")
        pt = self._point(values)
        q0, p0, lam, beta = self._linear_values(pt)
        z_new = math.sqrt(2 * J_value) * cmath.exp(1j * psi)
        z_old = self._map_series(0).evaluate_z(z_new, self._ring_values(pt))
        Q, P = z_old.imag, z_old.real
        return q0 + lam * Q, p0 + P / lam - beta * lam * Q

    # --- the action's drift ------------------------------------------------------------------
    def _unfollowed_rates(self) -> list[sp.Expr]:
        """The part of each slow rate the normalization does not follow: all of it at eps
        order 0, the rate minus the drift (`System.drift`) above."""
        s = self.system
        if not self.eps_order:
            return list(s.slow_rhs)
        return [sp.expand(f - d) for f, d in zip(s.slow_rhs, s.drift, strict=True)]

    def _moving(self, rates: list[sp.Expr]) -> list[int]:
        """The indices of the slow states that the fast motion's map depends on (through its
        ring variables or the linear map) and whose ``rates`` depend on the fast state (one
        that moves on its own adds nothing: the average of dJ/dz vanishes, the adiabatic
        theorem; tests/test_system_drift.py checks that by quadrature). The ring variables of
        eps order 0 only, as in `_action_gradient`."""
        frozen = [e for e, d in zip(self.var_exprs, self.ring.eps_degrees, strict=True) if not d]
        deps = set().union(*(sp.sympify(e).free_symbols for e in
                             (*frozen, self.q0, self.p0, self.lam, self.beta)))  # fmt: skip
        s = self.system
        return [j for j, z in enumerate(s.slow) if z in deps and rates[j].has(s.q, s.p)]

    def _action_gradient(self, z: sp.Symbol) -> list[tuple[sp.Expr, PoissonSeries]]:
        """dI_new/dz at fixed (q, p), I_new the mean action (times 2) in the old variables, as
        [(SymPy coefficient, series)]: through the ring variables (a_k(z)) and through the
        linear map (q0, p0, lam, beta of z), with Q = (x - x0)/lam, P = lam (y - y0 + beta x)."""
        R, N = self.ring, self.order
        z_new = self._map_series(1)
        I_new = z_new.mul(z_new.conjugate(), N + Fraction(3, 2))
        dz, dzb = I_new.d_var(0), I_new.d_var(1)
        dP, dQ = dz + dzb, (dz - dzb).times_i()  # z = P + i Q
        Qs = (R.z() - R.zb()).times_i().scale(Fraction(-1, 2))
        Ps = (R.z() + R.zb()).scale(Fraction(1, 2))
        # through the ring variables of eps order 0: a slow derivative's own dependence on z
        # (eps order k >= 1) makes a term eps^k times the unfollowed rate, beyond the first
        # order to which that rate is averaged
        parts = [(sp.diff(a, z), I_new.d_param(f"a{k}")) for k, a in enumerate(self.var_exprs)
                 if not R.eps_degrees[k]]  # fmt: skip
        lam, beta = self.lam, self.beta
        dq0, dp0, dlam, dbeta = (sp.diff(e, z) for e in (self.q0, self.p0, lam, beta))
        parts += [
            (-dq0 / lam, dQ),
            (-dlam / lam, Qs.mul(dQ)),
            (dlam / lam, Ps.mul(dP)),
            (-lam * (dp0 + beta * dq0), dP),
            (lam**2 * dbeta, Qs.mul(dP)),
        ]
        simplified = [(sp.simplify(c), ser) for c, ser in parts]
        return [(c, ser) for c, ser in simplified if c != 0]

    @cached_property
    def action_rate_expr(self) -> sp.Expr:
        """<dJ/dt>(J, z): the fast-motion average of dJ/dt = sum_j (dJ/dz_j at fixed q, p)
        dz_j/dt, first order in the slow rates. Zero where no moving slow state enters the
        fast motion, and where the rates do not depend on q, p (J is then an adiabatic
        invariant: the average of dJ/dz_j vanishes); otherwise the correlation of the two
        makes J drift at the rate of the slow states. Complete through grade N + 1 (J^(N+1)),
        as the normal form: what the generators of the order-N normalization determine. At eps
        order K > 0 the drift that the normalization follows is left out, and the rest of the
        rates (their fast part: the sail's SRP acceleration) is averaged so, to first order."""
        s, nf = self.system, self.normalization
        unfollowed = self._unfollowed_rates()
        top = self.order + 1
        total = sp.S.Zero
        for j in self._moving(unfollowed):
            z, f = s.slow[j], unfollowed[j]
            grad = [(c, nf.to_mean(ser, top)) for c, ser in self._action_gradient(z)]
            rates = [(r, nf.to_mean(ser, top))
                     for r, ser in self._series(self._taylor(f, 2 * top))]  # fmt: skip
            for c, a in grad:  # the Lie transform is multiplicative: <a b> from each mean
                for r, b in rates:
                    total += c * r * self._in_J(a.mul(b, top).average())
        return total / 2 if self._opaque else sp.expand(total / 2)

    # --- the averaged model ---------------------------------------------------------------
    @cached_property
    def model(self) -> OdeModel:
        """dz/dt = <slow_rhs>(J, z), dJ/dt = <dJ/dt>(J, z) (`action_rate_expr`), dpsi/dt =
        omega(J, z)."""
        s = self.system
        # the ring variables that depend on the slow states as named intermediates, computed
        # once per evaluation: the averaged rhs is then a polynomial in them
        ring, definitions = list(self.var_exprs), []
        for k, e in enumerate(self.var_exprs):
            if sp.sympify(e).free_symbols & set(s.slow):
                ring[k] = sp.Symbol(f"_ring{k}", real=True)
                definitions.append((ring[k], _doubles(sp.sympify(e))))
        rhs, averages = self._slow_rates_by_fast_factor(ring)
        definitions += averages
        nf = self.normalization.normal_form
        freq = _doubles(self._in_J(nf, self.omega0, derivative=True, exprs=ring))
        k = f"_k{self.eps_order}" if self.eps_order else ""
        return OdeModel(
            name=f"{s.name}_averaged_n{self.order}{k}",
            description=f"{s.name}: averaged to order {self.order}"
            + (f", eps order {self.eps_order}" if self.eps_order else "")
            + " (states: slow, J, psi)",
            time=TIME,
            states=(*s.slow, J, PSI),
            params=self.symbolic_parameters,
            rhs=(*rhs, _doubles(self.action_rate_expr), freq),
            definitions=tuple(definitions),
            crossings=tuple(
                c
                for c in s.crossings
                if c.state in {z.name for z in s.slow}
                and (not c.where or c.where in {z.name for z in s.slow})
            ),
            header_note=f"time: the system's own time t; J the mean action, psi its angle; "
            f"averaging order {self.order}",
        )

    def _slow_rates_by_fast_factor(self, ring: list) -> tuple[list, list]:
        """The averaged slow rates, <f_j> = sum_i c_ji <g_i>: each rate split into terms
        c(slow, parameters) g(q, p, ...), each fast factor g averaged once, as a named
        intermediate shared by the rates that contain it (the sail's vx' and vy' share the
        SRP factors' averages instead of each carrying all of them)."""
        s = self.system
        fast = (s.q, s.p)
        shared: dict[sp.Expr, sp.Symbol] = {}
        rates, definitions = [], []
        for f in s.slow_rhs:
            f = self.core._subs(_exact(f))  # the parameters given their values, if any
            terms = []
            for term in sp.Add.make_args(sp.expand(f) if f.has(*fast) else f):
                c, g = term.as_independent(*fast, as_Add=False)
                if g == 1:
                    terms.append(c)
                    continue
                if g not in shared:
                    shared[g] = sp.Symbol(f"_avg{len(shared)}", real=True)
                    definitions.append((shared[g], _doubles(self._averaged_in(g, ring))))
                terms.append(c * shared[g])
            rates.append(_doubles(sp.Add(*terms)))
        return rates, definitions

    def casadi(self) -> dict:
        """{"rhs", "jac", "obs"}: casadi.Function(t, x, p) of the averaged model."""
        return _casadi(self.model)

    def __repr__(self) -> str:
        return (
            f"<Averaged {self.system.name} order {self.order}, ring variables "
            f"{len(self.lattice.exprs)}, symbolic parameters "
            f"{[p.name for p in self.symbolic_parameters]}>"
        )
