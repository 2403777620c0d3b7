"""Physical parameters of the sail (SI units) and their validation.

Defaults reproduce the paper's Tables 2-3 (see shared ERRATA): mu = 3.986004418e14 m^3/s^2,
R = 6378.1 km, the bus a uniform cube of side 1 m and mass m_b, L = 20000 km, d = 0,
lambda_0 = 0 and the Sun's mean motion 2 pi / 365.25 days.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

DAY_S = 86400.0
YEAR_S = 365.25 * DAY_S


class ParameterError(ValueError):
    """A physical or numerical parameter outside its allowed range."""

    def __init__(self, name: str, value: object, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        super().__init__(f"invalid {name} = {value!r}: must be {allowed}")


@dataclass(frozen=True)
class SailParameters:
    """A two-panel helio-stable sail on its orbit; every field in SI units (angles in rad)."""

    alpha: float = math.radians(45.0)  # aperture angle of each panel w.r.t. the plane nu = 0
    d: float = 0.0  # offset of the bus from the panels' centre of mass, sunward positive [m]
    eta: float = 0.8  # reflectance
    m_b: float = 100.0  # bus mass [kg]
    m_s: float = 3.6  # mass of both panels together [kg]
    w: float = 9.20  # panel width [m]
    h: float = 9.20  # panel height [m]
    # bus inertia about zeta [kg m^2]; None: a uniform cube of side bus_side and mass m_b
    I_zeta_b: float | None = None
    p_SR: float = 4.56e-6  # solar radiation pressure at 1 AU [N/m^2]
    mu: float = 3.986004418e14  # Earth's gravitational parameter [m^3/s^2]
    J2: float = 1.082e-3
    R: float = 6378.1e3  # Earth's radius [m]
    L: float = 20000e3  # length unit of the adimensionalisation [m]
    lambda0: float = 0.0  # initial Sun longitude [rad]
    n_sun: float = 2.0 * math.pi / YEAR_S  # Sun's mean motion [rad/s]
    bus_side: float = 1.0  # side of the cubic bus [m] (its inertia when I_zeta_b is None)

    def __post_init__(self) -> None:
        if self.I_zeta_b is None and _is_real(self.m_b) and _is_real(self.bus_side):
            object.__setattr__(self, "I_zeta_b", cube_inertia(self.m_b, self.bus_side))
        for f in fields(self):
            value = getattr(self, f.name)
            if not _is_real(value):
                raise ParameterError(f.name, value, "a real number")
            if not math.isfinite(value):
                raise ParameterError(f.name, value, "a finite number")
        _open_interval(self, "eta", 0.0, 1.0, "in (0, 1)")
        _open_interval(self, "alpha", 0.0, math.pi / 2, "in (0, pi/2) rad, i.e. (0, 90) deg")
        for name in ("m_b", "m_s", "w", "h", "I_zeta_b", "p_SR", "mu", "R", "L", "bus_side"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(name, getattr(self, name), "positive")
        if self.J2 < 0.0:
            raise ParameterError("J2", self.J2, "non-negative")
        if self.n_sun < 0.0:
            raise ParameterError("n_sun", self.n_sun, "non-negative")

    @classmethod
    def from_degrees(cls, alpha_deg: float, **kwargs: float) -> SailParameters:
        """Build from an aperture in degrees, with a clear error for a bad angle."""
        if isinstance(alpha_deg, bool) or not isinstance(alpha_deg, int | float):
            raise ParameterError("alpha", alpha_deg, "a real number of degrees in (0, 90)")
        if not math.isfinite(alpha_deg) or not 0.0 < alpha_deg < 90.0:
            raise ParameterError("alpha", alpha_deg, "in (0, 90) deg")
        return cls(alpha=math.radians(alpha_deg), **kwargs)

    @property
    def A_s(self) -> float:
        """Area of one panel [m^2]."""
        return self.w * self.h

    @property
    def alpha_deg(self) -> float:
        return math.degrees(self.alpha)

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def _open_interval(p: SailParameters, name: str, lo: float, hi: float, allowed: str) -> None:
    value = getattr(p, name)
    if not lo < value < hi:
        raise ParameterError(name, value, allowed)


def cube_inertia(mass: float, side: float) -> float:
    """Inertia of a uniform cube about an axis through its centre: m s^2 / 6."""
    return mass * side**2 / 6.0


def _is_real(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float)
