"""The averaged model of a System with a periodic forcing (``System(forcing=(M, Omega))``).

H(q, p, M) is split into its harmonics in M (`forced.fourier_in`, once per System), each
Taylor-expanded about the equilibrium in the ring of `system_core._Core`; the forced series is
normalized by `forced.normalize_forced` with nu = Omega / omega0 (in the engine's time
omega0 t) and a resonance module.

- Non-resonant (``resonance=None``): K(J) is free of psi and M; the averaged states are
  (slow states, J, psi, M) with dJ/dt = 0, dpsi/dt = dK/dJ, dM/dt = Omega.
- Resonant ``(k, l)``: K(J, phi) in the resonant angle phi = k psi - l M; the states are
  (slow states, J, phi, M) with dJ/dt = -k dK/dphi, dphi/dt = k dK/dJ - l Omega,
  dM/dt = Omega, and the mean angle psi = (phi + l M) / k (phi and M followed without
  wrapping).

K is the user's Hamiltonian H(q0, p0) + omega0 K_e / 2 in the user's time. The divisors
n + m nu are exact rationals, so the parameters are given their values before the
normalization (the perturbation keeps its symbol: its powers count in the grade), and nu is
the rational nearest Omega / omega0 with a denominator below 10^15.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from fractions import Fraction
from functools import cached_property

import numpy as np
import sympy as sp

from .forced import (
    CommensurabilityError,
    ForcedNormalization,
    ForcedSeries,
    check_resonance,
    fourier_in,
    normalize_forced,
)
from .model import OdeModel
from .system_core import (
    PSI,
    TIME,
    J,
    SystemDefinitionError,
    _casadi,
    _Core,
    _doubles,
    _MeanPoint,
)

PHI = sp.Symbol("phi", real=True)


class ResonanceNeededError(SystemDefinitionError):
    """The forcing is exactly commensurate with the linear frequency at a resonance that the
    module does not hold (``resonance``: that (k, l))."""

    def __init__(self, message: str, resonance: tuple[int, int]) -> None:
        super().__init__(message)
        self.resonance = resonance


def _nearest_rational(x: sp.Expr) -> Fraction:
    if x.is_Rational:
        return Fraction(int(x.p), int(x.q))
    return Fraction(str(sp.N(x, 30))).limit_denominator(10**15)


class _ForcedCore(_Core):
    """`_Core` with the forcing's harmonics: the M-average through the sail's route, each
    harmonic as more terms of the forced series."""

    MODES = ((True, True),)

    def __init__(self, system, order: int, values: Mapping[str, float],
                 resonance, fourier_order: int) -> None:  # fmt: skip
        self.resonance, self.fourier_order = resonance, fourier_order
        self._parts = system.forcing_harmonics
        super().__init__(system, order, values, 0)

    def _fast_hamiltonian(self) -> sp.Expr:
        return self._parts.get(0, (sp.S.Zero, sp.S.Zero))[0]

    def _extra_polys(self, degree: int) -> dict:
        out = {}
        for j, pair in self._parts.items():
            if j == 0:
                continue
            for kind, f in zip("cs", pair, strict=True):
                if f != 0:
                    poly = {k: v for k, v in self._taylor(2 * f / self.omega0, degree).items()
                            if sum(k) and v}  # fmt: skip
                    if poly:
                        out[(j, kind)] = poly
        return out

    @cached_property
    def nu(self) -> Fraction:
        return _nearest_rational(sp.simplify(self._subs(self.system.forcing_rate) / self.omega0))

    def _key_extra(self) -> tuple:
        return ("forced", self.resonance, self.fourier_order, str(self.nu))

    def _normalize(self, H, bases, degrees, extra) -> ForcedNormalization:
        F = self.fourier_order
        comps = {0: H}
        for (j, kind), poly in extra.items():
            series = self.ring.zero()
            for c, ser in self._series(poly):
                if c != 1:
                    raise AssertionError("internal: a forcing atom outside the ring")
                series = series + ser
            # A cos jM = (A/2)(w^j + w^-j); B sin jM = (B/2i)(w^j - w^-j)
            up = series.scale(Fraction(1, 2)) if kind == "c" else series.scale((0, Fraction(-1, 2)))
            down = (
                series.scale(Fraction(1, 2)) if kind == "c" else series.scale((0, Fraction(1, 2)))
            )
            comps[j] = comps[j] + up if j in comps else up
            comps[-j] = comps[-j] + down if -j in comps else down
        try:
            return normalize_forced(ForcedSeries(self.ring, F, comps), self.order, self.nu,
                                    self.resonance)  # fmt: skip
        except CommensurabilityError as exc:
            raise ResonanceNeededError(
                f"{exc} (resonance={exc.resonance})", exc.resonance
            ) from None
        except ValueError as exc:
            raise SystemDefinitionError(str(exc)) from None


def _check_slow_states(system) -> None:
    """Slow states may enter H, but not its linear part (omega0 and the linear map, so the
    divisors and the map stay constant), and those that enter it move on their own."""
    slow = set(system.slow)
    linear = set().union(*(sp.sympify(e).free_symbols for e in
                           (system.q0, system.p0, system.omega0, *system._linear)))  # fmt: skip
    moving = sorted(z.name for z in slow & linear)
    if moving:
        raise SystemDefinitionError(
            f"a forced system's frequency and linear map must not depend on its slow states "
            f"({', '.join(moving)}): the forcing's divisors would move with them"
        )
    inside = system.hamiltonian.free_symbols & slow
    for z, rate in zip(system.slow, system.slow_rhs, strict=True):
        if z in inside and rate.has(system.q, system.p):
            raise SystemDefinitionError(
                f"the slow state {z.name} enters H and its rate depends on "
                f"{system.q.name}, {system.p.name}: a forced system's slow states in H must "
                "move on their own (the mean action is then their adiabatic invariant)"
            )


def forced_averaged(system, order: int, values: Mapping, eps_order: int,
                    resonance: object, fourier_order: object) -> ForcedAveraged:  # fmt: skip
    if eps_order:
        raise SystemDefinitionError("eps_order > 0 is not available with a forcing")
    _check_slow_states(system)
    try:
        res = check_resonance(resonance)
    except ValueError as exc:
        raise SystemDefinitionError(str(exc)) from None
    taken = {z.name for z in system.slow} | {k.name for k in system.parameters}
    if res is not None and PHI.name in taken:
        raise SystemDefinitionError(
            f"the resonant model's angle is named {PHI.name}, which names a slow state or "
            "parameter of this system: rename it"
        )
    jmax = max(system.forcing_harmonics)
    # a term of grade <= N + 1 holds at most (N + 1) / w forcing factors (w the least
    # perturbation weight), each of harmonic <= jmax: the default truncates nothing in M
    w = min(system.perturbation.values())
    full = math.floor(jmax * (order + 1) / w)
    F = full if fourier_order is None else fourier_order
    if isinstance(F, bool) or not isinstance(F, int) or not jmax <= F <= max(full, 4 * order + 4):
        raise SystemDefinitionError(
            f"fourier_order must be an integer in {jmax}..{max(full, 4 * order + 4)} (from the "
            f"forcing's highest harmonic {jmax}; default {full}), not {fourier_order!r}"
        )
    if res is not None and res[1] > F:
        raise SystemDefinitionError(
            f"resonance {res[0]}:{res[1]} needs the harmonic {res[1]} of the forcing angle: "
            f"fourier_order {F} is below it"
        )
    vals = {k.name: v for k, v in values.items()}
    cores = system.__dict__.setdefault("_forced_cores", {})
    key = (order, res, F, tuple(sorted(vals.items())))
    if key not in cores:
        cores[key] = _ForcedCore(system, order, vals, res, F)
    return ForcedAveraged(system, order, vals, cores[key])


class ForcedAveraged(_MeanPoint):
    """The forced normalization of a System to averaging order N: the normal form K(J) or
    K(J, phi), the maps between (q, p, M) and the mean state, and the averaged model."""

    forced = True

    def __init__(self, system, order: int, values: Mapping[str, float],
                 core: _ForcedCore) -> None:  # fmt: skip
        self.system, self.order, self.core = system, order, core
        self.eps_order = 0
        self._values = dict(values)
        self.resonance = core.resonance
        self.fourier_order = core.fourier_order
        self.nu = core.nu
        self.normalization: ForcedNormalization = core.normalization  # type: ignore[assignment]
        self.ring, self.var_exprs, self.substituted = core.ring, core.var_exprs, core.substituted
        self.omega0, self.lam, self.beta = core.omega0, core.lam, core.beta
        self.q0, self.p0, self.H0 = core.q0, core.p0, core.H0
        self._memo: dict = {}

    @property
    def angle(self) -> sp.Symbol:
        """The averaged model's angle state: phi (resonant) or psi."""
        return PHI if self.resonance else PSI

    @property
    def symbolic_parameters(self) -> tuple[sp.Symbol, ...]:
        return tuple(p for p in self.system.parameters if p not in self.substituted)

    @property
    def normal_form_label(self) -> str:
        if self.resonance is None:
            return "nonresonant"
        return f"resonant {self.resonance[0]}:{self.resonance[1]}"

    # --- SymPy results -------------------------------------------------------------------
    def _in_J_angle(self, fs: ForcedSeries) -> sp.Expr:
        """A series in the module as a SymPy expression in J and the model's angle: a kept
        term of angle vector (n, m) = s (k, -l) is e^(i s phi) (s = 0 off resonance)."""
        terms = []
        k = self.resonance[0] if self.resonance else 1
        for m, e, r, i in fs.terms():
            s = (e[0] - e[1]) // k
            if s < 0:
                continue
            pw = sp.Rational(e[0] + e[1], 2) - fs.comps[m].shift
            mon = (2 * J) ** pw * sp.Mul(
                *[a**x for a, x in zip(self.var_exprs, e[2:], strict=True)]
            )
            re = sp.Rational(r.numerator, r.denominator)
            im = sp.Rational(i.numerator, i.denominator)
            if s == 0:
                terms.append(re * mon)
            else:
                terms.append(2 * mon * (re * sp.cos(s * self.angle) - im * sp.sin(s * self.angle)))
        return sp.expand(sp.Add(*terms))

    def normal_form(self) -> sp.Expr:
        """K(J) (non-resonant) or K(J, phi): the Hamiltonian in the mean variables, to order N,
        in the user's time (H(q0, p0) included)."""
        if "K" not in self._memo:
            Ke = self._in_J_angle(self.normalization.normal_form)
            self._memo["K"] = sp.expand(self.H0 + self.omega0 / 2 * Ke)
        return self._memo["K"]

    def averaged_expr(self, expr: object) -> sp.Expr:
        """<f>(J) or <f>(J, phi): the average of f(q, p, M, slow states, parameters) over the
        fast motion at mean action J, over psi and M (non-resonant) or over them at fixed
        phi (resonant: the part of f in the mean variables that is in the module).

        f's harmonics A_j cos(j M) + B_j sin(j M) are taken one by one: the mean of A_j (a
        function of q, p) times cos(j M). At a k:l resonance its harmonic e^(i k psi) times
        e^(-i l M) turns slowly, so a rate driven by the fast motion and the forcing together
        keeps a secular part at fixed phi that the psi-average of each factor misses. The mean
        of A_j is kept to Fourier order F before the shift, as the normal form is."""
        from .system_core import _exact

        f = _exact(expr)
        s = self.system
        M = s.forcing_angle
        s._check_symbols("the expression", f, {s.q, s.p, M, *s.slow, *s.parameters})
        key = ("avg", f)
        if key not in self._memo:
            nf, total = self.normalization, sp.S.Zero
            for j, pair in fourier_in(f, M, "the expression").items():
                for coeff, sine in zip(pair, (False, True), strict=True):
                    if coeff == 0:
                        continue
                    for rest, series in self.core._series(self.core._taylor(coeff, 2 * self.order)):
                        mean = nf.to_mean(nf.lift(series), self.order).times_harmonic(j, sine)
                        total += self.core._subs(rest) * self._in_J_angle(
                            mean.split(self.resonance)[0]
                        )
            self._memo[key] = sp.expand(total)
        return self._memo[key]

    @cached_property
    def model(self) -> OdeModel:
        s = self.system
        K = self.normal_form()
        rate = self.core._subs(s.forcing_rate)
        M = s.forcing_angle
        slow = tuple(_doubles(self.averaged_expr(e)) for e in s.slow_rhs)
        if self.resonance is None:
            rhs = (*slow, sp.S.Zero, sp.diff(K, J), rate)
        else:
            k, l = self.resonance
            rhs = (*slow, -k * sp.diff(K, PHI), k * sp.diff(K, J) - l * rate, rate)
        label = self.normal_form_label.replace(" ", "_").replace(":", "_")
        return OdeModel(
            name=f"{s.name}_averaged_n{self.order}_{label}",
            description=f"{s.name}: averaged to order {self.order}, {self.normal_form_label} "
            f"(states: {''.join(z.name + ', ' for z in s.slow)}J, {self.angle.name}, {M.name})",
            time=TIME,
            states=(*s.slow, J, self.angle, M),
            params=self.symbolic_parameters,
            rhs=tuple(_doubles(sp.expand(e)) for e in rhs),
            observables={"K": _doubles(K)},
            crossings=(),
            header_note=f"time: the system's own time t; J the mean action; "
            f"{self.normal_form_label} normal form, averaging order {self.order}",
        )

    def casadi(self) -> dict:
        return _casadi(self.model)

    # --- numbers -------------------------------------------------------------------------
    def _map(self, which: int) -> ForcedSeries:
        """0: z_old in the mean variables; 1: z_new in the old ones; 2: I_new in the old."""
        from .derived_cache import cached_result

        if which not in self._memo:
            nf = self.normalization
            z = nf.lift(self.ring.z())
            top = nf.order + Fraction(1, 2)

            def compute() -> ForcedSeries:
                if which == 2:
                    return nf.to_osculating(nf.lift(self.ring.action()), nf.order + 1)
                return nf.to_mean(z, top) if which == 0 else nf.to_osculating(z, top)

            self._memo[which] = cached_result("system.forced_map",
                                              (*self.core.cache_key, which), compute)  # fmt: skip
        return self._memo[which]

    def _evaluate(self, which: int, z, M, rv: dict):
        """The map series ``which`` (`_map`) at the Birkhoff points z and angles M (arrays of
        one shape, or numbers): the terms as arrays, summed for every point at once."""
        key = ("terms", which, tuple(sorted(rv.items())))
        if key not in self._memo:
            fs = self._map(which)
            rows = []
            for m, e, r, i in fs.terms():
                c = complex(float(r), float(i))
                for name, x in zip(fs.ring.params, e[2:], strict=True):
                    c *= rv[name] ** x
                rows.append((e[0] - e[1], (e[0] + e[1]) / 2 - fs.comps[m].shift, m, c))
            n, pw, mm, c = (np.array(v) for v in zip(*rows, strict=True))
            self._memo[key] = (n, pw, mm, c)
        n, pw, mm, c = self._memo[key]
        z, M = np.asarray(z, dtype=complex), np.asarray(M, dtype=float)
        action = np.abs(z)[..., None] ** 2
        angle = np.angle(z)[..., None] * n + M[..., None] * mm
        return np.sum(c * action**pw * np.exp(1j * angle), axis=-1)

    def to_mean(self, q, p, M=0.0, **values: float):
        """(J, angle) of the fast state (q, p) at the forcing angle M: angle = psi, or
        phi = k psi - l M at a resonance (k, l). q, p, M may be arrays of one shape (a
        trajectory), mapped at once."""
        pt = self._point(values)
        q0, p0, lam, beta = self._linear_values(pt)
        x, y = np.asarray(q, dtype=float) - q0, np.asarray(p, dtype=float) - p0
        z_old = lam * (y + beta * x) + 1j * (x / lam)
        rv = self._ring_values(pt)
        Mv = np.broadcast_to(np.asarray(M, dtype=float), z_old.shape)
        z_new = self._evaluate(1, z_old, Mv, rv)
        Jm = self._evaluate(2, z_old, Mv, rv).real / 2
        psi = np.angle(z_new)
        angle = psi if self.resonance is None else self.resonance[0] * psi - self.resonance[1] * Mv
        if np.ndim(Jm) == 0:
            return float(Jm), float(angle)
        return Jm, angle

    def to_osculating(self, J_value, angle, M=0.0, **values: float):
        """(q, p) of the mean state (J, angle) at the forcing angle M (arrays of one shape, or
        numbers)."""
        Jv = np.asarray(J_value, dtype=float)
        if np.any(Jv < 0):
            raise SystemDefinitionError(f"the mean action must be >= 0, not {np.min(Jv)}")
        pt = self._point(values)
        q0, p0, lam, beta = self._linear_values(pt)
        Mv = np.broadcast_to(np.asarray(M, dtype=float), np.broadcast(Jv, angle).shape)
        a = np.asarray(angle, dtype=float)
        psi = a if self.resonance is None else (a + self.resonance[1] * Mv) / self.resonance[0]
        z_new = np.sqrt(2 * Jv) * np.exp(1j * psi)
        z_old = self._evaluate(0, z_new, Mv, self._ring_values(pt))
        Q, P = z_old.imag, z_old.real
        qq, pp = q0 + lam * Q, p0 + P / lam - beta * lam * Q
        if np.ndim(qq) == 0:
            return float(qq), float(pp)
        return qq, pp

    def mean_state(self, q: float, p: float, M: float = 0.0, **values: float) -> dict:
        """{J, angle, M} of the averaged model for the full state (q, p) at M (the slow
        states are not transformed: the fast motion does not depend on them)."""
        Jm, a = self.to_mean(q, p, M, **values)
        return {"J": Jm, self.angle.name: a, self.system.forcing_angle.name: M}

    def __repr__(self) -> str:
        return (
            f"<ForcedAveraged {self.system.name} order {self.order}, "
            f"{self.normal_form_label}, F {self.fourier_order}, nu {float(self.nu):.6g}>"
        )


def _size(fs: ForcedSeries, I0: float, rv: Mapping[str, float], vectors) -> float:
    """sum |c| I0^p over the terms of fs whose angle vector (n, m) is in ``vectors`` (None:
    every term), ring variables at their values: a series' size at the action I0."""
    total = 0.0
    for m, e, r, i in fs.terms():
        if vectors is not None and (e[0] - e[1], m) not in vectors:
            continue
        c = abs(complex(float(r), float(i)))
        for name, x in zip(fs.ring.params, e[2:], strict=True):
            c *= abs(rv[name]) ** x
        total += c * I0 ** ((e[0] + e[1]) / 2 - fs.comps[m].shift)
    return total


def resonance_sizes(av: ForcedAveraged, J0: float, slow: Mapping | None = None
                    ) -> tuple[dict, float]:  # fmt: skip
    """({(k, l): E}, T): E the non-resonant form's first neglected term in the angle k psi - l M
    at the action J0, extrapolated from the last two orders at which its generators hold the
    angle's first multiple, e^(+-i (k psi - l M)) (g_last^2 / g_prev; the last one alone where
    it appears once), and T the size of the normal form's top grade there
    (what the order-N form itself neglects, to its own ratio). Candidates k <= N + 1, l <= F;
    ``slow``: the slow states' values, where H depends on them."""
    nf = av.normalization
    rv = av._ring_values(av._point(slow or {}))
    I0 = 2 * J0
    top = nf.normal_form.part(max(nf.normal_form.grades))
    T = _size(top, I0, rv, None)
    out = {}
    for k in range(1, av.order + 2):
        for l in range(1, nf.fourier_order + 1):
            if math.gcd(k, l) != 1:
                continue
            vectors = {(k, -l), (-k, l)}
            pieces = [g for g in (_size(chi, I0, rv, vectors) for _, chi in nf.generators) if g]
            if pieces:
                out[(k, l)] = pieces[-1] ** 2 / pieces[-2] if len(pieces) > 1 else pieces[-1]
    return out, T


def choose_resonance(system, order: int, initial: Mapping, values: Mapping,
                     fourier_order: int | None = None) -> tuple[int, int] | None:  # fmt: skip
    """The resonance (k, l) the initial state needs, or None.

    The non-resonant form removes every term in k psi - l M, dividing by k - l nu. Near a
    commensurability, of the linear frequency or of the amplitude-dependent one, its
    generator's pieces in that angle stop falling from order to order. At the initial
    state's mean action (that of the unforced map), `resonance_sizes` extrapolates each
    angle's next piece, E, and the size T of the normal form's top grade. The resonance with
    the largest E / T is kept where E > T: there removing it neglects more than the order-N
    form neglects anyway. At an exact commensurability of the linear frequency, the
    resonance named there is kept."""
    given = {str(getattr(k, "name", k)): float(v) for k, v in initial.items()}
    q, p = system.q.name, system.p.name
    if q not in given or p not in given:
        raise SystemDefinitionError("resonance='auto' needs the initial full state (q, p, M)")
    Mv = given.get(system.forcing_angle.name, 0.0)
    try:
        av0 = system.averaged(order, values, resonance=None, fourier_order=fourier_order)
    except ResonanceNeededError as exc:  # an exact commensurability: that resonance is needed
        return exc.resonance
    off = {k.name: 0.0 for k in system.perturbation}
    slow = {z.name: given[z.name] for z in system.slow if z.name in given}
    J0, _ = av0.to_mean(given[q], given[p], Mv, **off, **slow)
    return needed_resonance(av0, J0, slow)


def needed_resonance(av: ForcedAveraged, J0: float, slow: Mapping | None = None):
    """The resonance `resonance_sizes` says the non-resonant form ``av`` needs at the mean
    action J0 (and the slow states' values), or None."""
    sizes, T = resonance_sizes(av, J0, slow)
    best = max(sizes, key=lambda kl: sizes[kl], default=None)
    return best if best is not None and sizes[best] > T else None
