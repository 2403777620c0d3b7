import math

import pytest

from lieavg.symbolic.parameters import ParameterError, SailParameters


def test_defaults_are_the_paper_and_errata():
    p = SailParameters()
    assert p.mu == 3.986004418e14 and p.R == 6378.1e3 and p.L == 20000e3
    assert p.I_zeta_b == pytest.approx(100.0 / 6.0)
    assert p.A_s == pytest.approx(84.64)
    assert p.d == 0.0 and p.lambda0 == 0.0
    assert p.n_sun == pytest.approx(2 * math.pi / (365.25 * 86400))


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
    assert SailParameters.from_degrees(45).alpha == pytest.approx(math.pi / 4)


def test_frozen():
    with pytest.raises(AttributeError):
        SailParameters().eta = 0.5
