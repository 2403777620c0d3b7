"""Worked fast-slow systems, each a `lieavg.System` (docs/systems.md).

- `pendulum`: the plain pendulum, H = p^2 / (2 m l^2) + m g l (1 - cos q); its frequency is
  known in closed form, omega = pi omega0 / (2 K(sin^2(q_max / 2))).
- `variable_inertia`: a rotor whose inertia grows with its angle, H = p^2 / (2 I0 (1 + kappa
  q^2)) + kspring q^2 / 2 (the kinetic energy depends on q), driving a slow heat-like variable
  E' = eps p^2 / I0 (a dissipated power proportional to the fast kinetic energy).
- `forced_pendulum`: the pendulum driven near its frequency, H = p^2/2 + (1 - cos q) +
  eps q cos M with M' = Omega (a periodic forcing): the forcing captures it into the 1:1
  resonance, where its mean action librates (the resonant normal form, docs/averaging.md).
"""

from __future__ import annotations

import sympy as sp

from lieavg.runtime.system_run import System


def pendulum(m: float = 1.0, g: float = 9.81, l: float = 1.0) -> System:  # noqa: E741
    """The plain pendulum (no slow states); parameters m, g, l kept symbolic."""
    q, p = sp.symbols("q p", real=True)
    ms, gs, ls = sp.symbols("m g l", positive=True)
    H = p**2 / (2 * ms * ls**2) + ms * gs * ls * (1 - sp.cos(q))
    return System(fast=(q, p), hamiltonian=H, parameters={ms: m, gs: g, ls: l},
                  name="pendulum")  # fmt: skip


def variable_inertia(I0: float = 1.0, kappa: float = 0.5, kspring: float = 1.0,
                     eps: float = 1e-3) -> System:  # fmt: skip
    """The rotor with inertia I0 (1 + kappa q^2) in a spring kspring, and the slow
    E' = eps p^2 / I0."""
    q, p, E = sp.symbols("q p E", real=True)
    I0s, ks, kappas = sp.symbols("I0 kspring kappa", positive=True)
    epss = sp.Symbol("eps", positive=True)
    H = p**2 / (2 * I0s * (1 + kappas * q**2)) + ks * q**2 / 2
    return System(fast=(q, p), hamiltonian=H, slow=(E,), slow_rhs=(epss * p**2 / I0s,),
                  parameters={I0s: I0, kappas: kappa, ks: kspring, epss: eps},
                  name="variable_inertia")  # fmt: skip


def forced_pendulum(eps: float = 1e-3, omega: float = 0.95) -> System:
    """The unit pendulum forced at Omega: H = p^2/2 + (1 - cos q) + eps q cos M, M' = Omega,
    eps the perturbation (weight 1)."""
    q, p, M = sp.symbols("q p M", real=True)
    epss, Om = sp.symbols("eps Omega", positive=True)
    H = p**2 / 2 + (1 - sp.cos(q)) + epss * q * sp.cos(M)
    return System(fast=(q, p), hamiltonian=H, parameters={epss: eps, Om: omega},
                  forcing=(M, Om), perturbation={epss: 1}, name="forced_pendulum")  # fmt: skip


def sail_attitude(alpha_deg: float = 45.0, eta: float = 0.9, gravity_gradient: bool = False,
                  delta: float | None = None, theta: float = 0.0) -> System:  # fmt: skip
    """The sail's attitude in region G with the orbit frozen, as a System: H = Phi^2 / 2 +
    V(phi) in the fast time (`model.fast_hamiltonian_g`), alpha and eta kept symbolic (they
    enter the SRP factors, not H). Without the gravity gradient V = -cos(2 phi) / 2; with it,
    V gains -(delta / 2) cos(2 theta - 2 phi), delta and theta parameters (default delta:
    the paper's eps^2 c2 at r = 1) and delta the perturbation (weight 1), so the shifted
    equilibrium and frequency come out of the normalization. Its normal form and averaged SRP
    factors are the ones `lieavg.symbolic.averaged` derives by the sail's own route
    (tests/test_system_sail.py checks them against each other)."""
    import math

    from lieavg.symbolic import model
    from lieavg.symbolic.symbols import Phi, alpha, phi
    from lieavg.symbolic.symbols import delta as delta_symbol
    from lieavg.symbolic.symbols import eta as eta_symbol
    from lieavg.symbolic.symbols import theta as theta_symbol

    H = model.fast_hamiltonian_g()
    parameters = {alpha: math.radians(alpha_deg), eta_symbol: eta}
    if not gravity_gradient:
        return System(fast=(phi, Phi), hamiltonian=H.subs(delta_symbol, 0),
                      parameters=parameters, name="sail_attitude")  # fmt: skip
    if delta is None:
        from lieavg.runtime.case import paper

        c = paper().constants()
        delta = c.eps**2 * c.c2
    parameters |= {delta_symbol: float(delta), theta_symbol: float(theta)}
    return System(fast=(phi, Phi), hamiltonian=H, parameters=parameters,
                  perturbation=delta_symbol, name="sail_attitude_gg")  # fmt: skip


def sail(case=None, gravity_gradient: bool = False) -> System:
    """The paper's sail as one System: the attitude (phi, Phi) fast, the orbit (x, y, vx, vy)
    and the Sun's longitude lam slow, in the fast time t (`model.full_g`: the same
    equations, built through the general path). ``case``: a `lieavg.Case` (default: the
    paper's sail and orbit); its constants are the parameters' defaults, and alpha, eta stay
    symbolic in the averaged model.

    With ``gravity_gradient``, H gains -(delta / 2) cos(2 theta - 2 phi) with delta = eps^2 c2
    / r^3 and theta = atan2(y, x) - lam of the orbit state. The torque moves the attitude's
    equilibrium off phi = 0 by an amount with no closed form; c2 is the perturbation (weight
    1, as the sail's own route weighs delta), so the normalization carries that shift. The
    drift that an eps order > 0 follows is gravity and J2 alone (`model.orbit_drift`, the
    SRP acceleration, c4 ~ 4e-6 of it, left out), as in `symbolic.adiabatic`."""
    from lieavg.runtime.case import paper
    from lieavg.runtime.experiment import model_parameters
    from lieavg.symbolic import model
    from lieavg.symbolic.symbols import Phi, c2, delta, eps, phi

    case = case if case is not None else paper()
    full = model.full_g()
    values = model_parameters(case.sail, case.constants(), gravity_gradient=gravity_gradient)
    H = model.fast_hamiltonian_g()
    H = H.subs(model.slow_substitution()) if gravity_gradient else H.subs(delta, 0)
    rhs = full.rhs[2:]
    used = set().union(*(e.free_symbols for e in rhs)) | H.free_symbols
    parameters = {s: float(values[s.name]) for s in full.params if s in used}
    extra: dict = {}
    if gravity_gradient:
        extra = {"perturbation": c2, "small": eps,
                 "drift": tuple(eps * e for e in model.orbit_drift())}  # fmt: skip
    return System(fast=(phi, Phi), hamiltonian=H, slow=full.states[2:], slow_rhs=rhs,
                  parameters=parameters, crossings=full.crossings, guard=full.guard,
                  period=full.period, name="sail_gg" if gravity_gradient else "sail",
                  **extra)  # fmt: skip
