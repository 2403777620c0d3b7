"""Small, exact trigonometric utilities used by the derivation and the series conversions."""

from __future__ import annotations

import sympy as sp
from sympy.simplify.fu import TR8


def product_to_sum(expr: sp.Expr) -> sp.Expr:
    """Linearise products and powers of sines and cosines into sums of harmonics.

    One pass of TR8 can leave powers of sines behind, so it is repeated to a fixed point.
    """
    current = sp.expand(expr)
    for _ in range(50):
        nxt = sp.expand(TR8(current))
        if nxt == current:
            return current
        current = nxt
    raise RuntimeError("product_to_sum did not reach a fixed point")


def fourier_coefficients(expr: sp.Expr, angle: sp.Symbol) -> dict[tuple[str, int], sp.Expr]:
    """Exact coefficients of a trigonometric polynomial in ``angle``.

    Returns {("c", k): a_k, ("s", k): b_k} with expr = sum_k a_k cos(k angle) + b_k sin(k angle).
    Raises ValueError if ``expr`` is not such a polynomial (e.g. contains ``angle`` otherwise).
    """
    z = sp.Symbol("_z_fourier")
    s, c = sp.sin(angle), sp.cos(angle)
    # expand_trig leaves only powers of sin(angle), cos(angle); read them off as a polynomial.
    poly = sp.Poly(sp.expand(sp.expand_trig(sp.expand(expr))), s, c)
    poly_terms: dict[int, sp.Expr] = {}
    for (i, j), coeff in poly.terms():
        if coeff.has(angle):
            raise ValueError(f"{expr} is not a trigonometric polynomial in {angle}")
        monomial = sp.expand(((z - 1 / z) / (2 * sp.I)) ** i * ((z + 1 / z) / 2) ** j)
        for term in sp.Add.make_args(monomial):
            num, power = term.as_coeff_exponent(z)
            poly_terms[int(power)] = poly_terms.get(int(power), 0) + coeff * num
    out: dict[tuple[str, int], sp.Expr] = {}
    for k in sorted({abs(p) for p in poly_terms}):
        plus, minus = poly_terms.get(k, 0), poly_terms.get(-k, 0)
        if k == 0:
            a = sp.simplify(sp.expand_complex(plus))
            if a != 0:
                out[("c", 0)] = a
            continue
        a = sp.simplify(sp.expand_complex(plus + minus))
        b = sp.simplify(sp.expand_complex(sp.I * (plus - minus)))
        if a != 0:
            out[("c", k)] = a
        if b != 0:
            out[("s", k)] = b
    return out


# functions whose evaluation sympy's evalf tracks to the precision asked
_TRACKED = (sp.sin, sp.cos, sp.tan, sp.exp, sp.log, sp.atan, sp.atan2)


def _nonzero_somewhere(expr: sp.Expr) -> bool:
    """True when expr is nonzero at one rational point, which proves it is not identically
    zero: evalf(strict) gives 30 correct digits of the value there or raises. Only for sums,
    products and powers of the functions evalf tracks; False says nothing."""
    if any(not isinstance(f, _TRACKED) for f in expr.atoms(sp.Function)):
        return False
    names = sorted(expr.free_symbols, key=str)
    point = {s: sp.Rational(k + 3, k + 7) for k, s in enumerate(names)}
    try:
        value = sp.N(expr, 30, subs=point, strict=True)
    except Exception:  # PrecisionExhausted (a zero there), a pole, a point off the domain
        return False
    return bool(value.is_number and value.is_finite and value != 0)


def is_zero(expr: sp.Expr) -> bool:
    """Exact test that a trigonometric expression vanishes identically (a value proved nonzero
    at one point answers False at once; identities go through the exact simplification)."""
    if expr == 0:
        return True
    if _nonzero_somewhere(expr):
        return False
    return sp.simplify(product_to_sum(sp.expand_trig(expr))) == 0
