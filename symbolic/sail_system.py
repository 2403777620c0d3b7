"""The sail's attitude as a `System`: the declaration the named averaged models are derived from.

The named models (`averaged_model`, the `series` and `compare` commands, the maps between a
full state and the mean one) take their normal form, frequency, averaged area factors and
coordinate maps from this System through the general engine (`symbolic.system`), not from a
route of their own:

- the fast pair (phi, Phi) with H = `model.fast_hamiltonian_g()` in the fast time t;
- without the gravity gradient, H at delta = 0 (no slow dependence at all);
- with it, delta and theta enter H; delta is the perturbation (grade weight w, default 1), so
  the shifted equilibrium and frequency come out of the normalization;
- with eps order K > 0, delta and theta move: the slow states are the chains delta,
  delta_s1 .. delta_sK and theta, theta_s1 .. theta_sK, with d/dt (d^k delta/ds^k) =
  eps sqrt(2) d^(k+1) delta/ds^(k+1) in the series time s = sqrt(2) t (omega0 = sqrt 2), and
  the last of each chain frozen. The System expands in eps; the results are taken at eps = 1,
  where these symbols are the orbit's own slow rates (`model.slow_rate_substitution`).

alpha and eta enter only the area factors, as symbols kept through the series. The sail's own
ring (delta, cos 2theta, sin 2theta and the slow rates, `lie.GG_PARAM_MAP`, `adiabatic`) stays
as the independent route the tests check these results against (`averaged.ring_*`); the maps
are converted into it (`maps_in_sail_ring`), the form `series_numeric` evaluates.
"""

from __future__ import annotations

from fractions import Fraction
from functools import cache

import flint
import sympy as sp

from .symbols import J, Phi, alpha, delta, eta, phi, slow_rate, theta

# The System's own mean-action symbol (real), swapped for the named models' positive J.
SYSTEM_J = sp.Symbol("J", real=True)
SMALL = sp.Symbol("eps_slow", positive=True)


@cache
def attitude_system(
    gg: bool,
    eps_order: int = 0,
    delta_weight: Fraction = Fraction(1),
    extra: tuple[sp.Symbol, ...] = (),
):
    """The sail's attitude in region G as a System (module docstring); ``extra``: further
    parameters of an observable. The parameters' values are placeholders for the System's
    checks; every result used here keeps them symbolic."""
    from . import model
    from .system import System

    H = model.fast_hamiltonian_g()
    parameters: dict[sp.Symbol, float] = {alpha: 0.7853981633974483, eta: 0.9}
    parameters |= {s: 1.0 for s in extra}
    if not gg:
        if eps_order:
            raise ValueError("an eps order > 0 needs the gravity gradient (delta, theta move)")
        return System(fast=(phi, Phi), hamiltonian=H.subs(delta, 0), parameters=parameters,
                      name="sail_attitude")  # fmt: skip
    weight = {delta: Fraction(delta_weight)}
    if not eps_order:
        parameters |= {delta: 1e-3, theta: 0.3}
        return System(fast=(phi, Phi), hamiltonian=H, parameters=parameters,
                      perturbation=weight, name="sail_attitude_gg")  # fmt: skip
    slow, rates = [], []
    for z, name in ((delta, "delta"), (theta, "theta")):
        chain = [z, *(slow_rate(name, k) for k in range(1, eps_order + 1))]
        for k, state in enumerate(chain):
            slow.append(state)
            rates.append(SMALL * sp.sqrt(2) * chain[k + 1] if k < eps_order else sp.S.Zero)
    return System(fast=(phi, Phi), hamiltonian=H, slow=tuple(slow), slow_rhs=tuple(rates),
                  parameters=parameters | {SMALL: 1.0}, perturbation=weight, small=SMALL,
                  name=f"sail_attitude_gg_k{eps_order}")  # fmt: skip


def attitude_averaged(
    order: int, gg: bool, delta_weight: Fraction, eps_order: int = 0, expr: sp.Expr = sp.S.Zero
):
    """The System's normalization to averaging order N (and eps order K), with the symbols of
    ``expr`` that are not the attitude's as further parameters."""
    known = {alpha, eta, phi, Phi, delta, theta}
    known |= {slow_rate(n, k) for n in ("delta", "theta") for k in range(1, eps_order + 1)}
    extra = tuple(sorted(sp.sympify(expr).free_symbols - known, key=lambda s: s.name))
    from .system import _averaged

    S = attitude_system(bool(gg), eps_order, Fraction(delta_weight), extra)
    # any order >= 0, as the named models take (the area factor at order 0, the convergence
    # checks' order 41): `System.averaged`'s 1..40 guards a user's system's cost
    values = S.resolve({}, need_slow=False)
    A = _averaged(S, order, tuple(sorted((k.name, v) for k, v in values.items())),
                  S._check_eps_order(eps_order))  # fmt: skip
    if A.substituted:  # the named models need alpha, eta (and delta, theta) as symbols
        names = sorted(s.name for s in A.substituted)
        raise RuntimeError(f"the attitude System could not keep {names} symbolic")
    return A


def in_named_symbols(expr: sp.Expr) -> sp.Expr:
    """An expanded System result in the named models' symbols: their J, and eps = 1 (terms
    that then coincide are summed as the Add is rebuilt, so it stays expanded)."""
    return expr.xreplace({SYSTEM_J: J, SMALL: sp.S.One})


def by_power_of_J(expr: sp.Expr, J: sp.Symbol = J) -> dict[int, sp.Expr]:
    """{k: c_k} of an expanded polynomial sum_k c_k J^k (each c_k a sum of monomials)."""
    groups: dict[int, list[sp.Expr]] = {}
    for term in sp.Add.make_args(expr):
        power, rest = 0, []
        for f in sp.Mul.make_args(term):
            base, e = f.as_base_exp()
            if base == J and e.is_Integer and e > 0:
                power += int(e)
            else:
                rest.append(f)
        coeff = sp.Mul(*rest)
        if coeff.has(J):
            raise ValueError(f"not a polynomial in J: {term}")
        groups.setdefault(power, []).append(coeff)
    return {k: sp.Add(*groups[k]) for k in sorted(groups)}


def averaged_by_power_of_J(A, expr: sp.Expr) -> sp.Expr:
    """<expr>(J) = sum_k J^k sum_i c_i g_ik, the parts c_i of expr free of the fast state
    (`Averaged.averaged_parts`) kept as factors of each power's coefficient g_ik."""
    values = [sp.sympify(e).xreplace({SMALL: sp.S.One}) for e in A.var_exprs]  # eps = 1
    by_power: dict[int, list[sp.Expr]] = {}
    for c, mean in A.averaged_parts(expr, values):
        for k, g in by_power_of_J(mean, SYSTEM_J).items():
            by_power.setdefault(k, []).append(c * g)
    return sp.Add(*[sp.Add(*by_power[k]) * J**k for k in sorted(by_power)])


def sail_ring(gg: bool, eps_order: int, delta_weight: Fraction):
    """The sail ring the named models' maps live in: none without the gravity gradient, delta,
    cos 2theta, sin 2theta with it, and the slow derivatives d_k, t_k with eps order K."""
    from .adiabatic import slow_ring
    from .series import SeriesRing

    return slow_ring(eps_order, delta_weight) if gg else SeriesRing()


def maps_in_sail_ring(order: int, gg: bool, delta_weight: Fraction, eps_order: int = 0):
    """(z_old(z), z_new(z_old), I_new(z_old)) of the attitude System, in the sail's variables
    and ring (`averaged.coordinate_maps`' form).

    The System's Birkhoff variable is z_sys = lam Phi + i phi / lam with lam = 2^(-1/4) (its
    linear map for omega0 = sqrt 2, equilibrium at the origin): z_sys = 2^(1/4) z with the
    sail's z = Phi / sqrt 2 + i phi, and I_sys = sqrt 2 I. A term c r^k z^m zb^n of a z map
    (r = 2^(1/4), the System's root variable; a sqrt 2 counts as r^2) is
    c 2^((k + m + n - 1)/4) z^m zb^n in the sail's variables, of the action map
    c 2^((k + m + n - 2)/4) z^m zb^n; the exponent is a multiple of 4 (the sail's coefficients
    are rational), which is checked."""
    from .adiabatic import derivative_params
    from .lie import GG_PARAM_MAP

    A = attitude_averaged(order, gg, delta_weight, eps_order)
    if A.core.q0 != 0 or A.core.p0 != 0 or A.core.beta != 0:
        raise AssertionError("internal: the attitude System's linear map moved")
    ring = sail_ring(gg, eps_order, Fraction(delta_weight))
    names = dict(GG_PARAM_MAP)
    names |= {slow_rate(("delta", "theta")[p[0] == "t"], int(p[1:])): p
              for p in derivative_params(eps_order)}  # fmt: skip
    # each System variable: ("root", j) for 2^(j/4), (sail name, its index), or None for 0
    slot: list[tuple[str, int] | None] = []
    for e in A.var_exprs:
        value = sp.sympify(e).xreplace({SMALL: sp.S.One})
        base, ex = value.as_base_exp()
        if base == 2 and ex.is_Rational and (4 * ex).is_Integer:  # 2^(j/4): j quarters
            slot.append(("root", int(4 * ex)))
        elif value in names:
            slot.append((names[value], ring.params.index(names[value])))
        elif value == 0:
            slot.append(None)
        else:
            raise AssertionError(f"internal: the attitude System's ring variable {value}")
    factors: dict[int, flint.fmpq] = {}  # 2^(power/4) for power a multiple of 4
    out = []
    for which, offset in ((0, 1), (1, 1), (2, 2)):
        series = A._map_series(which)
        if series.shift:
            raise AssertionError("internal: a Laurent map")
        terms: dict[tuple[int, ...], list] = {}
        for re_im in (0, 1):
            for comp in series.comps.values():
                for e, c in comp[re_im].to_dict().items():
                    key, power = _sail_exponents(e, slot, len(ring.params))
                    if key is None:
                        continue
                    power -= offset
                    if power % 4:
                        raise AssertionError(
                            "internal: an irrational coefficient in the sail's variables"
                        )
                    if power not in factors:
                        q = power // 4
                        factors[power] = flint.fmpq(2**q) if q >= 0 else flint.fmpq(1, 2**-q)
                    acc = terms.setdefault(key, [flint.fmpq(0), flint.fmpq(0)])
                    acc[re_im] += c * factors[power]
        out.append(ring.from_dict({k: (v[0], v[1]) for k, v in terms.items() if v[0] or v[1]}))
    return tuple(out)


def _sail_exponents(e: tuple, slot: list, n_params: int) -> tuple[tuple[int, ...] | None, int]:
    """(the sail ring's exponents, the power of 2^(1/4) before the map's own factor) of a
    System monomial e = (m, n, *exponents); None for a term of a variable of value 0."""
    m, n = int(e[0]), int(e[1])
    power = m + n
    exps = [0] * n_params
    for s, x in zip(slot, e[2:], strict=True):
        if not x:
            continue
        if s is None:
            return None, 0
        if s[0] == "root":
            power += int(x) * s[1]
        else:
            exps[s[1]] += int(x)
    return (m, n, *exps), power
