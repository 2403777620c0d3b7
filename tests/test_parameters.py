import math

import pytest
from bounds import agree_rel, gamma

from lieavg.symbolic.parameters import ParameterError, SailParameters


def test_defaults_are_the_paper_and_errata():
    p = SailParameters()
    assert p.mu == 3.986004418e14 and p.R == 6378.1e3 and p.L == 20000e3
    # each side a few roundings of exact (or once-rounded) decimal numbers: the two differ by at
    # most gamma_n with n the roundings on both sides together
    b = gamma(3)  # 100 * 1 / 6 (2 roundings) vs 100 / 6 (1)
    agree_rel(p.I_zeta_b, 100.0 / 6.0, 2 * b, bound=b, label="I_zeta_b", why="gamma_3: 3 roundings")
    b = gamma(4)  # w, h rounded, their product (3) vs the literal 84.64 (1)
    agree_rel(p.A_s, 84.64, 2 * b, bound=b, label="A_s = w h", why="gamma_4: 4 roundings")
    assert p.d == 0.0 and p.lambda0 == 0.0
    b = gamma(6)  # 2 pi / (365.25 * 86400) on both sides: 2 pi (1) + product + quotient, twice
    agree_rel(
        p.n_sun,
        2 * math.pi / (365.25 * 86400),
        2 * b,
        bound=b,
        label="n_sun",
        why="gamma_6: 6 roundings",
    )


@pytest.mark.parametrize(
    ("field", "value", "fragment"),
    [
        ("eta", 1.5, "(0, 1)"),
        ("eta", 0.0, "(0, 1)"),
        ("alpha", math.radians(95), "(0, pi/2)"),
        ("alpha", 0.0, "(0, pi/2)"),
        ("m_b", -1.0, "positive"),
        ("m_s", 0.0, "positive"),
        ("w", -9.2, "positive"),
        ("L", 0.0, "positive"),
        ("d", math.nan, "finite"),
        ("eta", math.inf, "finite"),
        ("eta", "0.8", "real number"),
    ],
)
def test_invalid_values_name_parameter_value_and_range(field, value, fragment):
    with pytest.raises(ParameterError) as exc:
        SailParameters(**{field: value})
    msg = str(exc.value)
    assert field in msg and repr(value) in msg and fragment in msg


def test_from_degrees_rejects_out_of_range():
    with pytest.raises(ParameterError, match=r"alpha.*95.*\(0, 90\)"):
        SailParameters.from_degrees(95)
    b = gamma(4)  # radians(45): pi rounded, 45 pi / 180 (2) vs pi / 4 (exact after pi)
    agree_rel(
        SailParameters.from_degrees(45).alpha,
        math.pi / 4,
        2 * b,
        bound=b,
        label="radians(45)",
        why="gamma_4: 4 roundings",
    )


def test_frozen():
    with pytest.raises(AttributeError):
        SailParameters().eta = 0.5
