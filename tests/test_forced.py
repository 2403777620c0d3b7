"""A System with a periodic forcing: the resonant normal form against the full integration.

The pendulum forced near its 1:1 resonance, H = p^2/2 + (1 - cos q) + eps q cos M with
M' = Omega = 0.95: its frequency falls with the amplitude (omega ~ 1 - J/8), so the forcing
captures the motion in a resonance about omega(J) = Omega, and the mean action librates. The
resonant form keeps the terms in phi = psi - M; its averaged model (J, phi, M) is integrated
through the generated C and compared with the full integration over 1000 fast periods, mapped
to the mean action by the same form's `to_mean`. The libration's amplitude and period must
agree within 1 % (the issue's floor; the order-4 form measured at most 3e-4 and 6e-4, its truncation
being of relative size eps J^(5/2) against the resonant term's eps J^(1/2)). The non-resonant
form holds J constant and misses the libration.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lieavg
from lieavg.symbolic.forced import ForcedSeries, check_resonance, normalize_forced
from lieavg.symbolic.forced_system import PHI, choose_resonance
from lieavg.symbolic.lie import normalize
from lieavg.symbolic.series import SeriesRing
from lieavg.symbolic.system import J, SystemDefinitionError

q, p, M = sp.symbols("q p M", real=True)
eps, Om = sp.symbols("eps Omega", positive=True)
Z = sp.Symbol("Z", real=True)  # a slow state of the refused declarations
ORDER = 4
T_END = 2 * np.pi * 1000  # 1000 linear periods
TIMES = np.linspace(0, T_END, 2001)


# H = p^2/2 + (1 - cos q) + eps q cos M, M' = Omega (eps = 1e-3; Omega = 0.95 by default), in
# the symbols q, p, M, eps, Omega above
forced_pendulum = lieavg.systems.forced_pendulum


def _libration(t: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """(peak-to-peak amplitude, mean period between upward crossings of the mid level)."""
    y = x - 0.5 * (x.max() + x.min())
    up = np.where((y[:-1] < 0) & (y[1:] >= 0))[0]
    tc = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    return float(x.max() - x.min()), float(np.diff(tc).mean()) if len(tc) > 2 else np.nan


# 1.05: 26 librations in the run; 0.8 (6 wider ones) in the slow suite, which CI runs
@pytest.mark.parametrize("p_start", [pytest.param(0.8, marks=pytest.mark.slow), 1.05])
def test_resonant_form_follows_the_libration(p_start):
    S = forced_pendulum()
    start = {"q": 0.0, "p": p_start, "M": 0.0}
    full = S.simulate("full", initial=start, t_end=T_END, t_eval=TIMES, tol=1e-11)
    res = S.simulate("averaged", order=ORDER, resonance=(1, 1), initial=start, t_end=T_END,
                     t_eval=TIMES, tol=1e-11)  # fmt: skip
    assert res.normal_form == "resonant 1:1" and res.state_names == ("J", "phi", "M")
    av = S.averaged(ORDER, resonance=(1, 1))
    J_full = av.to_mean(*full.states.T)[0]
    amp_full, per_full = _libration(TIMES, J_full)
    amp_av, per_av = _libration(TIMES, res.states[:, 0])
    assert amp_full > 0.02  # a real libration, several per run
    assert abs(amp_av / amp_full - 1) < 0.01
    assert abs(per_av / per_full - 1) < 0.01
    assert T_END / per_full > 5
    # the non-resonant form holds J constant, and the full run in its own mean action moves
    # away from it: it misses the libration by far more than the resonant form's whole error
    non = S.simulate("averaged", order=ORDER, resonance=None, initial=start, t_end=T_END,
                     t_eval=TIMES, tol=1e-11)  # fmt: skip
    assert non.normal_form == "nonresonant"
    av_non = S.averaged(ORDER, resonance=None)
    J_full_non = av_non.to_mean(*full.states.T)[0]
    miss = np.abs(J_full_non - non.states[:, 0]).max()
    assert miss > 0.5 * amp_full
    assert miss > 20 * np.abs(J_full - res.states[:, 0]).max()


@pytest.mark.slow
def test_the_libration_error_falls_with_the_order():
    """From (0, 0.8): the libration's amplitude error at order 6 is below that at order 4
    (measured 3.5e-6 against 1.6e-4): the terms the orders add are the right ones."""
    S = forced_pendulum()
    start = {"q": 0.0, "p": 0.8, "M": 0.0}
    full = S.simulate("full", initial=start, t_end=T_END, t_eval=TIMES, tol=1e-11)
    errors = []
    for order in (4, 6):
        av = S.averaged(order, resonance=(1, 1))
        run = S.simulate("averaged", order=order, resonance=(1, 1), initial=start,
                         t_end=T_END, t_eval=TIMES, tol=1e-11)  # fmt: skip
        J_full = av.to_mean(*full.states.T)[0]
        errors.append(np.abs(J_full - run.states[:, 0]).max())
    assert errors[1] < errors[0] / 4


def test_maps_invert_each_other():
    """to_osculating(to_mean(x)) is x up to the maps' truncation: terms of grade N + 3/2 in z,
    so the round trip's error falls with the order (at |q| = 0.9 by more than 4x per two
    orders; measured 3e-6, 2e-8, 2e-10 at orders 4, 6, 8)."""
    S = forced_pendulum()
    errors = []
    for order in (4, 6, 8):
        av = S.averaged(order, resonance=(1, 1))
        err = 0.0
        for M_value in (0.0, 0.3, 2.0):
            Jm, ph = av.to_mean(0.9, 0.1, M_value)
            qq, pp = av.to_osculating(Jm, ph, M_value)
            err = max(err, abs(qq - 0.9), abs(pp - 0.1))
        errors.append(err)
    assert errors[0] > 4 * errors[1] > 16 * errors[2]


def test_unforced_limit_is_the_autonomous_normal_form():
    """At eps = 0 the forced normal form (non-resonant and 1:1) is the unforced pendulum's,
    coefficient by coefficient and exactly (its coefficients are rationals)."""
    S = forced_pendulum()
    plain = lieavg.System(fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q)), name="pend")
    K0 = sp.expand(plain.averaged(6).normal_form())
    for res in (None, (1, 1)):
        K = S.averaged(6, resonance=res).normal_form().subs(eps, 0)
        assert sp.expand(K - K0) == 0


def test_engine_without_forcing_is_the_lie_normal_form():
    """A forced series with only its M-free harmonic normalizes as `lie.normalize` does."""
    R = SeriesRing()
    z, zb = R.z(), R.zb()
    H = R.action() + (z + zb).mul(z + zb).mul(z + zb).scale(3) + (z * zb * z * zb).scale(-1)
    ref = normalize(H, 4)
    got = normalize_forced(ForcedSeries.constant_in_M(H, 3), 4, 0.7)
    assert set(got.normal_form.comps) == {0}
    assert got.normal_form.comps[0] == ref.normal_form


def test_auto_picks_the_resonance_the_state_is_in():
    S = forced_pendulum()
    assert choose_resonance(S, ORDER, {"q": 0.0, "p": 1.05, "M": 0.0}, {}) == (1, 1)
    far = forced_pendulum(omega=1.6)
    assert choose_resonance(far, ORDER, {"q": 0.0, "p": 0.8, "M": 0.0}, {}) is None
    run = S.simulate("averaged", order=ORDER, resonance="auto", initial={"q": 0.0, "p": 1.05},
                     t_end=10.0)  # fmt: skip
    assert run.normal_form == "resonant 1:1"


def test_resonant_normal_form_depends_on_phi_only():
    K = forced_pendulum().averaged(ORDER, resonance=(1, 1)).normal_form()
    assert K.has(PHI) and K.free_symbols <= {J, PHI, eps}
    # off the origin the forcing has a term of degree 0 in the fast variables, eps q0 cos M: a
    # function of time alone, which the normal form leaves out
    off = lieavg.System(
        fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q - 1)) + eps * q * sp.cos(M),
        equilibrium={q: 1, p: 0}, parameters={eps: 1e-3, Om: 0.95}, forcing=(M, Om),
        perturbation={eps: 1}, name="off",
    )  # fmt: skip
    K_off = off.averaged(ORDER, resonance=(1, 1)).normal_form()
    assert K_off.free_symbols <= {J, PHI, eps} and sp.expand(K_off - K) == 0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"hamiltonian": p**2 / 2 + (1 - sp.cos(q)) + eps * q * sp.cos(M / 2)}, "periodic"),
        ({"hamiltonian": p**2 / 2 + (1 - sp.cos(q)) + q * sp.cos(M)}, "carry the perturbation"),
        ({"hamiltonian": p**2 / 2 + (1 - sp.cos(q)) + eps * q * M}, "other than through"),
        ({"forcing": (M, -Om)}, "must be > 0"),
        ({"forcing": ("M", Om)}, "SymPy symbol"),
        ({"forcing": (M, Om + eps)}, "depends on the perturbation"),
        ({"hamiltonian": p**2 / 2 + (1 - sp.cos(q))}, "does not depend on the forcing angle"),
        ({"slow": (Z,), "slow_rhs": (eps * p * M,)}, "slow_rhs of Z depends on the forcing"),
        ({"slow": (Z,), "slow_rhs": (eps * sp.cos(M / 3),)}, "slow_rhs of Z must be 2 pi-per"),
        (
            {
                "hamiltonian": p**2 / 2 + (1 - sp.cos(q)) + eps * Z * q * sp.cos(M),
                "slow": (Z,),
                "slow_rhs": (eps * sp.cos(M),),
            },
            "Z enters H",
        ),
    ],
)
def test_bad_forcing_is_refused(kwargs, message):
    decl = {"fast": (q, p), "hamiltonian": p**2 / 2 + (1 - sp.cos(q)) + eps * q * sp.cos(M),
            "parameters": {eps: 1e-3, Om: 0.95}, "forcing": (M, Om),
            "perturbation": {eps: 1}} | kwargs  # fmt: skip
    with pytest.raises(SystemDefinitionError, match=message):
        lieavg.System(**decl)


def test_bad_resonance_is_refused():
    S = forced_pendulum()
    for bad in ((2, 2), (0, 1), "1:1", (1, 1, 1)):
        with pytest.raises(SystemDefinitionError, match="resonance"):
            S.averaged(ORDER, resonance=bad)
    plain = lieavg.System(fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q)))
    with pytest.raises(SystemDefinitionError, match="forced system"):
        plain.averaged(ORDER, resonance=(1, 1))
    with pytest.raises(ValueError, match="coprime"):
        check_resonance((2, 4))
    # an exact commensurability outside the module has no divisor
    R = SeriesRing(("e",), {"e": 1})
    e = R.param("e")
    H = ForcedSeries(R, 2, {0: R.action(), -1: e.mul(R.z()), 1: e.mul(R.zb())})
    with pytest.raises(ValueError, match="commensurability"):
        normalize_forced(H, 2, 1)


def test_a_driven_slow_state_is_averaged_at_fixed_phi():
    """z' = mu (p^2 - z), driven by the captured pendulum. The averaged model's z follows the
    full one within the first-order bound: z - z_mean = mu (G(psi) - G(psi0)) / omega, G the
    antiderivative of the oscillating part of p^2 over psi at fixed phi, so |dz| <= 2 mu
    max|G| / omega, evaluated at the run's largest mean action (G from the form's own map,
    omega the unforced pendulum's frequency there). The non-resonant form, which misses the
    libration of J and so of <p^2>, leaves that bound."""
    z = sp.Symbol("z", real=True)
    mu = sp.Symbol("mu", positive=True)
    mu_value = 1e-3
    S = lieavg.System(
        fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q)) + eps * q * sp.cos(M), slow=(z,),
        slow_rhs=(mu * p**2 - mu * z,), parameters={eps: 1e-3, Om: 0.95, mu: mu_value},
        forcing=(M, Om), perturbation={eps: 1}, name="driven",
    )  # fmt: skip
    start = {"q": 0.0, "p": 1.05, "M": 0.0, "z": 0.0}
    full = S.simulate("full", initial=start, t_end=T_END, t_eval=TIMES, tol=1e-11)
    assert full.state_names == ("q", "p", "z", "M")
    runs = {
        res: S.simulate("averaged", order=ORDER, resonance=res, initial=start, t_end=T_END,
                        t_eval=TIMES, tol=1e-11)
        for res in ((1, 1), None)
    }  # fmt: skip
    res = runs[(1, 1)]
    assert res.state_names == ("z", "J", "phi", "M")
    J_max = float(res.states[:, 1].max())
    av = S.averaged(ORDER, resonance=(1, 1))
    psi = 2 * np.pi * np.arange(512) / 512
    p_osc = av.to_osculating(J_max, psi, 0.0)[1]  # phi = psi at M = 0
    g = p_osc**2 - np.mean(p_osc**2)
    G = np.cumsum(g) * (2 * np.pi / 512)
    plain = lieavg.System(fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q)))
    omega = plain.averaged(8).frequency(J_max)
    bound = 2 * mu_value * np.abs(G - G.mean()).max() / omega
    dz = np.abs(full.states[:, 2] - res.states[:, 0]).max()
    assert dz <= bound
    assert np.ptp(full.states[:, 2]) > 100 * bound  # z moves far more than the bound
    assert np.abs(full.states[:, 2] - runs[None].states[:, 0]).max() > bound


def _damped(rate: np.ndarray, mu_value: float) -> np.ndarray:
    """z on TIMES of z' = rate(t) - mu z, z(0) = 0, rate linear over each step (exact then)."""
    dt = TIMES[1] - TIMES[0]
    a = np.exp(-mu_value * dt)
    z = np.zeros_like(TIMES)
    for i in range(1, len(TIMES)):
        r0, r1 = rate[i - 1], rate[i]
        z[i] = (z[i - 1] * a + r0 * (1 - a) / mu_value
                + (r1 - r0) * (dt - (1 - a) / mu_value) / (mu_value * dt))  # fmt: skip
    return z


def test_a_slow_state_driven_by_the_fast_motion_and_the_forcing_keeps_its_resonant_part():
    """z' = mu (p cos M - z). At the 1:1 resonance p's harmonic e^(i psi) times e^(-i M)
    turns slowly: <p cos M> at fixed phi is mu sqrt(2J)/2 cos phi + ..., while over psi and M
    (the non-resonant form) it is 0. Checked: (1) z driven by that average along the full
    run's own mean state (`to_mean`) follows the full z within the first-order bound
    2 mu max|G| / Omega (G the antiderivative in M, at fixed phi and the run's largest J, of the
    oscillating part of p cos M), plus the error of integrating it with the rate linear over
    each output step (at most dt^2/8 max|r''| / mu); (2) the averaged C model's z is that
    average integrated along its own (J, phi), within that scheme's bound; (3) z moves, and
    the non-resonant form (z = 0) misses it, by far more than the bound."""
    z = sp.Symbol("z", real=True)
    mu = sp.Symbol("mu", positive=True)
    mu_value, omega_forcing = 1e-3, 0.95
    S = lieavg.System(
        fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q)) + eps * q * sp.cos(M), slow=(z,),
        slow_rhs=(mu * p * sp.cos(M) - mu * z,),
        parameters={eps: 1e-3, Om: omega_forcing, mu: mu_value},
        forcing=(M, Om), perturbation={eps: 1}, name="driven_by_m",
    )  # fmt: skip
    start = {"q": 0.0, "p": 1.05, "M": 0.0, "z": 0.0}
    full = S.simulate("full", initial=start, t_end=T_END, t_eval=TIMES, tol=1e-11)
    res = S.simulate("averaged", order=ORDER, resonance=(1, 1), initial=start, t_end=T_END,
                     t_eval=TIMES, tol=1e-11)  # fmt: skip
    av = S.averaged(ORDER, resonance=(1, 1))
    rate_expr = av.averaged_expr(mu * p * sp.cos(M)).subs({mu: mu_value, eps: 1e-3})
    assert sp.expand(rate_expr.subs(J, 0)) == 0 and rate_expr.has(sp.cos(PHI))
    assert S.averaged(ORDER).averaged_expr(p * sp.cos(M)) == 0  # the non-resonant form's
    rate = sp.lambdify([J, PHI], rate_expr)
    J_max = float(res.states[:, 1].max())
    Ms = 2 * np.pi * np.arange(512) / 512
    G_max = 0.0
    for phi in np.linspace(0, 2 * np.pi, 16, endpoint=False):
        p_osc = av.to_osculating(np.full_like(Ms, J_max), np.full_like(Ms, phi), Ms)[1]
        g = p_osc * np.cos(Ms) - np.mean(p_osc * np.cos(Ms))
        G = np.cumsum(g) * (2 * np.pi / 512)
        G_max = max(G_max, float(np.abs(G - G.mean()).max()))
    bound = 2 * mu_value * G_max / omega_forcing  # dM/dt
    dt = TIMES[1] - TIMES[0]

    def scheme_bound(r):
        return dt**2 / 8 * np.abs(np.diff(r, 2)).max() / dt**2 / mu_value

    J_fm, phi_fm = av.to_mean(*full.states[:, [0, 1]].T, full.states[:, 3])[:2]
    r_full = rate(J_fm, phi_fm)
    z_full = full.states[:, 2]
    assert np.abs(_damped(r_full, mu_value) - z_full).max() <= bound + scheme_bound(r_full)
    r_avg = rate(res.states[:, 1], res.states[:, 2])
    assert np.abs(_damped(r_avg, mu_value) - res.states[:, 0]).max() <= scheme_bound(r_avg)
    total = bound + scheme_bound(r_full)
    assert np.ptp(z_full) > 20 * total and np.abs(z_full).max() > 10 * total


# an OdeModel's FMU path is tests/test_system_fmu.py's; this one (a cmake build) runs in the
# slow suite, which CI runs
@pytest.mark.slow
@pytest.mark.usefixtures("cmake_on_path")
def test_the_resonant_model_exports_a_valid_fmu(tmp_path):
    """FMPy validates the resonant model's FMU; it starts from the mean state of the full
    start and its Co-Simulation ends where simulate ends, within DOP853's error at 1e-12
    (against 1e-14), twice (the FMU restarts at each output point), as tests/test_system_fmu.py
    bounds it."""
    pytest.importorskip("fmpy")
    import zipfile

    from bounds import U, agree
    from fmpy import read_model_description, simulate_fmu
    from fmpy.build import build_platform_binary
    from fmpy.validation import validate_fmu

    S = forced_pendulum()
    start = {"q": 0.0, "p": 1.05, "M": 0.0}
    t_end = 600.0
    path = tmp_path / "res.fmu"
    S.export("fmu", path, model="averaged", order=ORDER, resonance=(1, 1), initial=start,
             t_end=t_end)  # fmt: skip
    assert validate_fmu(str(path)) == []
    names = {v.name: v for v in read_model_description(str(path)).modelVariables}
    mean = S.averaged(ORDER, resonance=(1, 1)).mean_state(0.0, 1.05, 0.0)
    assert {n: float(names[n].start) for n in ("J", "phi", "M")} == mean
    folder = tmp_path / "res"
    zipfile.ZipFile(path).extractall(folder)
    build_platform_binary(str(folder))
    res = simulate_fmu(str(folder), fmi_type="CoSimulation", stop_time=t_end,
                       output_interval=t_end / 20, output=["J", "phi"])  # fmt: skip
    run = {tol: S.simulate("averaged", order=ORDER, resonance=(1, 1), initial=start,
                           t_end=t_end, tol=tol) for tol in (1e-12, 1e-14)}  # fmt: skip
    ref, tight = run[1e-12].final_state["J"], run[1e-14].final_state["J"]
    bound = 2 * abs(ref - tight) + 10 * run[1e-12].steps * U * abs(tight)
    agree(abs(res["J"][-1] - ref), 100 * bound, bound=bound, label="forced fmu cs",
          why="DOP853 at 1e-12 against 1e-14, twice")  # fmt: skip


def test_a_sine_forcing_is_the_cosine_forcing_a_quarter_period_on():
    """eps q sin M = eps q cos(M - pi/2): with phi = psi - M, the sine's normal form is the
    cosine's at phi + pi/2, exactly (the harmonic split and the module's phase)."""
    S_sin = lieavg.System(
        fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q)) + eps * q * sp.sin(M),
        parameters={eps: 1e-3, Om: 0.95}, forcing=(M, Om), perturbation={eps: 1}, name="fs",
    )  # fmt: skip
    K_cos = forced_pendulum().averaged(ORDER, resonance=(1, 1)).normal_form()
    K_sin = S_sin.averaged(ORDER, resonance=(1, 1)).normal_form()
    assert sp.expand(sp.expand_trig(K_sin - K_cos.subs(PHI, PHI + sp.pi / 2))) == 0


@pytest.mark.parametrize(("forcing", "omega", "resonance"), [
    (eps * q * sp.cos(M), 0.48, (1, 2)),  # the forcing at half the frequency: omega = 2 Omega
    (eps * q**2 * sp.cos(M), 1.9, (2, 1)),  # parametric: Omega = 2 omega
])  # fmt: skip
def test_other_resonances_follow_the_full_run(forcing, omega, resonance):
    """Over 100 time units from (0, 0.8), the full run's mean action (mapped by the form) and
    the averaged run's differ less at order 4 than at order 2, and at order 4 by less than 1e-3
    of J."""
    S = lieavg.System(
        fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q)) + forcing,
        parameters={eps: 1e-2, Om: omega}, forcing=(M, Om), perturbation={eps: 1}, name="fo",
    )  # fmt: skip
    start = {"q": 0.0, "p": 0.8, "M": 0.0}
    ts = np.linspace(0, 100.0, 201)
    full = S.simulate("full", initial=start, t_end=100.0, t_eval=ts, tol=1e-12)
    errors = []
    for order in (2, 4):
        av = S.averaged(order, resonance=resonance)
        run = S.simulate("averaged", order=order, resonance=resonance, initial=start,
                         t_end=100.0, t_eval=ts, tol=1e-12)  # fmt: skip
        assert run.normal_form == f"resonant {resonance[0]}:{resonance[1]}"
        J_full = av.to_mean(*full.states.T)[0]
        errors.append(np.abs(J_full - run.states[:, 0]).max() / J_full.mean())
    assert errors[1] < errors[0] and errors[1] < 1e-3


def test_auto_keeps_an_exact_commensurability():
    """At Omega = omega0 the non-resonant form has no divisor for psi - M: auto keeps 1:1."""
    S = forced_pendulum(omega=1.0)
    with pytest.raises(SystemDefinitionError, match="exact commensurability"):
        S.averaged(ORDER)
    run = S.simulate("averaged", order=ORDER, resonance="auto", initial={"q": 0.0, "p": 0.8},
                     t_end=10.0)  # fmt: skip
    assert run.normal_form == "resonant 1:1"


def test_the_fourier_order_is_checked():
    S = forced_pendulum()
    assert S.averaged(ORDER).fourier_order == ORDER + 1  # weight 1, harmonic 1: nothing cut
    with pytest.raises(SystemDefinitionError, match="fourier_order 2 is below it"):
        S.averaged(ORDER, resonance=(1, 3), fourier_order=2)
    fifth = lieavg.System(
        fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q)) + eps * q * sp.cos(5 * M),
        parameters={eps: 1e-3, Om: 0.23}, forcing=(M, Om), perturbation={eps: 1},
    )  # fmt: skip
    assert fifth.averaged(2).fourier_order == 15
    with pytest.raises(SystemDefinitionError, match="highest harmonic 5"):
        fifth.averaged(2, fourier_order=3)
    plain = lieavg.System(fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q)))
    with pytest.raises(SystemDefinitionError, match="forced system"):
        plain.simulate("averaged", order=2, resonance=(1, 1), initial={"q": 0.1, "p": 0.0},
                       t_end=1.0)  # fmt: skip


A, mu = sp.Symbol("amp", positive=True), sp.Symbol("mu", positive=True)


def growing_forcing(omega: float, mu_value: float):
    """The forced pendulum whose forcing amplitude grows on its own: A' = mu A."""
    return lieavg.System(
        fast=(q, p), hamiltonian=p**2 / 2 + (1 - sp.cos(q)) + eps * A * q * sp.cos(M),
        slow=(A,), slow_rhs=(mu * A,), parameters={eps: 1e-3, Om: omega, mu: mu_value},
        forcing=(M, Om), perturbation={eps: 1}, name="growing",
    )  # fmt: skip


@pytest.mark.slow
def test_a_slow_state_in_the_forcing_moves_the_resonance():
    """The forcing's amplitude as a slow state that grows on its own, A' = mu A (A doubles in
    1.1e4 time units): the resonant form's K(J, phi; A) keeps A symbolic, so the libration
    widens along the run as the full one does (by 1.9x). The mean action of the full run
    (mapped at each sample's A) and of the averaged run agree sample by sample within 1 % of the
    libration's amplitude at order 6 (measured 0.17 %), 4x better than at order 4 (4.9 %: the
    truncation, which grows with A, sets it; mu = 0 gives 4.7 % and 0.16 %); A itself is
    exact in both (its rate has no fast part)."""
    S = growing_forcing(omega=0.95, mu_value=1e-4)
    start = {"q": 0.0, "p": 1.05, "M": 0.0, "amp": 1.0}
    full = S.simulate("full", initial=start, t_end=T_END, t_eval=TIMES, tol=1e-11)
    errors = []
    for order in (4, 6):
        av = S.averaged(order, resonance=(1, 1))
        assert av.normal_form().has(A)
        run = S.simulate("averaged", order=order, resonance=(1, 1), initial=start,
                         t_end=T_END, t_eval=TIMES, tol=1e-11)  # fmt: skip
        assert run.state_names == ("amp", "J", "phi", "M")
        assert np.allclose(run.states[:, 0], full.states[:, 2], rtol=1e-8)
        J_full = np.array([av.to_mean(x[0], x[1], x[3], amp=x[2])[0] for x in full.states])
        amp = np.ptp(J_full)
        errors.append(np.abs(J_full - run.states[:, 1]).max() / amp)
    assert errors[1] < 0.01 and errors[1] < errors[0] / 4
    with pytest.raises(SystemDefinitionError, match="move on their own"):
        lieavg.System(
            fast=(q, p),
            hamiltonian=p**2 / 2 + (1 - sp.cos(q)) + eps * A * q * sp.cos(M),
            slow=(A,),
            slow_rhs=(mu * p**2,),
            parameters={eps: 1e-3, Om: 0.95, mu: 1e-4},
            forcing=(M, Om),
            perturbation={eps: 1},
        ).averaged(4)
    with pytest.raises(SystemDefinitionError, match="frequency and linear map"):
        lieavg.System(
            fast=(q, p),
            hamiltonian=p**2 / 2 + A * (1 - sp.cos(q)) + eps * q * sp.cos(M),
            slow=(A,),
            slow_rhs=(mu * A,),
            parameters={eps: 1e-3, Om: 0.95, mu: 1e-4},
            forcing=(M, Om),
            perturbation={eps: 1},
        ).averaged(4)


def test_a_run_carried_into_a_resonance_is_refused():
    """Omega = 1.3 from (0, 0.8): at forcing amplitude A = 1 `auto` takes the non-resonant form
    (E / T = 0.5), but A grows (A' = mu A, mu = 1e-3) and passes E / T = 1 near A = 2: a run
    that gets there is refused with the resonance it needs; a shorter one runs."""
    S = growing_forcing(omega=1.3, mu_value=1e-3)
    start = {"q": 0.0, "p": 0.8, "M": 0.0, "amp": 1.0}
    short = S.simulate("averaged", order=ORDER, resonance="auto", initial=start, t_end=100.0)
    assert short.normal_form == "nonresonant"
    with pytest.raises(SystemDefinitionError, match=r"reached the 1:1 resonance by t = .*\(1, 1\)"):
        S.simulate("averaged", order=ORDER, resonance="auto", initial=start, t_end=1500.0,
                   t_eval=np.linspace(0, 1500.0, 31))  # fmt: skip


def test_the_forced_linear_oscillator_is_exact():
    """q'' + w^2 q = -eps cos(Omega t) (H = p^2/2 + w^2 q^2/2 + eps q cos M): the non-resonant
    form is exact at every order. Its mean state J = 0 is the forced periodic orbit
    q_p = -eps cos M / (w^2 - Omega^2), its normal form is w J - eps^2 / (4 (w^2 - Omega^2))
    exactly, and along the exact solution A cos(w t) + q_p the mean action is the free
    oscillation's, w A^2 / 2 (the generator is linear in z, so each Lie series ends after one
    bracket; the agreement is to rounding, and to the 30-digit rationals that stand for the
    linear map's irrational constants)."""
    w = sp.Symbol("w", positive=True)
    eps_v, om_v, w_v, amp = 1e-2, 0.7, 1.3, 0.4
    S = lieavg.System(
        fast=(q, p), hamiltonian=p**2 / 2 + w**2 * q**2 / 2 + eps * q * sp.cos(M),
        parameters={eps: eps_v, Om: om_v, w: w_v}, forcing=(M, Om), perturbation={eps: 1},
        name="linear",
    )  # fmt: skip
    d = w_v**2 - om_v**2
    for order in (1, 3):
        av = S.averaged(order)
        # the linear map's lam = (1/w)^(1/2) enters as a 30-digit rational (RATIONAL_DIGITS)
        K = sp.Poly(av.normal_form(), J, eps)
        w_q, om_q = sp.Rational(str(w_v)), sp.Rational(str(om_v))
        assert K.coeff_monomial(J) == w_q
        assert abs(K.coeff_monomial(eps**2) + 1 / (4 * (w_q**2 - om_q**2))) < 1e-28
        assert set(K.monoms()) == {(1, 0), (0, 2)}
        t = np.linspace(0.0, 20.0, 9)
        M_t = om_v * t
        q_p, p_p = -eps_v * np.cos(M_t) / d, eps_v * om_v * np.sin(M_t) / d
        qq, pp = av.to_osculating(np.zeros_like(t), np.zeros_like(t), M_t)
        assert np.abs(qq - q_p).max() < 1e-15 and np.abs(pp - p_p).max() < 1e-15
        J_t, _ = av.to_mean(amp * np.cos(w_v * t) + q_p, -amp * w_v * np.sin(w_v * t) + p_p, M_t)
        assert np.abs(J_t - w_v * amp**2 / 2).max() < 1e-15
