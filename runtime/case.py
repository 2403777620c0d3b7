"""A case: the sail, its environment and the initial orbit, from a TOML file or from keywords.

Schema (docs/api.md): a ``[sail]`` table with every `SailParameters` field by name in SI units,
except ``alpha`` (given as ``alpha_deg``) and ``lambda0`` (in ``[orbit]``); an ``[orbit]`` table
with ``a_km``, ``e``, ``omega_deg``, ``nu_deg`` and ``lambda0_deg``. A missing table or key takes
the paper's value; an unknown one is an error. Validation happens on construction, so a `Case`
that exists is one the models can integrate; each error names its field (``sail.d``,
``orbit.e``) on one line.
"""

from __future__ import annotations

import functools
import math
import sys
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from lieavg.symbolic.parameters import ParameterError, SailParameters, cube_inertia

# [sail] keys: SailParameters' fields, alpha in degrees, lambda0 moved to [orbit]
SAIL_KEYS = ("alpha_deg",) + tuple(
    f.name for f in fields(SailParameters) if f.name not in ("alpha", "lambda0")
)
HILL_RADIUS_KM = 1.5e6  # beyond it the Sun, not the Earth, holds the sail
MAX_MAGNITUDE = 1e30  # of any [sail] value: the constants' products of up to ten stay finite
WEAK_SEPARATION_EPS = 0.1  # above this eps, warn: the attitude is not much faster than the orbit

SAIL_DOC = {
    "alpha_deg": "aperture angle of each panel [deg], in (0, 90)",
    "d": "offset of the bus from the panels' centre of mass, sunward positive [m]",
    "eta": "reflectance, in (0, 1)",
    "m_b": "bus mass [kg]",
    "m_s": "mass of both panels together [kg]",
    "w": "panel width [m]",
    "h": "panel height [m]",
    "I_zeta_b": "bus inertia about zeta [kg m^2]; default: a uniform cube of side bus_side",
    "p_SR": "solar radiation pressure at 1 AU [N/m^2]",
    "mu": "Earth's gravitational parameter [m^3/s^2]",
    "J2": "Earth's J2",
    "R": "Earth's radius [m]",
    "L": "length unit of the adimensional model [m]",
    "n_sun": "Sun's mean motion [rad/s]",
    "bus_side": "side of the cubic bus [m] (sets I_zeta_b when that is not given)",
}
ORBIT_DOC = {
    "a_km": "initial osculating semi-major axis [km]",
    "e": "initial eccentricity, in [0, 1)",
    "omega_deg": "argument of perigee from the x axis [deg]",
    "nu_deg": "initial true anomaly [deg] (0: start at perigee)",
    "lambda0_deg": "Sun longitude at t = 0 [deg]",
}


class CaseError(ParameterError):
    """A case that cannot be run: names the field (``sail.m_b``, ``orbit.e``) and the rule."""

    def __init__(self, name: str, value: object, allowed: str):
        super().__init__(name, value, allowed)


@dataclass(frozen=True)
class Orbit:
    """The initial osculating Keplerian orbit (planar) and the Sun's longitude at t = 0."""

    a_km: float = 9000.0
    e: float = 0.25
    omega_deg: float = 0.0
    nu_deg: float = 0.0
    lambda0_deg: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            _check_real(f"orbit.{f.name}", getattr(self, f.name))
        if not self.a_km > 0:
            raise CaseError("orbit.a_km", self.a_km, "positive (an orbit that closes has a > 0)")
        if not 0 <= self.e < 1:
            raise CaseError("orbit.e", self.e, "in [0, 1): e >= 1 is an orbit that does not close")
        if not self.a_km * (1 + self.e) <= HILL_RADIUS_KM:
            raise CaseError("orbit.a_km", self.a_km, f"such that the apogee a (1 + e) is inside "
                            f"the Earth's Hill sphere ({HILL_RADIUS_KM:g} km), where the "
                            "Earth-centred model holds")  # fmt: skip

    def state(self, L: float) -> np.ndarray:
        """(x, y, vx, vy) of the orbit at the true anomaly nu, in units of L with mu = 1."""
        a = self.a_km * 1e3 / L
        p = a * (1 - self.e**2)
        nu = math.radians(self.nu_deg)
        th = math.radians(self.omega_deg) + nu
        r = p / (1 + self.e * math.cos(nu))
        vr, vt = (
            math.sqrt(1 / p) * self.e * math.sin(nu),
            math.sqrt(1 / p) * (1 + self.e * math.cos(nu)),
        )
        c, s = math.cos(th), math.sin(th)
        return np.array([r * c, r * s, vr * c - vt * s, vr * s + vt * c])


@dataclass(frozen=True)
class Case:
    """A sail on its orbit. Build with `Case.from_toml`, `Case.from_dict` or keywords
    (`Case.from_keywords(alpha_deg=40, m_b=50, a_km=12000)`); `paper()` is the paper's case."""

    sail: SailParameters
    orbit: Orbit
    # I_zeta_b given, not the cube of mass m_b: how replace() treats it, not a physical value
    inertia_given: bool = field(default=False, compare=False)
    alpha_deg: float | None = None  # the aperture as given (degrees(radians(x)) may not be x)

    def __post_init__(self) -> None:
        if self.alpha_deg is None:  # built from a SailParameters: its alpha is the truth
            object.__setattr__(self, "alpha_deg", self.sail.alpha_deg)
        elif math.radians(self.alpha_deg) != self.sail.alpha:
            raise ValueError("Case: alpha_deg and sail.alpha disagree")
        if self.sail.I_zeta_b != cube_inertia(self.sail.m_b, self.sail.bus_side):
            object.__setattr__(self, "inertia_given", True)  # not the cube's: keep it
        if self.sail.lambda0 != math.radians(self.orbit.lambda0_deg):
            raise ValueError("Case: sail.lambda0 must come from orbit.lambda0_deg")
        perigee = self.orbit.a_km * 1e3 * (1 - self.orbit.e)
        if not perigee > self.sail.R:
            raise CaseError(
                "orbit.a_km", self.orbit.a_km,
                f"such that the perigee a (1 - e) = {perigee / 1e3:.6g} km is above the Earth's "
                f"surface (R = {self.sail.R / 1e3:.6g} km)",
            )  # fmt: skip
        c = self.constants()
        bad = [k for k, v in c.as_dict().items() if isinstance(v, float) and not math.isfinite(v)]
        if c.stable and bad:
            raise CaseError("sail", "(values)", f"a sail whose derived constants are finite "
                            f"({', '.join(bad)} are not)")  # fmt: skip
        if not c.stable:
            raise CaseError(
                "sail.d", self.sail.d,
                f"above d_min = {c.d_min_m:.6g} m: at or below it k11 <= 0 and the Sun-pointing "
                "equilibrium is not stable",
            )  # fmt: skip

    # --- construction ------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict) -> Case:
        """From a mapping shaped like the TOML file ({"sail": {...}, "orbit": {...}})."""
        if not isinstance(data, dict):
            raise CaseError("case", type(data).__name__, "a table with [sail] and [orbit]")
        unknown = set(data) - {"sail", "orbit"}
        if unknown:
            raise CaseError(sorted(unknown)[0], "(table)", "one of the tables [sail], [orbit]")
        sail, orbit = data.get("sail", {}), data.get("orbit", {})
        for table, value in (("sail", sail), ("orbit", orbit)):
            if not isinstance(value, dict):
                raise CaseError(table, value, "a table")
        _no_unknown("sail", sail, SAIL_KEYS)
        _no_unknown("orbit", orbit, tuple(ORBIT_DOC))
        return cls._build(dict(sail), dict(orbit))

    @classmethod
    def from_keywords(cls, **kw: float) -> Case:
        """Any [sail] or [orbit] key by name: ``Case.from_keywords(alpha_deg=40, e=0.1)``."""
        sail = {k: v for k, v in kw.items() if k in SAIL_KEYS}
        orbit = {k: v for k, v in kw.items() if k in ORBIT_DOC}
        unknown = set(kw) - set(sail) - set(orbit)
        if unknown:
            name = sorted(unknown)[0]
            raise CaseError(name, kw[name], f"a [sail] or [orbit] key ({_keys_text()})")
        return cls._build(sail, orbit)

    @classmethod
    def from_toml_text(cls, text: str, source: str = "case") -> Case:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise CaseError(source, "(file)", f"valid TOML ({exc})") from None
        return cls.from_dict(data)

    @classmethod
    def from_toml(cls, path: str | Path) -> Case:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise CaseError("--case", str(path), f"a readable UTF-8 TOML file ({exc})") from None
        return cls.from_toml_text(text, str(path))

    @classmethod
    def _build(cls, sail: dict, orbit: dict) -> Case:
        for k, v in sail.items():
            _check_real(f"sail.{k}", v)
            if abs(v) > MAX_MAGNITUDE:
                raise CaseError(f"sail.{k}", v, f"at most {MAX_MAGNITUDE:g} in magnitude (larger "
                                "values overflow the derived constants)")  # fmt: skip
        alpha_deg = sail.pop("alpha_deg", 45.0)
        if not 0 < alpha_deg < 90:
            raise CaseError("sail.alpha_deg", alpha_deg, "in (0, 90) deg")
        orb = Orbit(**orbit)
        try:
            p = SailParameters(alpha=math.radians(alpha_deg), lambda0=math.radians(orb.lambda0_deg),
                               **sail)  # fmt: skip
        except ParameterError as exc:
            raise CaseError(f"sail.{exc.name}", exc.value, exc.allowed) from None
        return cls(sail=p, orbit=orb, inertia_given="I_zeta_b" in sail, alpha_deg=float(alpha_deg))

    def replace(self, **kw: float) -> Case:
        """A copy with some [sail] or [orbit] keys changed (the bus inertia follows m_b and
        bus_side unless it was given)."""
        sail, orbit = self._given()
        for k, v in kw.items():
            if k in SAIL_KEYS:
                sail[k] = v
            elif k in ORBIT_DOC:
                orbit[k] = v
            else:
                raise CaseError(k, v, f"a [sail] or [orbit] key ({_keys_text()})")
        return self._build(sail, orbit)

    def _given(self) -> tuple[dict, dict]:
        d = self.to_dict()
        sail, orbit = d["sail"], d["orbit"]
        if not self.inertia_given:
            del sail["I_zeta_b"]
        return sail, orbit

    # --- output ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Every field, SI (angles in degrees where the key says so): {"sail", "orbit"}."""
        p = self.sail
        sail = {"alpha_deg": self.alpha_deg} | {
            k: float(getattr(p, k)) for k in SAIL_KEYS if k != "alpha_deg"
        }
        orbit = {f.name: float(getattr(self.orbit, f.name)) for f in fields(self.orbit)}
        return {"sail": sail, "orbit": orbit}

    def to_toml(self, comments: bool = True) -> str:
        """The case as TOML that `from_toml_text` reads back to the same case."""
        lines = []
        for table, doc in (("sail", SAIL_DOC), ("orbit", ORBIT_DOC)):
            lines.append(f"[{table}]")
            for k, v in self.to_dict()[table].items():
                text = f"{k} = {v!r}"
                if k == "I_zeta_b" and not self.inertia_given:
                    text = "# " + text  # follows m_b and bus_side
                lines.append(f"{text:<28} # {doc[k]}" if comments else text)
            lines.append("")
        return "\n".join(lines)

    # --- derived -----------------------------------------------------------------------------
    def constants(self):
        """The derived constants (Tables 2-3) of this sail."""
        from lieavg.symbolic.scaling import constants

        return constants(self.sail)

    def orbit_state(self) -> np.ndarray:
        """(x, y, vx, vy) of the initial orbit, adimensional (mu = 1, length L)."""
        return self.orbit.state(self.sail.L)

    def check_attitude(self, phi0: float) -> None:
        """Region G: both panels lit, |phi0| < alpha (the full_g and averaged models)."""
        if not abs(phi0) < self.sail.alpha:
            raise CaseError(
                "phi0", phi0, f"inside region G: |phi0| < alpha = {self.sail.alpha:.6g} rad"
            )

    def warnings(self) -> list[str]:
        """What a user should know before trusting the averaged models on this case."""
        eps = self.constants().eps
        if eps > WEAK_SEPARATION_EPS:
            return [
                f"weak fast-slow separation: eps = {eps:.3g} > {WEAK_SEPARATION_EPS}: the attitude "
                "oscillates only ~1/eps times per orbit time unit, and the averaged models drop "
                "O(eps) oscillations of the orbit, so expect them to drift from the full system"
            ]
        return []

    def warn(self, stream=None) -> None:
        for w in self.warnings():
            print(f"lieavg: warning: {w}", file=stream or sys.stderr)


def _check_real(name: str, value: object) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise CaseError(name, value, "a real number")
    if not math.isfinite(value):
        raise CaseError(name, value, "a finite number")


def _no_unknown(table: str, values: dict, allowed: tuple[str, ...]) -> None:
    unknown = sorted(set(values) - set(allowed))
    if unknown:
        raise CaseError(f"{table}.{unknown[0]}", values[unknown[0]],
                        f"a known [{table}] key ({', '.join(allowed)})")  # fmt: skip


def _keys_text() -> str:
    return ", ".join(SAIL_KEYS + tuple(ORBIT_DOC))


@functools.cache
def paper() -> Case:
    """The paper's case (§4.2): every default."""
    return Case.from_dict({})


def template() -> str:
    """The paper's case as a commented TOML file (`lieavg case --template`)."""
    head = (
        "# lieavg case: the sail, its environment and the initial orbit (SI units).\n"
        "# Every key is optional (a missing one takes the paper's value shown here); an\n"
        "# unknown key is an error. Check a file with: lieavg case --check FILE\n"
    )
    return head + paper().to_toml()
