"""Tables 2 and 3 of the paper recomputed from the derivation (ERRATA: constants)."""

import math

import pytest
from bounds import U, agree_rel, rounding_K

from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import PHYSICAL_SYMBOLS, constants, physical_values, symbolic_constants

# The paper's Tables 2-3 (rows c1, c2, c3, c4, eps, time unit [s]), d = 0 m.
TABLES = {
    35: (4.133317062536305e2, 2.014647115843597e0, 1.650597476175750e-4,
         3.738547970136426e-6, 4.918703449585804e-2, 2.203569462524180e2),
    40: (5.747509656406245e2, 1.923989341570575e0, 1.650597476175750e-4,
         3.738547970136426e-6, 4.171191657263433e-2, 1.868685651104933e2),
    45: (7.624959636935995e2, 1.811184377377631e0, 1.650597476175750e-4,
         3.738547970136426e-6, 3.621439426788271e-2, 1.622397734086550e2),
    60: (1.366246396170031e3, 1.297157388066479e0, 1.650597476175750e-4,
         3.738547970136426e-6, 2.705424915355282e-2, 1.212025036217823e2),
}  # fmt: skip
ROWS = ("c1", "c2", "c3", "c4", "eps", "time_unit_s")
SAFETY = 4.0  # over first-order bounds (their second-order terms are ~K u times smaller)


def formula_rel_bound(p: SailParameters, row: str) -> float:
    """First-order relative rounding bound u K / |v| of one evaluation of the constant's formula."""
    sub = dict(zip(PHYSICAL_SYMBOLS, physical_values(p), strict=True))
    v, k = rounding_K(symbolic_constants()[row], sub)
    return U * k / abs(v)


def printed_half_ulp(printed: float, digits: int = 16) -> float:
    """Relative half-unit of the last of ``digits`` significant printed digits."""
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(printed))) - digits + 1) / abs(printed)


def printed_bound(p: SailParameters, row: str, printed: float) -> float:
    """The printed value's half-ulp + the rounding of our evaluation and of the paper's."""
    return printed_half_ulp(printed) + 2 * formula_rel_bound(p, row)


@pytest.mark.parametrize("alpha_deg", sorted(TABLES))
def test_tables_2_3_to_printed_digits(alpha_deg):
    p = SailParameters.from_degrees(alpha_deg)
    c = constants(p).as_dict()
    for row, printed in zip(ROWS, TABLES[alpha_deg], strict=True):
        b = printed_bound(p, row, printed)
        agree_rel(
            c[row],
            printed,
            SAFETY * b,
            bound=b,
            label=f"{row} vs Table 2-3",
            why="printed digits' half-ulp + 2x formula rounding",
        )


def test_eps_is_c1_to_minus_half_and_time_unit_is_T_eps():
    p = SailParameters.from_degrees(45)
    c = constants(p)
    # each side is its formula's rounding away from the exact value; c1**-0.5 adds 2 roundings
    # (pow) to c1's relative error times 1/2, T_s * eps one to theirs
    b_c1, b_eps, b_T = (formula_rel_bound(p, r) for r in ("c1", "eps", "T_s"))
    b = b_eps + 0.5 * b_c1 + 2 * U
    agree_rel(
        c.eps,
        c.c1**-0.5,
        SAFETY * b,
        bound=b,
        label="eps vs c1^-1/2",
        why="both formulas' rounding",
    )
    b = b_T + 5 * U  # sqrt(L^3 / mu) from the two literals: 2 + 1 + 1 roundings, 1/2 of 3+1
    agree_rel(
        c.T_s,
        math.sqrt((20000e3) ** 3 / 3.986004418e14),
        SAFETY * b,
        bound=b,
        label="T_s vs sqrt(L^3/mu)",
        why="both formulas' rounding",
    )
    b = formula_rel_bound(p, "time_unit_s") + b_T + b_eps + U
    agree_rel(
        c.time_unit_s,
        c.T_s * c.eps,
        SAFETY * b,
        bound=b,
        label="time unit vs T eps",
        why="both formulas' rounding",
    )


def test_printed_mu_misses_the_tables():
    """The text's mu = 3.986e14 misses the tables by ~1e-6 relative (ERRATA)."""
    c = constants(SailParameters.from_degrees(45, mu=3.986e14))
    assert abs(c.c1 / TABLES[45][0] - 1) > 5e-7


def test_unstable_sail_has_no_eps():
    c = constants(SailParameters.from_degrees(45, d=-5.0))
    assert not c.stable and c.k11 < 0 and math.isnan(c.eps)
    assert c.d_min_m > -5.0
