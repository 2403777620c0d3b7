"""Tables 2 and 3 of the paper recomputed from the derivation (ERRATA: constants)."""

import math

import pytest

from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants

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


@pytest.mark.parametrize("alpha_deg", sorted(TABLES))
def test_tables_2_3_to_1e12(alpha_deg):
    c = constants(SailParameters.from_degrees(alpha_deg)).as_dict()
    for row, printed in zip(ROWS, TABLES[alpha_deg], strict=True):
        assert c[row] == pytest.approx(printed, rel=1e-12, abs=0), row


def test_eps_is_c1_to_minus_half_and_time_unit_is_T_eps():
    c = constants(SailParameters.from_degrees(45))
    assert c.eps == pytest.approx(c.c1**-0.5, rel=1e-15)
    assert c.T_s == pytest.approx(math.sqrt((20000e3) ** 3 / 3.986004418e14), rel=1e-15)
    assert c.time_unit_s == pytest.approx(c.T_s * c.eps, rel=1e-15)


def test_printed_mu_misses_the_tables():
    """The text's mu = 3.986e14 misses the tables by ~1e-6 relative (ERRATA)."""
    c = constants(SailParameters.from_degrees(45, mu=3.986e14))
    assert abs(c.c1 / TABLES[45][0] - 1) > 5e-7


def test_unstable_sail_has_no_eps():
    c = constants(SailParameters.from_degrees(45, d=-5.0))
    assert not c.stable and c.k11 < 0 and math.isnan(c.eps)
    assert c.d_min_m > -5.0
