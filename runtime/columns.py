"""The names, units and descriptions of every column a sail run outputs: the one table that
the result tables (`tables`), the CSV, JSON and netCDF files and docs/outputs.md read.

Units are CF/UDUNITS strings ("m s-1", "rad", "1"): what netCDF readers, xarray and
pint-xarray parse without another dependency. Every value is converted from the model's
adimensional units (length L, fast time T eps, slow time T) to SI when the table is built,
so one time unit, the second, holds in all outputs; the slow time tau = t / T is a column too.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Column:
    name: str
    unit: str
    description: str
    scale: str  # what converts the model's value to `unit`: a `model_scales` key, or "1"


COLUMNS: dict[str, Column] = {c.name: c for c in (
    Column("t", "s", "time since the start of the run", "time"),
    Column("tau", "1", "slow time t / T, T = sqrt(L^3 / mu) (the averaged models' time)", "1"),
    Column("phi", "rad", "attitude angle phi = varphi - lam, from the Sun direction", "1"),
    Column("Phi", "rad s-1", "attitude rate d phi / dt", "rate"),
    Column("x", "m", "position, x component (inertial, Earth-centred)", "length"),
    Column("y", "m", "position, y component", "length"),
    Column("vx", "m s-1", "velocity, x component", "velocity"),
    Column("vy", "m s-1", "velocity, y component", "velocity"),
    Column("lam", "rad", "Sun direction angle lam, u = (cos lam, sin lam)", "1"),
    Column("Phibar_integral", "s", "time integral of Phibar since the start", "time"),
    Column("a_u_integral", "s", "time integral of the SRP factor a_u since the start", "time"),
    Column("a_perp_integral", "s", "time integral of the SRP factor a_perp since the start",
           "time"),
    Column("Phibar", "1", "Poincare action (2 phi^2 + Phi^2) / (2 sqrt 2) in the model's "
           "fast-time units (Eq. 26)", "1"),
    Column("a_u", "1", "SRP factor along the sun line (A_eff* = -<a_u>)", "1"),
    Column("a_perp", "1", "SRP factor normal to the sun line (A_perp* = <a_perp>)", "1"),
    Column("a", "m", "osculating semi-major axis", "length"),
    Column("e", "1", "osculating eccentricity", "1"),
    Column("gamma", "rad", "osculating longitude of pericentre omega + Omega", "1"),
)}  # fmt: skip

TABLES = {
    "records": "one row per crossing of Sigma (x = 0, y < 0), the paper's Poincare section",
    "samples": "one row per requested output time (t_eval), by the integrator's dense output",
}


def model_scales(constants, sail, time_unit: float) -> dict[str, float]:
    """Factors from the model's adimensional values to SI. ``time_unit`` [s] is the model's:
    the full models run in the fast time (unit T eps), the averaged ones in the slow time
    (unit T); velocities are d/dtau, tau = t / T, in both."""
    return {"1": 1.0, "time": time_unit, "rate": 1.0 / constants.time_unit_s,
            "length": sail.L, "velocity": sail.L / constants.T_s}  # fmt: skip


def quadrature_column(name: str) -> str:
    """The column of a quadrature's running integral."""
    return f"{name}_integral"
