"""The C emitter: exact rewrites, strict compilation, and three-way agreement.

On 1000 random states and parameter sets, the lambdified SymPy model, the CasADi Function and
the compiled C agree for the rhs and the Jacobian (SymPy's Matrix.jacobian, lambdified with
CSE). Agreement is |a - b| <= 2 gamma_d s, with s the first-order rounding scale of the
expression (`rounding_scale`) and d its rounding depth (`rounding_depth`): where the terms of a
sum cancel, two correct evaluation orders differ by ulp times the size of the terms, not of the
result. The tolerance is SLACK times that bound: the emitted C's tree may be deeper than
SymPy's (hoisted parameter products, expanded powers, reciprocals). Where there is no
cancellation (s <= 2 |ref|) the relative error is within 4 gamma_d.
"""

from __future__ import annotations

import ctypes
import zlib

import casadi as ca
import numpy as np
import pytest
import sympy as sp
from bounds import agree, gamma, rounding_bound, rounding_depth, scaled_error

from lieavg.runtime.ccompile import compile_shared
from lieavg.symbolic.averaged_model import averaged_model
from lieavg.symbolic.codegen_common import rewrite_atan2, rounding_scale
from lieavg.symbolic.emit_c import emit_c, jacobian, render
from lieavg.symbolic.emit_casadi import casadi_functions
from lieavg.symbolic.model import full_g, full_piecewise
from lieavg.symbolic.symbols import x, y

N_SAMPLES = 1000
SLACK = 10.0  # tolerance over the depth bound (see the module docstring)
D = ctypes.POINTER(ctypes.c_double)


def sample(model, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random states and parameters in the model's domain (region G for full_g)."""
    rng = np.random.default_rng(seed)
    names = model.param_names
    base = {
        "alpha": rng.uniform(0.2, 1.5, n),
        "eta": rng.uniform(0.0, 1.0, n),
        "eps": rng.uniform(0.01, 0.3, n),
        "c2": rng.uniform(0.0, 3.0, n),
        "c3": rng.uniform(0.0, 1e-2, n),
        "c4": rng.uniform(0.0, 0.1, n),
        "nsun": rng.uniform(0.0, 0.1, n),
        "k20_k11": rng.uniform(-1.0, 1.0, n),
        "k02_k11": rng.uniform(-1.0, 1.0, n),
        "J": rng.uniform(0.0, 0.5, n),
    }
    p = np.column_stack([base[k] for k in names])
    r = rng.uniform(0.5, 3.0, n)
    th = rng.uniform(-np.pi, np.pi, n)
    orbit = {
        "x": r * np.cos(th),
        "y": r * np.sin(th),
        "vx": rng.uniform(-1.5, 1.5, n),
        "vy": rng.uniform(-1.5, 1.5, n),
        "lam": rng.uniform(-np.pi, np.pi, n),
    }
    if model.name == "full_g":
        orbit["phi"] = base["alpha"] * rng.uniform(-0.999, 0.999, n)
    else:
        orbit["phi"] = rng.uniform(-np.pi, np.pi, n)
    orbit["Phi"] = rng.uniform(-1.0, 1.0, n)
    xs = np.column_stack([orbit[k] for k in model.state_names])
    return xs, p


def lambdified(model, exprs):
    f = sp.lambdify([model.states, model.params], list(exprs), modules="numpy", cse=True)

    def ev(xs: np.ndarray, p: np.ndarray) -> np.ndarray:
        out = f(list(xs.T), list(p.T))
        return np.column_stack([np.broadcast_to(np.asarray(o, dtype=float), len(xs)) for o in out])

    return ev


def c_eval(lib, name: str, xs: np.ndarray, p: np.ndarray, m: int) -> np.ndarray:
    fn = getattr(lib, name)
    out = np.zeros((len(xs), m))
    for i in range(len(xs)):
        xi, pi = np.ascontiguousarray(xs[i]), np.ascontiguousarray(p[i])
        row = np.zeros(m)
        assert fn(ctypes.c_double(0.0), xi.ctypes.data_as(D), pi.ctypes.data_as(D),
                  row.ctypes.data_as(D)) == 0  # fmt: skip
        out[i] = row
    return out


def casadi_eval(fn: ca.Function, xs: np.ndarray, p: np.ndarray) -> np.ndarray:
    mapped = fn.map(len(xs))
    res = mapped(np.zeros((1, len(xs))), xs.T, p.T)
    res = res[0] if isinstance(res, tuple | list) else res
    return np.array(res.full()).T


def assert_agree(a, b, scale, what: str, bound: float) -> float:
    r = scaled_error(a, b, scale)
    agree(
        r,
        SLACK * bound,
        bound=bound,
        label=f"{what} / rounding scale",
        why="2 gamma_d x first-order rounding scale",
    )
    return float(np.max(r))


def build_lib(model):
    return ctypes.CDLL(str(compile_shared(emit_c(model))))


MODELS = {
    "full_g": full_g,
    "full_piecewise": full_piecewise,
    "averaged_n1": lambda: averaged_model(1),
    "averaged_n2": lambda: averaged_model(2),
    "averaged_n4": lambda: averaged_model(4),
    "averaged_n8": lambda: averaged_model(8),
    "averaged_n2_gg": lambda: averaged_model(2, gg=True),
    # named intermediates (delta, cos 2theta, sin 2theta, the slow rates, A_eff, A_perp)
    "averaged_n2_gg_k2": lambda: averaged_model(2, gg=True, eps_order=2),
    # sines, cosines, atan2 and powers of named intermediates (the resonant models' kind)
    "functions_of_definitions": lambda: functions_of_definitions(),
}


def functions_of_definitions():
    """A small model whose rhs takes sin, cos, atan2 and roots of named intermediates."""
    from lieavg.symbolic.model import OdeModel
    from lieavg.symbolic.symbols import c2, eps, lam, tau, vx, vy

    u, v, w = sp.symbols("u_def v_def w_def", real=True)
    definitions = ((u, x**2 + y**2 + 1), (v, eps * x * vy - y * vx), (w, sp.atan2(v, x + u) - v))
    # each component away from 0, so that most samples are well scaled (the check's premise)
    rhs = (vx + 3, vy + 3, 2 + sp.sin(3 * w + lam) * u ** sp.Rational(-3, 2),
           2 + sp.cos(w - 2 * lam) / u**2, c2 * sp.sqrt(u) * (2 + sp.cos(v)))  # fmt: skip
    return OdeModel(name="functions_of_definitions", description="a test model", time=tau,
                    states=(x, y, vx, vy, lam), params=(eps, c2), rhs=rhs,
                    definitions=definitions)  # fmt: skip


@pytest.mark.parametrize("key", sorted(MODELS))
def test_three_way_agreement(key: str) -> None:
    check_agreement(MODELS[key](), key)


@pytest.mark.slow
def test_three_way_agreement_averaged_n8_gg() -> None:
    check_agreement(averaged_model(8, gg=True), "averaged_n8_gg")


def check_agreement(model, key: str, samples=None) -> None:
    """C, CasADi and SymPy agree within the rounding bound. Not vacuous: the reference is
    non-trivial and more than half of its entries are not below their rounding scale."""
    n = len(model.states)
    lib = build_lib(model)
    fns = casadi_functions(model)
    xs, p = samples or sample(model, N_SAMPLES, seed=zlib.crc32(key.encode()))
    rhs = [model.closed(e) for e in model.rhs]  # the reference expands the definitions
    jac = jacobian(rhs, model.states)
    ref = lambdified(model, rhs)(xs, p)
    ref_j = lambdified(model, jac)(xs, p)
    scale = lambdified(model, [rounding_scale(e) for e in rhs])(xs, p)
    scale_j = lambdified(model, [rounding_scale(e) for e in jac])(xs, p)
    c_rhs = c_eval(lib, f"lieavg_{model.name}_rhs", xs, p, n)
    c_jac = c_eval(lib, f"lieavg_{model.name}_jac", xs, p, n * n)
    ca_rhs = casadi_eval(fns[f"{model.name}_rhs"], xs, p)
    # CasADi's jacobian output is column-major; transpose each to row-major.
    ca_jac_raw = casadi_eval(fns[f"{model.name}_jac"], xs, p)
    ca_jac = ca_jac_raw.reshape(len(xs), n, n).transpose(0, 2, 1).reshape(len(xs), n * n)
    b_rhs, b_jac = rounding_bound(rhs), rounding_bound(jac)
    assert_agree(c_rhs, ref, scale, "rhs C vs SymPy", b_rhs)
    assert_agree(ca_rhs, ref, scale, "rhs CasADi vs SymPy", b_rhs)
    assert_agree(c_jac, ref_j, scale_j, "jac C vs SymPy", b_jac)
    assert_agree(ca_jac, ref_j, scale_j, "jac CasADi vs SymPy", b_jac)
    # Not vacuous: the reference is non-trivial and the scale is not inflated.
    assert np.count_nonzero(ref) > N_SAMPLES
    well = scale <= 2 * np.abs(ref)
    assert well.mean() > 0.5, well.mean(axis=0)
    rel = max(np.max(np.abs(got - ref)[well] / np.abs(ref)[well]) for got in (c_rhs, ca_rhs))
    agree(
        rel,
        SLACK * 2 * b_rhs,
        bound=2 * b_rhs,
        label="rhs relative, s <= 2 |ref|",
        why="4 gamma_d (no cancellation)",
    )


def test_rewrite_atan2_identity() -> None:
    psi = sp.Symbol("psi", real=True)
    r2 = x**2 + y**2
    got = rewrite_atan2(sp.sin(2 * sp.atan2(y, x) - 2 * psi))
    want = (2 * x * y * sp.cos(2 * psi) - (x**2 - y**2) * sp.sin(2 * psi)) / r2
    assert not got.has(sp.atan2)
    assert sp.simplify(sp.expand_trig(got - want)) == 0
    rng = np.random.default_rng(3)
    worst = 0.0
    for e in [
        sp.cos(2 * sp.atan2(y, x) + psi),
        sp.sin(3 * sp.atan2(y, x) - psi),
        sp.cos(-2 * sp.atan2(y, x) + 2 * psi),
        sp.sin(sp.atan2(y, x)),
    ]:
        rew = rewrite_atan2(e)
        assert not rew.has(sp.atan2)
        f0, f1 = sp.lambdify((x, y, psi), e), sp.lambdify((x, y, psi), rew)
        # two formulas: each is within gamma_d times its own rounding scale of the exact value
        g0, g1 = gamma(rounding_depth(e)), gamma(rounding_depth(rew))
        s0 = sp.lambdify((x, y, psi), rounding_scale(e))
        s1 = sp.lambdify((x, y, psi), rounding_scale(rew))
        for _ in range(20):
            args = rng.uniform(-2, 2, 3)
            tol = g0 * s0(*args) + g1 * s1(*args)
            worst = max(worst, abs(f0(*args) - f1(*args)) / tol)
    agree(
        worst,
        SLACK,
        bound=1.0,
        label="atan2 rewrite / (gamma_d s + gamma_d' s')",
        why="each formula's gamma_d x rounding scale",
    )


def test_generated_c_is_readable_and_hoists_parameters() -> None:
    files = emit_c(full_g())
    src = files["lieavg_full_g.c"]
    assert src.startswith("/* Generated by lieavg-codegen")
    assert "Input hash: sha256:" in src.splitlines()[1]
    body = src[src.index("int lieavg_full_g_rhs_prepared") :]
    body = body[: body.index("\n}\n")]
    assert "atan2" not in body and "pow(" not in body
    assert "alpha" not in body and "eps" not in body  # parameters only via the cache k[]
    assert body.count("sin(") == 2 and body.count("cos(") == 2 and body.count("sqrt(") == 1
    prep = src[src.index("int lieavg_full_g_prepare") :]
    assert "sin(alpha)" in prep[: prep.index("\n}\n")]
    header = files["lieavg_full_g.h"]
    assert 'extern "C"' in header and "p[6] = nsun" in header and "x[0] = phi" in header


def test_piecewise_region_and_variants_match_sympy() -> None:
    model = full_piecewise()
    lib = build_lib(model)
    xs, p = sample(model, 400, seed=5)
    region = lib.lieavg_full_piecewise_region
    region.restype = ctypes.c_int
    sw = lib.lieavg_full_piecewise_switching
    rhs_region = lib.lieavg_full_piecewise_rhs_region
    s_ref = lambdified(model, model.switching)(xs, p)
    region_fns = {
        r.index: (
            sp.lambdify([model.states, model.params], list(r.rhs)),
            sp.lambdify([model.states, model.params], [rounding_scale(e) for e in r.rhs]),
        )
        for r in model.regions
    }
    seen = set()
    b_sw = rounding_bound(model.switching)
    s_sw = lambdified(model, [rounding_scale(e) for e in model.switching])(xs, p)
    b_reg = rounding_bound([e for r in model.regions for e in r.rhs])
    worst_sw = worst_reg = 0.0
    for i in range(len(xs)):
        xi, pi = np.ascontiguousarray(xs[i]), np.ascontiguousarray(p[i])
        s = np.zeros(2)
        sw(xi.ctypes.data_as(D), pi.ctypes.data_as(D), s.ctypes.data_as(D))
        worst_sw = max(worst_sw, np.max(scaled_error(s, s_ref[i], s_sw[i])))
        k = region(xi.ctypes.data_as(D), pi.ctypes.data_as(D))
        want = [
            r.index
            for r in model.regions
            if all((s_ref[i][j] > 0) == lit for j, lit in enumerate(r.lit))
        ]
        assert [k] == want
        seen.add(k)
        for r in model.regions:  # explicit region: that region's smooth rhs, even off its domain
            out = np.zeros(7)
            rc = rhs_region(ctypes.c_double(0.0), xi.ctypes.data_as(D), pi.ctypes.data_as(D),
                            ctypes.c_int(r.index), out.ctypes.data_as(D))  # fmt: skip
            assert rc == 0
            ref = np.array(region_fns[r.index][0](xs[i], p[i]), dtype=float)
            scale = np.array(region_fns[r.index][1](xs[i], p[i]), dtype=float)
            worst_reg = max(worst_reg, np.max(scaled_error(out, ref, scale)))
    assert seen == {0, 1, 2, 3}
    agree(
        worst_sw,
        SLACK * b_sw,
        bound=b_sw,
        label="switching C vs SymPy / rounding scale",
        why="2 gamma_d x first-order rounding scale",
    )
    agree(
        worst_reg,
        SLACK * b_reg,
        bound=b_reg,
        label="region rhs C vs SymPy / rounding scale",
        why="2 gamma_d x first-order rounding scale",
    )
    out = np.zeros(7)
    bad = rhs_region(ctypes.c_double(0.0), xs[0].ctypes.data_as(D), p[0].ctypes.data_as(D),
                     ctypes.c_int(7), out.ctypes.data_as(D))  # fmt: skip
    assert bad == -1


def test_templates_are_strict() -> None:
    import jinja2

    with pytest.raises(jinja2.UndefinedError):
        render("model.h.j2", model="m")


def test_ccompile_caches_and_reports_errors(tmp_path, monkeypatch) -> None:
    from lieavg.runtime.ccompile import CompilerError, find_compiler

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    src = {"f.c": "double f(double x);\ndouble f(double x) { return 2.0 * x; }\n"}
    lib1 = compile_shared(src)
    assert lib1.parent == tmp_path / "lieavg"
    mtime = lib1.stat().st_mtime_ns
    assert compile_shared(src) == lib1 and lib1.stat().st_mtime_ns == mtime  # reused
    f = ctypes.CDLL(str(lib1)).f
    f.restype, f.argtypes = ctypes.c_double, [ctypes.c_double]
    assert f(1.5) == 3.0
    assert compile_shared(src, flags=("-O0", "-shared", "-fPIC")) != lib1  # flags in the key
    with pytest.raises(CompilerError, match="error"):
        compile_shared({"g.c": "int g(void) { return undeclared; }\n"})
    assert not list((tmp_path / "lieavg").glob("*.tmp"))
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(CompilerError, match="no C compiler"):
        find_compiler()


def test_negative_powers_of_signed_bases_are_not_square_rooted() -> None:
    from lieavg.symbolic.codegen_common import prepare
    from lieavg.symbolic.model import OdeModel

    a = sp.Symbol("a", real=True)
    rhs = (1 / (x - y) ** 2 + a / (x**2 + y**2) ** sp.Rational(3, 2), x / (x**2 + y**2))
    prog = prepare(rhs, (x, y), (a,))
    names = [s.name for s, _ in prog.state]
    assert sorted(names) == ["inv0", "ir", "r"]  # (x^2+y^2)^-1 reuses ir; 1/(x-y) divides
    model = OdeModel("toy", "toy", sp.Symbol("t"), (x, y), (a,), rhs)
    lib = build_lib(model)
    out = np.zeros(2)
    xs, ps = np.array([0.3, 1.1]), np.array([0.7])
    lib.lieavg_toy_rhs(ctypes.c_double(0), xs.ctypes.data_as(D), ps.ctypes.data_as(D),
                       out.ctypes.data_as(D))  # fmt: skip
    want = sp.lambdify(((x, y), (a,)), list(rhs))(xs, ps)
    scale = np.array(sp.lambdify(((x, y), (a,)), [rounding_scale(e) for e in rhs])(xs, ps))
    b = rounding_bound(rhs)
    agree(
        scaled_error(out, np.array(want), scale),
        SLACK * b,
        bound=b,
        label="toy rhs C vs SymPy / rounding scale",
        why="2 gamma_d x first-order rounding scale",
    )
