"""The named SymPy symbols shared by every symbolic stage.

One module owns them so that the model, the series engine and the emitters all speak of the
same objects (SymPy compares symbols by name and assumptions).
"""

import sympy as sp

# Attitude: phi = varphi - lam (angle between the body axis xi and the Sun direction), Phi = phi'.
phi, Phi = sp.symbols("phi Phi", real=True)
varphi = sp.Symbol("varphi", real=True)
# Orbit (adimensional, Earth-centred inertial) and the Sun's longitude.
x, y, vx, vy, lam = sp.symbols("x y vx vy lam", real=True)
t = sp.Symbol("t", real=True)

# Adimensional parameters of the fast-slow form.
alpha = sp.Symbol("alpha", positive=True)
eta = sp.Symbol("eta", positive=True)
eps = sp.Symbol("eps", positive=True)
c2, c3, c4 = sp.symbols("c2 c3 c4", nonnegative=True)
nsun = sp.Symbol("nsun", real=True)
# Single-panel torque ratios k20/k11 and k02/k11 (piecewise model only).
k20_k11, k02_k11 = sp.symbols("k20_k11 k02_k11", real=True)

# The averaged models: slow time tau = eps t and the mean action J of the attitude libration.
tau = sp.Symbol("tau", real=True)
J = sp.Symbol("J", positive=True)

# Slow parameters of the frozen attitude problem: delta = eps^2 c2 / r^3, theta = atan2(y,x) - lam.
delta = sp.Symbol("delta", nonnegative=True)
theta = sp.Symbol("theta", real=True)
# cos 2 theta and sin 2 theta, the only form in which theta enters the averaged factors
c2t = sp.Symbol("c2t", real=True)
s2t = sp.Symbol("s2t", real=True)


def slow_rate(name: str, k: int) -> sp.Symbol:
    """d^k delta/ds^k ("delta") or d^k theta/ds^k ("theta") along the orbit, s = sqrt(2) t the
    series' time: the parameters of the slowly varying normal form (`adiabatic`)."""
    if name not in ("delta", "theta") or k < 1:
        raise ValueError(f"no slow rate {name!r} of order {k}")
    return sp.Symbol(f"{name}_s{k}", real=True)


# Physical (SI) symbols used by the first-principles derivation.
d, w, h = sp.symbols("d w h", real=True)
m_b, m_s = sp.symbols("m_b m_s", positive=True)
p_SR, mu, R_E, J2, L = sp.symbols("p_SR mu R_E J2 L", positive=True)
I_zb = sp.Symbol("I_zeta_b", positive=True)

FULL_STATES = (phi, Phi, x, y, vx, vy, lam)
AVERAGED_STATES = (x, y, vx, vy, lam)
FULL_G_PARAMS = (alpha, eta, eps, c2, c3, c4, nsun)
PIECEWISE_PARAMS = FULL_G_PARAMS + (k20_k11, k02_k11)
