"""The generated Taylor integrator: coefficients against the series of the exact flow, events
against the DOP853 path, accuracy against a long-double reference, batches against single runs.

The reference series comes from an independent route: Picard iteration on the model's SymPy rhs
with truncated power series in 40-digit mpmath arithmetic, where every elementary function is
applied by composition with its own Taylor expansion (sin(a0 + d) = sum sin^(k)(a0) d^k / k!,
atan2 through the complex logarithm), so it shares nothing with the recurrences under test.
"""

import math
import re

import mpmath
import numpy as np
import pytest
import sympy as sp
from bounds import U, agree, agree_rel

from lieavg.runtime import experiment as xp
from lieavg.runtime.integrate import integrator
from lieavg.runtime.taylor import TaylorIntegrator, taylor_integrator
from lieavg.symbolic import emit_taylor, model, taylor_decompose
from lieavg.symbolic.model import OdeModel
from lieavg.symbolic.parameters import SailParameters
from lieavg.symbolic.scaling import constants

mpmath.mp.dps = 40


# ---- reference: Picard iteration with composed truncated series --------------------------------
def _mul(a, b, n):
    return [mpmath.fsum(a[j] * b[k - j] for j in range(k + 1)) for k in range(n + 1)]


def _compose(derivs, a, n):
    """f(a) for a series a, given f^(k)(a_0) / k! for k = 0..n."""
    d = [mpmath.mpf(0)] + list(a[1 : n + 1])
    out = [derivs[0]] + [mpmath.mpf(0)] * n
    pw = [mpmath.mpf(1)] + [mpmath.mpf(0)] * n
    for k in range(1, n + 1):
        pw = _mul(pw, d, n)
        out = [o + derivs[k] * q for o, q in zip(out, pw, strict=True)]
    return out


def _series(e, env, n, cache):
    if e in cache:
        return cache[e]
    if e in env:
        r = env[e]
    elif e.is_Number or e.is_NumberSymbol:
        r = [mpmath.mpf(sp.N(e, 45))] + [mpmath.mpf(0)] * n
    elif isinstance(e, sp.Add):
        parts = [_series(a, env, n, cache) for a in e.args]
        r = [mpmath.fsum(p[k] for p in parts) for k in range(n + 1)]
    elif isinstance(e, sp.Mul):
        r = _series(e.args[0], env, n, cache)
        for a in e.args[1:]:
            r = _mul(r, _series(a, env, n, cache), n)
    elif isinstance(e, sp.Pow):
        b = _series(e.base, env, n, cache)
        ex = mpmath.mpf(sp.N(e.exp, 45))
        derivs = [mpmath.binomial(ex, k) * b[0] ** (ex - k) for k in range(n + 1)]
        r = _compose(derivs, b, n)
    elif isinstance(e, (sp.sin, sp.cos)):
        a = _series(e.args[0], env, n, cache)
        cyc = [mpmath.sin(a[0]), mpmath.cos(a[0])]
        cyc += [-cyc[0], -cyc[1]]
        off = 0 if isinstance(e, sp.sin) else 1
        r = _compose([cyc[(k + off) % 4] / mpmath.factorial(k) for k in range(n + 1)], a, n)
    elif isinstance(e, sp.exp):
        a = _series(e.args[0], env, n, cache)
        r = _compose([mpmath.exp(a[0]) / mpmath.factorial(k) for k in range(n + 1)], a, n)
    elif isinstance(e, sp.atan2):
        yy, xx = (_series(a, env, n, cache) for a in e.args)
        z = [mpmath.mpc(u, v) for u, v in zip(xx, yy, strict=True)]
        w = [zk / z[0] for zk in z]
        w[0] = mpmath.mpc(0)
        # arg(z) = arg(z0) + Im log(1 + w), log(1 + w) = sum (-1)^(k+1) w^k / k
        logs = [mpmath.mpc(0)] + [(-1) ** (k + 1) / mpmath.mpf(k) for k in range(1, n + 1)]
        lg = _compose(logs, [mpmath.mpc(0)] + w[1:], n)
        r = [mpmath.atan2(yy[0], xx[0])] + [mpmath.im(v) for v in lg[1:]]
    else:
        raise NotImplementedError(type(e))
    cache[e] = r
    return r


def _mag(a):
    """The magnitudes of a series' coefficients, in double: an error bound's arithmetic needs
    no more (a relative 1e-15 on a first-order bound)."""
    return np.array([float(abs(v)) for v in a])


def _conv(a, b, n):
    """Cauchy product of two magnitude series (double), orders 0..n."""
    return np.convolve(a, b)[: n + 1]


def _terms(n):
    """k + 1 for k = 0..n: the number of terms of each order's convolution sum."""
    return np.arange(1, n + 2, dtype=float)


def _mul_err(x, y, n):
    """Product of (value, error bound) series: first-order propagation with the true
    coefficients' magnitudes, plus the rounding of each convolution sum (k + 1 terms)."""
    (a, ea), (b, eb) = x, y
    ma, mb = _mag(a), _mag(b)
    err = _conv(ma, eb, n) + _conv(ea, mb, n) + _terms(n) * _conv(ma, mb, n)
    return _mul(a, b, n), err


def _compose_err(derivs, x, n):
    """f(a) from f^(k)(a_0) / k! (as `_compose`) with its error bound series."""
    a, ea = x
    d = ([mpmath.mpf(0)] + list(a[1 : n + 1]), np.concatenate([[0.0], ea[1 : n + 1]]))
    out = [derivs[0]] + [mpmath.mpf(0)] * n
    err = np.zeros(n + 1)
    err[0] = float(abs(derivs[0]))
    pw = ([mpmath.mpf(1)] + [mpmath.mpf(0)] * n, np.zeros(n + 1))
    for k in range(1, n + 1):
        pw = _mul_err(pw, d, n)
        out = [o + derivs[k] * q for o, q in zip(out, pw[0], strict=True)]
        err = err + float(abs(derivs[k])) * (pw[1] + _mag(pw[0]))
    return out, err


def _compose_mag_err(derivs, w, ew, n):
    """The error bound series of `_compose_err` for a series of magnitudes w (double), whose
    values are not needed."""
    d, ed = np.concatenate([[0.0], w[1 : n + 1]]), np.concatenate([[0.0], ew[1 : n + 1]])
    err = np.zeros(n + 1)
    err[0] = abs(derivs[0])
    pw, epw = np.eye(1, n + 1)[0], np.zeros(n + 1)
    for k in range(1, n + 1):
        pw, epw = _conv(pw, d, n), _conv(pw, ed, n) + _conv(epw, d, n) + _terms(n) * _conv(pw, d, n)
        err = err + abs(derivs[k]) * (epw + pw)
    return err


def _series_err(e, env, n, cache):
    """(series, rounding-error bound series) of e, in units of the unit roundoff u: each sum or
    product of k + 1 terms adds (k + 1) times the sum of its terms' magnitudes, and the errors of
    the operands propagate with the true coefficients' magnitudes (first order in u). This is the
    scale `gamma_N |terms|` of the issue's bound, counted along the composition route. The
    values are 40-digit mpmath; the bounds, double."""
    if e in cache:
        return cache[e]
    if e in env:
        r = env[e]
    elif e.is_Number or e.is_NumberSymbol:
        v = mpmath.mpf(sp.N(e, 45))
        r = ([v] + [mpmath.mpf(0)] * n, np.eye(1, n + 1)[0] * float(abs(v)))
    elif isinstance(e, sp.Add):
        parts = [_series_err(a, env, n, cache) for a in e.args]
        m = len(parts)
        r = (
            [mpmath.fsum(p[0][k] for p in parts) for k in range(n + 1)],
            sum(p[1] + m * _mag(p[0]) for p in parts),
        )
    elif isinstance(e, sp.Mul):
        r = _series_err(e.args[0], env, n, cache)
        for a in e.args[1:]:
            r = _mul_err(r, _series_err(a, env, n, cache), n)
    elif isinstance(e, sp.Pow):
        b = _series_err(e.base, env, n, cache)
        ex = mpmath.mpf(sp.N(e.exp, 45))
        b0 = b[0][0]
        derivs = [mpmath.binomial(ex, k) * b0 ** (ex - k) for k in range(n + 1)]
        out, err = _compose_err(derivs, b, n)
        # the base's own error at order 0 moves every derivative: |f'(b0)| e_0 per term
        r = (out, err + float(abs(ex / b0)) * b[1][0] * _mag(out))
    elif isinstance(e, (sp.sin, sp.cos, sp.exp)):
        a = _series_err(e.args[0], env, n, cache)
        if isinstance(e, sp.exp):
            derivs = [mpmath.exp(a[0][0]) / mpmath.factorial(k) for k in range(n + 1)]
        else:
            cyc = [mpmath.sin(a[0][0]), mpmath.cos(a[0][0])]
            cyc += [-cyc[0], -cyc[1]]
            off = 0 if isinstance(e, sp.sin) else 1
            derivs = [cyc[(k + off) % 4] / mpmath.factorial(k) for k in range(n + 1)]
        out, err = _compose_err(derivs, a, n)
        err[0] += a[1][0]  # |f'| <= 1 (sin, cos) times the argument's error
        r = (out, err)
    elif isinstance(e, sp.atan2):
        (yy, ey), (xx, ex_) = (_series_err(a, env, n, cache) for a in e.args)
        z0 = float(abs(mpmath.mpc(xx[0], yy[0])))
        w = np.concatenate([[0.0], (_mag(xx[1:]) + _mag(yy[1:])) / z0])
        ew = np.concatenate([[(ey[0] + ex_[0]) / z0], (ex_[1:] + ey[1:]) / z0])
        val = _series(e, {k: v[0] for k, v in env.items()}, n, {})
        logs = [0.0] + [1 / k for k in range(1, n + 1)]
        err = _compose_mag_err(logs, w, ew, n)
        r = (val, err + ew[0] * _terms(n) * (_mag(val) + np.eye(1, n + 1)[0]))
    else:
        raise NotImplementedError(type(e))
    cache[e] = r
    return r


def flow_series(m: OdeModel, state, pars, order, error_bound=False):
    """Normalized Taylor coefficients of the exact flow through `state`: [order + 1][ns]; with
    ``error_bound``, also the bound on their rounding error in double (`_series_err`, times
    the unit roundoff)."""
    pmap = {s: sp.Float(pars[s.name], 45) for s in m.params}
    rhs = [sp.sympify(e).xreplace(pmap) for e in m.rhs]
    X = [[mpmath.mpf(v)] for v in state]
    E = [np.zeros(1) for _ in state]  # the states are exact doubles
    for n in range(1, order + 1):  # each Picard sweep fixes one more order
        env = dict(zip(m.states, X, strict=True))  # orders 0..n-1 known: F to order n-1
        cache: dict = {}
        if error_bound:  # values and bounds in one pass (the values are `_series`'s)
            envx = {s: (x, ee) for s, x, ee in zip(m.states, X, E, strict=True)}
            F, FE = zip(*(_series_err(e, envx, n - 1, cache) for e in rhs), strict=True)
            E = [np.append(ee[:n], (f[n - 1] + float(abs(F[i][n - 1]))) / n) for i, (ee, f) in
                 enumerate(zip(E, FE, strict=True))]  # fmt: skip
        else:
            F = [_series(e, env, n - 1, cache) for e in rhs]
        X = [x[:n] + [f[n - 1] / n] for x, f in zip(X, F, strict=True)]
    out = np.array([[float(X[i][k]) for i in range(len(X))] for k in range(order + 1)])
    if not error_bound:
        return out
    return out, np.array([[float(E[i][k]) for i in range(len(E))] for k in range(order + 1)]) * U


def lie_series(m: OdeModel, state, pars, order):
    """Low orders by repeated Lie derivatives in SymPy (anchors the Picard reference)."""
    sub = {s: sp.Float(v, 30) for s, v in zip(m.states, state, strict=True)}
    sub |= {s: sp.Float(pars[s.name], 30) for s in m.params}
    rows = []
    for i, s in enumerate(m.states):
        col, f = [], s
        for k in range(order + 1):
            col.append(float(f.xreplace(sub).evalf(30)) / math.factorial(k))
            f = sum(sp.diff(f, q) * m.rhs[j] for j, q in enumerate(m.states))
        rows.append(col)
        del i
    return np.array(rows).T


def _assert_coeffs(got, ref, bound, label, safety=2.0):
    """|got - ref| <= safety x the rounding bound of every coefficient (`flow_series` with
    ``error_bound``). The bound is first order in u and counted along the composition route,
    not the recurrences' own (hence the safety)."""
    ratio = np.abs(got - ref) / np.maximum(bound, 1e-300)
    agree(ratio, safety, bound=1.0, label=f"{label}: err / rounding bound",
          why="first-order rounding bound: terms x u per operation, propagated")  # fmt: skip


# ---- fixtures ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def setup45():
    p = SailParameters.from_degrees(45)
    c = constants(p)
    return p, c, xp.model_parameters(p, c)


@pytest.fixture(scope="module")
def full_taylor():
    return taylor_integrator("full_g")


def _random_full_state(rng, p):
    phi = rng.uniform(-0.8, 0.8) * p.alpha
    r = rng.uniform(0.3, 0.6)
    th = rng.uniform(-np.pi, np.pi)
    v = rng.uniform(1.2, 1.9)
    return np.array([phi, rng.uniform(-0.5, 0.5), r * np.cos(th), r * np.sin(th),
                     -v * np.sin(th + 0.2), v * np.cos(th + 0.2), rng.uniform(0, 6)])  # fmt: skip


def _rounding_bound(tr):
    """Rounding bound of a run against the same steps rounded otherwise (another kernel, lane
    count or instruction set): a step evaluates sum c_k h^k, p <= 32 roundings of states of size
    <= 2, summed over the steps and grown by the orbit's shear (an error in the semi-major axis
    moves the along-track position by 3 pi of it per orbit; one record per orbit)."""
    return tr.steps * 32 * U * 2 * (1 + 3 * np.pi * max(len(tr.records), 1))


# Comparisons between runs of different steps are dominated by the looser run's truncation
# error: deterministic (the same on every machine, up to rounding far below it), with no useful
# a-priori bound over many orbits (steps x tol x shear exceeds the measured error 1e3-1e5x).
# Those keep a stated tolerance at least 10x the measured error, with bound None.
TRUNC = "truncation of the looser run (deterministic)"


# ---- coefficients ------------------------------------------------------------------------------
def test_reference_series_agrees_with_lie_derivatives(setup45, rng):
    p, c, pars = setup45
    m = model.full_g()
    y = _random_full_state(rng, p)
    ref = lie_series(m, y, pars, 3)
    # both are 30-40-digit values rounded once to double: at most u |x| each
    err = np.abs(flow_series(m, y, pars, 3) - ref) / np.maximum(2 * U * np.abs(ref), 1e-300)
    agree(err, 1.0, bound=1.0, label="(Picard - Lie) / 2u ref", why="two roundings to double")


@pytest.mark.parametrize("deg, seed", [(45, 1), (30, 2), (60, 3)])
def test_full_g_coefficients_match_flow_series_to_order_20(full_taylor, deg, seed):
    p = SailParameters.from_degrees(deg)
    c = constants(p)
    pars = xp.model_parameters(p, c)
    rng = np.random.default_rng(seed)
    m = model.full_g()
    y = _random_full_state(rng, p)
    got = full_taylor.coefficients(y, pars, 20)[:, :7]
    _assert_coeffs(got, *flow_series(m, y, pars, 20, error_bound=True), "full_g states")
    # and the same with the quadratures: their series is the integral of the integrand's
    a_u, a_perp = model.srp_factors_g()
    quad = [m.observables["Phibar"], a_u, a_perp]
    ext = OdeModel("ext", "", m.time, m.states + tuple(sp.symbols("q0:3")), m.params,
                   m.rhs + tuple(quad))  # fmt: skip
    ref, bound = flow_series(ext, list(y) + [0, 0, 0], pars, 12, error_bound=True)
    _assert_coeffs(full_taylor.coefficients(y, pars, 12)[:, 7:], ref[:, 7:], bound[:, 7:],
                   "full_g quadratures")  # fmt: skip


def test_averaged_gg_coefficients_match_flow_series(setup45):
    """Averaged model with the gravity-gradient terms (r powers and atan2 in the area factors),
    in double and in long double, each within its rounding bound, on and off the orbit."""
    p, c, pars = setup45
    pars = dict(pars, J=0.07)
    from lieavg.symbolic.averaged_model import averaged_model

    m = averaged_model(3, gg=True)
    dbl = taylor_integrator("averaged", 3, True)
    ld = taylor_integrator("averaged", 3, True, real="long double")
    on_orbit = [[0.3375, 1e-3, 0.01, 1.9245, 0.1], [0.01, -0.5625, 1.283, 0.01, 2.0],
                [0.4, 0.3, -1.2, 1.1, 4.0]]  # fmt: skip
    # off the orbit (fast, near the body) the coefficients grow ~50x by order 14
    u_ld = float(np.finfo(np.longdouble).eps) / 2
    assert ld.real_bytes > 8 and u_ld < U
    for y in [*on_orbit, [0.3, -0.2, 0.9, 1.4, 0.5]]:
        ref, bound = flow_series(m, np.array(y), pars, 20, error_bound=True)
        _assert_coeffs(dbl.coefficients(y, pars, 20), ref, bound, "averaged_n3_gg double")
        # long double's bound, plus the rounding of both results to double
        _assert_coeffs(ld.coefficients(y, pars, 20), ref, bound * (u_ld / U) + 2 * U * abs(ref),
                       "averaged_n3_gg long double")  # fmt: skip


def test_all_recurrences_on_a_toy_system(rng):
    """sqrt, quotient, exp, real powers, atan2 and the sine-cosine pair, order 20."""
    x, y, z = sp.symbols("x y z", real=True)
    a, b = sp.symbols("a b", positive=True)
    rhs = (
        a * y / (1 + x**2) + sp.sqrt(2 + z**2),
        -sp.sin(x) * b + sp.exp(-z / 3) * sp.cos(a),
        sp.atan2(y, x + 3) * (x**2 + y**2 + 1) ** sp.Rational(-3, 2) + z**3 / 5 - (1 + y**2) ** 0.7,
    )
    m = OdeModel("toy", "toy system", sp.Symbol("t"), (x, y, z), (a, b), rhs)
    d = taylor_decompose.decompose(m.states, m.params, m.rhs)
    assert {"sqrt", "div", "exp", "pow", "atan2", "sin"} <= {nd.op for nd in d.nodes}
    integ = TaylorIntegrator(emit_taylor.taylor_source(m), model=m)
    for _ in range(2):
        pars = {"a": rng.uniform(0.5, 2), "b": rng.uniform(0.5, 2)}
        y0 = rng.uniform(-1, 1, 3)
        _assert_coeffs(integ.coefficients(y0, pars, 20),
                       *flow_series(m, y0, pars, 20, error_bound=True), "toy")  # fmt: skip


def test_decomposition_hoists_parameters_and_shares_nodes():
    m = model.full_g()
    d = taylor_decompose.decompose(m.states, m.params, m.rhs)
    # r^-3 (both accelerations and the gravity gradient) and r^-5: one node each
    pows = sorted(nd.consts[0] for nd in d.nodes if nd.op == "pow")
    assert pows == [sp.Rational(-5, 2), sp.Rational(-3, 2)]
    assert d.count("atan2") == 1
    # parameters only in constants: no node is a function of parameters alone
    assert all(nd.op != "const" for nd in d.nodes)
    assert any("alpha" in str(k) for k in d.constants())
    # lam' is constant: lam is degree 1 and its sine-cosine pair costs O(1) per order; the
    # pair is cut after TRIG_TRUNCATION, no other sine-cosine pair is
    lam_slot = m.state_names.index("lam")
    assert d.nodes[lam_slot].degree == 1
    for nd in d.nodes:
        if nd.op in ("sin", "cos"):
            cut = nd.args == (lam_slot,)
            assert nd.truncated == cut
            assert nd.degree == (taylor_decompose.TRIG_TRUNCATION if cut else taylor_decompose.INF)


def test_cut_pair_of_a_linear_argument_caps_the_step():
    """x' = cos lam, lam' = w: the pair of lam stops after TRIG_TRUNCATION, so every step keeps
    w h <= trig_step_cap (remainder below U / 10). With w = 40 the cap binds (without it the
    run ends in one step: the cut series has no terms past order 7 to limit it), and x ends at
    the exact (sin(lam0 + w t1) - sin lam0) / w within the rounding of its steps: each adds at
    most (p + 1) U times the sizes of x (<= 2 / w) and of its increment (<= the step)."""
    x, lam = sp.symbols("x y", real=True)  # y plays lam (the default crossing needs x, y)
    w = sp.Symbol("w", positive=True)
    m = OdeModel("trig", "cut pair", sp.Symbol("t"), (x, lam), (w,), (sp.cos(lam), w))
    d = taylor_decompose.decompose(m.states, m.params, m.rhs)
    pair = [nd for nd in d.nodes if nd.op in ("sin", "cos")]
    assert len(pair) == 2 and all(nd.truncated for nd in pair)
    integ = TaylorIntegrator(emit_taylor.taylor_source(m), model=m)
    wv, t1, lam0 = 40.0, 3.0, 0.3
    cap = taylor_decompose.trig_step_cap(U) / wv
    tr = integ.run([0.0, lam0], {"w": wv}, t1, rtol=1e-12, atol=1e-12)
    assert tr.steps >= t1 / cap
    exact = (math.sin(lam0 + wv * t1) - math.sin(lam0)) / wv
    p = integ.order_for(1e-12, 1e-12)
    assert abs(tr.y_end[0] - exact) <= tr.steps * (p + 1) * U * (2 / wv + cap)
    # a slow argument leaves the step to the series (the cap, 1.3e3, lies beyond the span)
    slow = integ.run([0.0, lam0], {"w": 1e-5}, t1, rtol=1e-12, atol=1e-12)
    assert slow.steps <= 2


def test_unsupported_function_is_a_clear_error():
    x, y = sp.symbols("x y")
    with pytest.raises(taylor_decompose.UnsupportedExpressionError, match="tan"):
        taylor_decompose.decompose((x, y), (), (sp.tan(x), y))
    with pytest.raises(ValueError, match="real must be"):
        emit_taylor.taylor_source(model.full_g(), real="float128")


# ---- events and accuracy -----------------------------------------------------------------------
def test_crossings_are_roots_to_rounding(setup45, full_taylor):
    """The Newton refinement stops at the rounding level of the polynomial: x at a Sigma record,
    and Phi (dense output) at the first and last upcrossings, vanish to rounding; the latter
    within eps t |Phi'| (absolute time is a double), |Phi'| <= 1 + c2 eps^2 r^-3 here."""
    p, c, pars = setup45
    eps = np.finfo(float).eps
    for j in (0, 200, 400):
        y0 = xp.full_initial_state(p, xp.phi0_of_index(j, p.alpha))
        for tol in (1e-12, 3e-7):
            a = full_taylor.run(y0, pars, 0.01 * xp.year_fast(c), rtol=tol, atol=tol)
            b = full_taylor.run(y0, pars, 0.01 * xp.year_fast(c), rtol=tol, atol=tol,
                                t_out=[a.t_first_up, a.t_last_up])  # fmt: skip
            assert b.steps == a.steps and np.array_equal(b.y_end, a.y_end)
            # the refinement stops within the polynomial's rounding, 2 p eps sum |c_k| tau^k,
            # the terms of x no larger than the orbit's radius (<= 2)
            bound = 2 * a.extra["order"] * eps * 2
            agree(a.records[:, 3], bound, bound=bound, label="x at Sigma records",
                  why="Newton stop: 2 p eps sum |c_k tau^k|")  # fmt: skip
            t_up = np.array([a.t_first_up, a.t_last_up])
            agree(
                np.abs(b.samples[:, 1]) / (2 * eps * t_up),
                1.0,
                bound=1.0,
                label="Phi at upcrossings / (2 eps t)",
                why="eps t |Phi'|, |Phi'| <= 2",
            )


def test_sigma_crossings_and_phi_upcrossings_match_dop853(setup45, full_taylor):
    p, c, pars = setup45
    y0 = xp.full_initial_state(p, xp.phi0_of_index(0, p.alpha))
    T = 0.01 * xp.year_fast(c)
    tt = full_taylor.run(y0, pars, T)
    td = integrator("full_g").run(y0, pars, T, rtol=1e-13, atol=1e-13)
    assert tt.stop_reason == "done" and tt.t_end == T
    assert len(tt.records) == len(td.records) == 37
    agree(tt.records - td.records, 1e-9, bound=None, label="Sigma records vs DOP853", why=TRUNC)
    assert np.all(np.abs(tt.records[:, 3]) < 1e-12) and np.all(tt.records[:, 4] < 0)
    assert tt.phi_upcrossings == td.phi_upcrossings > 100
    ref = taylor_integrator("full_g", real="long double").run(y0, pars, T, rtol=1e-19, atol=1e-19)
    ups = [tt.t_first_up - td.t_first_up, tt.t_last_up - td.t_last_up]
    t_tol = 2e-8  # DOP853 at 1e-13 is ~2e-9 off at t ~ 2000
    agree(ups, t_tol, bound=None, label="Phi upcrossing times vs DOP853", why=TRUNC)
    agree([tt.t_last_up - ref.t_last_up, *(tt.records[:, 0] - ref.records[:, 0])], 2e-10,
          bound=None, label="event times vs long double", why=TRUNC)  # fmt: skip
    # averages over the same periods: both ends' time errors over the span between them
    bound = 2 * t_tol / (tt.t_last_up - tt.t_first_up)
    agree_rel(tt.period_average("a_u"), td.period_average("a_u"), 2 * bound, bound=bound,
              label="period average a_u vs DOP853", why="end times' tolerance / span")  # fmt: skip
    agree_rel(tt.omega_measured, td.omega_measured, 2 * bound, bound=bound,
              label="omega vs DOP853", why="end times' tolerance / span")  # fmt: skip
    # fewer steps than DOP853 at a tighter accuracy
    assert tt.steps < td.steps / 2


def test_guard_stop_matches_dop853(setup45, full_taylor):
    p, c, pars = setup45
    y0 = xp.full_initial_state(p, 0.0, Phi0=1.2)
    tt = full_taylor.run(y0, pars, 100.0)
    td = integrator("full_g").run(y0, pars, 100.0, rtol=1e-13, atol=1e-13)
    assert tt.stop_reason == td.stop_reason == "guard"
    stop = 2 * tt.extra["order"] * U * 2  # the Newton stop (above), on |phi| <= 2
    agree(abs(tt.state("phi")) - p.alpha, stop, bound=stop, label="|phi| - alpha at the guard",
          why="Newton stop: 2 p eps sum |c_k tau^k|")  # fmt: skip
    agree(tt.t_end - td.t_end, 1e-10, bound=None, label="guard time vs DOP853", why=TRUNC)


def test_dense_output_matches_dop853(setup45, full_taylor):
    p, c, pars = setup45
    y0 = xp.full_initial_state(p, xp.phi0_of_index(100, p.alpha))
    t_out = np.linspace(0.5, 199.5, 37)
    tt = full_taylor.run(y0, pars, 200.0, t_out=t_out)
    td = integrator("full_g").run(y0, pars, 200.0, t_out=t_out, rtol=1e-13, atol=1e-13)
    agree(tt.samples - td.samples, 2e-10, bound=None, label="dense output vs DOP853", why=TRUNC)


def test_hundredth_of_a_year_matches_long_double_reference(setup45, full_taylor):
    p, c, pars = setup45
    y0 = xp.full_initial_state(p, xp.phi0_of_index(0, p.alpha))
    T = 0.01 * xp.year_fast(c)
    ld = taylor_integrator("full_g", real="long double")
    assert ld.real_bytes > 8
    ref = ld.run(y0, pars, T, rtol=1e-19, atol=1e-19)
    tr = full_taylor.run(y0, pars, T, rtol=1e-15, atol=1e-15)
    err = np.abs(tr.y_end[2:4] - ref.y_end[2:4]).max()
    rnd = _rounding_bound(tr)  # at tol 1e-15 the run's error is its rounding
    agree(err, 2 * rnd, bound=rnd, label="position vs long double", why="rounding of the run")
    assert len(tr.records) == len(ref.records)
    # a loose tolerance is measurably worse, so the comparison can fail
    loose = full_taylor.run(y0, pars, T, rtol=1e-6, atol=1e-6)
    assert np.abs(loose.y_end[2:4] - ref.y_end[2:4]).max() > 10 * err


def test_order_follows_the_tolerance(setup45, full_taylor):
    p, c, pars = setup45
    y0 = xp.full_initial_state(p, xp.phi0_of_index(0, p.alpha))
    # Jorba and Zou's order q sets the local error target; the default order is above it
    assert emit_taylor.jz_order(1e-12) == 15 and emit_taylor.jz_order(1e-15) == 19
    assert full_taylor.order_for(1e-12, 1e-12) == 20
    assert full_taylor.order_for(1e-15, 1e-3) == 26
    assert full_taylor.order_for(1e-30, 1e-30) == full_taylor.max_order
    # the C driver's default order is the one the runtime reports: the same steps bit for bit
    # as with that order asked for, other steps with the next one
    for tol in (1e-6, 1e-9, 1e-12):
        q = full_taylor.order_for(tol, tol)
        dflt = full_taylor.run(y0, pars, 60.0, rtol=tol, atol=tol)
        same = full_taylor.run(y0, pars, 60.0, rtol=tol, atol=tol, taylor_order=q)
        other = full_taylor.run(y0, pars, 60.0, rtol=tol, atol=tol, taylor_order=q + 1)
        assert dflt.extra["order"] == q
        assert dflt.steps == same.steps and np.array_equal(dflt.y_end, same.y_end)
        assert other.steps != dflt.steps


def test_accuracy_follows_the_tolerance_not_the_order(setup45, full_taylor):
    """The step is rho E^(1/p) for the tolerance's local error target E at every order p: higher
    orders take fewer, longer steps and are no less accurate (measured: 0.1-0.8x the error of
    Jorba and Zou's order q); at q itself it is their step, rho e^-2 e^(-0.7/(q-1))."""
    p, c, pars = setup45
    T, tol = 0.002 * xp.year_fast(c), 1e-6
    ld = taylor_integrator("full_g", real="long double")
    q = emit_taylor.jz_order(tol)
    steps, errs = {}, {}
    for j in (0, 300):
        y0 = xp.full_initial_state(p, xp.phi0_of_index(j, p.alpha))
        ref = ld.run(y0, pars, T, rtol=1e-19, atol=1e-19)
        for k in (q, 14, 20):
            r = full_taylor.run(y0, pars, T, rtol=tol, atol=tol, taylor_order=k)
            steps[j, k] = r.steps
            errs.setdefault(k, []).append(np.abs(r.y_end[2:4] - ref.y_end[2:4]).max())
        assert steps[j, q] > 2 * steps[j, 14] > 2 * 1.25 * steps[j, 20], steps
    mean = {k: float(np.mean(e)) for k, e in errs.items()}
    assert mean[14] <= mean[q] and mean[20] <= mean[q], mean
    agree(mean[q], 2e-8, bound=None, label="mean position error at order q", why=TRUNC)
    # the first step, against the runtime's restatement of the rule
    y0 = xp.full_initial_state(p, xp.phi0_of_index(100, p.alpha))
    for k in (q, 20):
        first = full_taylor.run(y0, pars, 1e3, rtol=tol, atol=tol, taylor_order=k, max_steps=1)
        assert first.steps == 1
        # the same rule restated in Python on the one-lane kernel's coefficients
        agree_rel(first.t_end, full_taylor.step_estimate(y0, pars, k, tol, tol), 1e-6,
                  bound=None, label="first step vs the runtime's restatement",
                  why="restatement, not the same arithmetic")  # fmt: skip
    # E is the local error Jorba and Zou's step allows at their order
    assert math.exp(emit_taylor.local_error_log(tol)) == pytest.approx(
        math.exp(-2 - 0.7 / (q - 1)) ** q, rel=1e-12
    )


def test_batch_lanes_equal_single_runs(setup45, full_taylor):
    """More trajectories than lanes (refills), lanes finishing at different times (guard)."""
    p, c, pars = setup45
    y0s = [xp.full_initial_state(p, xp.phi0_of_index(j, p.alpha)) for j in range(0, 480, 40)]
    y0s[3] = xp.full_initial_state(p, 0.0, Phi0=1.2)  # leaves G early
    T = 300.0
    batch = full_taylor.run_batch(y0s, pars, T, threads=1)
    assert len(batch) == len(y0s) > 8
    assert batch[3].stop_reason == "guard"
    for y0, b in zip(y0s, batch, strict=True):
        s = full_taylor.run(y0, pars, T)
        assert b.stop_reason == s.stop_reason and b.steps == s.steps
        rnd = 2 * _rounding_bound(s)
        agree(b.y_end - s.y_end, 2 * rnd, bound=rnd, label="batch lane vs single run",
              why="rounding of both runs (same steps), with shear")  # fmt: skip
        assert len(b.records) == len(s.records) and b.phi_upcrossings == s.phi_upcrossings
    two = full_taylor.run_batch(y0s, pars, T, threads=2)
    assert all(np.array_equal(a.y_end, b.y_end) for a, b in zip(batch, two, strict=True))


def test_longest_trajectories_go_first_and_threads_share_the_work():
    from lieavg.runtime.taylor import _longest_first

    est = np.array([3.0, 10.0, 1.0, 7.0, 7.0, 2.0, 9.0, 0.0, 5.0])
    parts = _longest_first(est, 2)
    assert sorted(np.concatenate(parts).tolist()) == list(range(len(est)))
    for q in parts:  # each thread's lanes are filled longest first
        assert all(est[q[:-1]] >= est[q[1:]])
    loads = [est[q].sum() for q in parts]
    assert max(loads) - min(loads) <= est.max()  # greedy (LPT) balance
    # no estimate (zero norms: no step limit) still spreads the work
    assert [len(q) for q in _longest_first(np.zeros(5), 2)] == [3, 2]
    one = _longest_first(est, 1)
    assert len(one) == 1 and one[0].tolist() == np.argsort(-est, kind="stable").tolist()


def test_averaged_model_matches_dop853(setup45):
    p, c, pars = setup45
    ap = dict(pars)
    ap["J"] = 0.05
    y0 = xp.full_initial_state(p, 0.0)
    ya = np.array([*y0[2:6], y0[6]])
    span = 0.05 * xp.year_slow(c)
    tt = taylor_integrator("averaged", 4).run(ya, ap, span, rtol=1e-15, atol=1e-15)
    td = integrator("averaged", 4).run(ya, ap, span, rtol=1e-14, atol=1e-14)
    ref = taylor_integrator("averaged", 4, real="long double").run(ya, ap, span, rtol=1e-19,
                                                                   atol=1e-19)  # fmt: skip
    assert len(tt.records) == len(td.records) == len(ref.records) > 5
    # slow time: positions are sensitive (DOP853 at 1e-14 is ~1.4e-8 off the reference)
    rnd = _rounding_bound(tt)  # at tol 1e-15 the run's error is its rounding
    agree(tt.y_end[:4] - ref.y_end[:4], 2 * rnd, bound=rnd, label="averaged vs long double",
          why="rounding of the run")  # fmt: skip
    agree(tt.y_end[:4] - td.y_end[:4], 2e-7, bound=None, label="averaged vs DOP853", why=TRUNC)
    agree(tt.records[:, 0] - td.records[:, 0], 1e-7, bound=None,
          label="averaged Sigma times vs DOP853", why=TRUNC)  # fmt: skip
    assert tt.steps < td.steps / 2


def test_averaged_batch_on_sixteen_lanes_equals_single_runs(setup45, full_taylor):
    """The averaged models' batch kernel has 16 lanes with AVX-512, 8 without (full_g 8); with
    refills, 16 lanes give the same results bit for bit as 8, and the same steps as one
    trajectory at a time."""
    from lieavg.runtime import isa

    p, c, pars = setup45
    wide = "avx512f" in isa.features()
    assert (taylor_integrator("averaged", 4).lanes, full_taylor.lanes) == (16 if wide else 8, 8)
    avg = taylor_integrator("averaged", 4, lanes=16)
    ap = dict(pars)
    rows, ya = [], []
    for k in range(20):
        ap["J"] = 0.01 + 0.004 * k
        y0 = xp.full_initial_state(p, 0.0)
        rows.append([ap[n] for n in avg.param_names])
        ya.append([*y0[2:6], y0[6]])
    span = 0.01 * xp.year_slow(c)
    kw = dict(rtol=1e-12, atol=1e-12, threads=1)
    batch = avg.run_batch(np.array(ya), np.array(rows), span, **kw)
    eight = taylor_integrator("averaged", 4, lanes=8).run_batch(np.array(ya), np.array(rows),
                                                                 span, **kw)  # fmt: skip
    for y, pr, b, e in zip(ya, rows, batch, eight, strict=True):
        assert b.steps == e.steps and np.array_equal(b.y_end, e.y_end)
        s = avg.run(np.array(y), np.array(pr), span, rtol=1e-12, atol=1e-12)
        assert b.steps == s.steps and len(b.records) == len(s.records)
        # the one-lane kernel rounds differently; the orbit's shear grows it
        rnd = 2 * _rounding_bound(s)
        agree(b.y_end - s.y_end, 2 * rnd, bound=rnd, label="averaged lane vs single run",
              why="rounding of both runs (same steps), with shear")  # fmt: skip


# ---- piecewise model ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def piecewise_taylor():
    return taylor_integrator("full_piecewise")


def test_piecewise_region_switches_match_dop853(setup45, piecewise_taylor):
    """Oscillation through the one-panel regions: |phi| crosses alpha twice per period."""
    p, c, pars = setup45
    y0 = xp.full_initial_state(p, 0.0, Phi0=1.2)
    tt = piecewise_taylor.run(y0, pars, 300.0)
    td = integrator("full_piecewise").run(y0, pars, 300.0, rtol=1e-13, atol=1e-13)
    ld = taylor_integrator("full_piecewise", real="long double")
    ref = ld.run(y0, pars, 300.0, rtol=1e-19, atol=1e-19)
    assert tt.stop_reason == "done"
    assert tt.region_switches == td.region_switches == ref.region_switches > 100
    assert tt.final_region == td.final_region
    assert len(tt.records) == len(td.records) > 0
    agree(tt.records[:, 0] - td.records[:, 0], 1e-9, bound=None,
          label="piecewise Sigma times vs DOP853", why=TRUNC)  # fmt: skip
    agree(tt.y_end[:7] - ref.y_end[:7], 2e-9, bound=None, label="piecewise vs long double",
          why=TRUNC)  # fmt: skip
    agree(tt.y_end - td.y_end, 1e-7, bound=None, label="piecewise vs DOP853", why=TRUNC)
    assert tt.steps < td.steps / 2


def test_piecewise_equals_full_g_inside_g(setup45, piecewise_taylor, full_taylor):
    p, c, pars = setup45
    y0 = xp.full_initial_state(p, xp.phi0_of_index(200, p.alpha))
    a = piecewise_taylor.run(y0, pars, 500.0)
    b = full_taylor.run(y0, pars, 500.0)
    assert a.region_switches == 0 and a.final_region == 0
    rnd = _rounding_bound(a) + _rounding_bound(b)
    agree(a.y_end - b.y_end, 2 * rnd, bound=rnd, label="piecewise vs full_g inside G",
          why="rounding of both runs (same steps), with shear")  # fmt: skip
    assert np.array_equal(a.records[:, 0], b.records[:, 0])


def test_piecewise_recurrences_run_only_for_the_lanes_regions():
    """A node that only some regions need has its order-n recurrence under the lanes' region
    mask (the results above, across switches and with lanes in different regions, show the
    masks complete); a model with one region has no masks."""
    (pw,) = emit_taylor.taylor_source(model.full_piecewise(), lanes=8).sources.values()
    masks = {int(v) for v in re.findall(r"if \(rmask & (\d+)u\)", pw)}
    assert {1, 2, 4, 8} <= masks and 15 not in masks
    (g,) = emit_taylor.taylor_source(model.full_g(), lanes=8).sources.values()
    assert "rmask" not in g


def test_piecewise_batch_equals_single(setup45, piecewise_taylor):
    p, c, pars = setup45
    # oscillations (tumbling, Phi0 >~ 1.6, is chaotic: lanes and scalar runs round differently)
    y0s = [xp.full_initial_state(p, 0.0, Phi0=v) for v in np.linspace(0.3, 1.45, 10)]
    batch = piecewise_taylor.run_batch(y0s, pars, 200.0, threads=1)
    for y0, b in zip(y0s, batch, strict=True):
        s = piecewise_taylor.run(y0, pars, 200.0)
        assert b.region_switches == s.region_switches and b.steps == s.steps
        rnd = 2 * _rounding_bound(s)
        agree(b.y_end - s.y_end, 2 * rnd, bound=rnd, label="piecewise lane vs single run",
              why="rounding of both runs (same steps), with shear")  # fmt: skip
    assert sum(b.region_switches > 0 for b in batch) >= 3


# ---- kernels compiled for one order --------------------------------------------------------------
# the property holds at every order; order 15 (tol 1e-8, a 6x longer compile) is the depth
@pytest.mark.parametrize("tol, q", [(1e-2, 6), pytest.param(1e-8, 15, marks=pytest.mark.slow)])
def test_fixed_order_kernel_matches_any_order_kernel(setup45, full_taylor, tol, q):
    """-DLIEAVG_FIXED_ORDER (recurrences unrolled) against the any-order kernel: the same steps,
    events and stops, end states equal to rounding; a call at another order is refused."""
    p, c, pars = setup45
    y0s = [xp.full_initial_state(p, xp.phi0_of_index(j, p.alpha)) for j in (0, 150, 300, 450)]
    y0s.append(xp.full_initial_state(p, 0.0, Phi0=1.2))  # leaves G: guard stop
    kw = dict(rtol=tol, atol=tol, threads=1)
    assert full_taylor.order_for(tol, tol) == q
    gen = full_taylor.run_batch(y0s, pars, 300.0, specialize=False, **kw)
    fix = full_taylor.run_batch(y0s, pars, 300.0, specialize=True, **kw)
    assert q in full_taylor._fixed_fns
    assert fix[-1].stop_reason == "guard"
    for a, b in zip(gen, fix, strict=True):
        assert a.stop_reason == b.stop_reason and a.steps == b.steps
        assert a.phi_upcrossings == b.phi_upcrossings and len(a.records) == len(b.records)
        rnd = 2 * _rounding_bound(a)
        agree(a.y_end - b.y_end, 2 * rnd, bound=rnd, label="fixed-order vs any-order end state",
              why="rounding of both runs (same steps), with shear")  # fmt: skip
        agree(a.records - b.records, 2 * rnd, bound=rnd, label="fixed-order vs any-order records",
              why="rounding of both runs (same steps), with shear")  # fmt: skip
    with pytest.raises(ValueError, match="another Taylor order"):
        y1 = np.array(y0s[:1])[:, : full_taylor.ns]
        full_taylor._call(full_taylor._fixed_entry(q), y1, full_taylor._pvec(pars), 0, 10.0, 0.0,
                          1e-8, 1e-8, 0.0, 1000, 10, None, q + 1)  # fmt: skip


def test_specialization_follows_the_estimated_work(setup45, full_taylor, monkeypatch):
    """Small jobs stay on the any-order kernel; the step estimate is the driver's first step."""
    from lieavg.runtime import taylor

    p, c, pars = setup45
    y0 = xp.full_initial_state(p, xp.phi0_of_index(100, p.alpha))
    used = []

    class ReachedError(Exception):
        pass

    def fixed_entry(order):
        used.append(order)
        raise ReachedError

    monkeypatch.setattr(full_taylor, "_fixed_entry", fixed_entry)
    full_taylor.run_batch([y0] * 2, pars, 50.0, rtol=1e-7, atol=1e-7, threads=1)
    assert used == []
    one = full_taylor.run(y0, pars, 2000.0, rtol=1e-7, atol=1e-7)
    q = full_taylor.order_for(1e-7, 1e-7)  # 14
    h = full_taylor.step_estimate(y0, pars, q, 1e-7, 1e-7)
    assert 0.5 < one.steps * h / 2000.0 < 2.0  # the estimate predicts the step count
    # the threshold grows as the compile time, ~p^2
    monkeypatch.setattr(taylor, "SPECIALIZE_MIN_LANE_STEPS", 0.99 * 2 * 50.0 / h / (q / 10) ** 2)
    with pytest.raises(ReachedError):
        full_taylor.run_batch([y0] * 2, pars, 50.0, rtol=1e-7, atol=1e-7, threads=1)
    assert used == [q]
