"""The normal form with slowly varying gravity gradient: the orbit in the generator.

The frozen-orbit normal form (`lie.normalize` with gg) treats delta = eps^2 c2 / r^3 and theta
= atan2(y, x) - lam as constants. Along the orbit they move at rate eps relative to the
attitude. Here they are functions of the series time s = sqrt(2) t, and the normalization runs
in the extended phase space (s, S) with H_ext = K(psi, I; p(s)) + S:

    exp(L_chi) (K + S) = exp(L_chi) K + S + sum_{m>=1} L_chi^(m-1) (-D chi) / m!,

since L_chi S = {S, chi} = -d chi/ds = -D chi. D is the time derivative along the slow flow, a
derivation on the parameters:

    D delta = d1,  D d_k = d_(k+1),  D c2t = -2 s2t t1,  D s2t = 2 c2t t1,  D t_k = t_(k+1),

with d_k = d^k delta/ds^k and t_k = d^k theta/ds^k, new ring parameters of eps order k. The
terms -D chi keep the grade of chi and raise the eps order by one, so at each grade the
homological equation is solved again for each eps order up to K (the generator removes the
angle to order (N, K)). The normal form is angle-free, so the new action is conserved to that
order: J stays a constant of the averaged model, now the adiabatic invariant with its eps
corrections. The maps and the averaged observables are those of `lie.Normalization`, built from
the eps-dependent generators. K = 0 is the frozen normal form itself (`averaged.normalization`).

docs/averaging.md ("Slowly varying gravity gradient") has the orders of the neglected terms.
"""

from __future__ import annotations

from fractions import Fraction

import flint

from .lie import GG_PARAMS, Normalization, _check_h0, _phi1, gg_ring, remove_angle
from .series import PoissonSeries, SeriesRing
from .series_numeric import check_eps_order


def derivative_params(eps_order: int) -> tuple[str, ...]:
    """The ring names of the slow derivatives d^k delta/ds^k, d^k theta/ds^k, k = 1..K."""
    return tuple(f"d{k}" for k in range(1, eps_order + 1)) + tuple(
        f"t{k}" for k in range(1, eps_order + 1)
    )


def slow_ring(eps_order: int, delta_weight: object = 1) -> SeriesRing:
    """The gravity-gradient ring plus the slow derivatives (d_k weighted as delta)."""
    base = gg_ring(delta_weight)
    if eps_order == 0:
        return base
    w = base.weights[base.params.index("delta")]
    names = derivative_params(eps_order)
    weights = {"delta": w} | {n: w for n in names if n.startswith("d")}
    # a ring that keeps no term above eps order K: products never form one
    return SeriesRing(GG_PARAMS + names, weights, {n: int(n[1:]) for n in names}, eps_order)


def eps_degrees(ring: SeriesRing) -> tuple[int, ...]:
    """The eps order of each ring parameter (k for d_k and t_k, 0 otherwise)."""
    if ring.eps_max is not None:
        return ring.eps_degrees
    return tuple(int(p[1:]) if p[0] in "dt" and p[1:].isdigit() else 0 for p in ring.params)


def truncate_eps(
    f: PoissonSeries, eps_order: int, degrees: tuple[int, ...] | None = None
) -> PoissonSeries:
    """f without the monomials of eps order above ``eps_order`` (``degrees``: each ring
    parameter's eps order; default `eps_degrees`). A ring with eps orders holds them in its
    keys: the components above are dropped whole."""
    R = f.ring
    if R.eps_max is not None:
        if eps_order >= R.eps_max:
            return f
        return PoissonSeries(R, {g: c for g, c in f.comps.items() if g % R.M <= eps_order},
                             f.shift)  # fmt: skip
    deg = eps_degrees(f.ring) if degrees is None else degrees
    if not any(deg):
        return f
    ctx = f.ring.ctx
    out = {}
    for g, pair in f.comps.items():
        kept = []
        for poly in pair:
            d = poly.to_dict()
            keep = {e: c for e, c in d.items() if _eps(e, deg) <= eps_order}
            kept.append(poly if len(keep) == len(d) else ctx.from_dict(keep))
        out[g] = (kept[0], kept[1])
    return PoissonSeries(f.ring, out, f.shift)


def _eps(exps: tuple[int, ...], deg: tuple[int, ...]) -> int:
    return sum(k * e for k, e in zip(deg, exps[2:], strict=True) if k)


Images = list[tuple[int, flint.fmpq_mpoly]]


def time_derivative(
    f: PoissonSeries,
    eps_order: int,
    images: Images | None = None,
    degrees: tuple[int, ...] | None = None,
) -> PoissonSeries:
    """D f = sum_p (df/dp) D p, truncated at eps order ``eps_order``; ``images``: [(variable
    index, D of that parameter)] (default: the sail's, `_parameter_images`, which keep the
    grade; other images may raise it, and the result is then regrouped by grade)."""
    R = f.ring
    regroup = images is not None
    images = _parameter_images(R, eps_order) if images is None else images
    shift = _key_shift(R, images) if R.eps_max is not None else None
    top = min(eps_order, R.eps_max) if R.eps_max is not None else eps_order
    out: dict[int, tuple[flint.fmpq_mpoly, flint.fmpq_mpoly]] = {}
    for g, (re, im) in f.comps.items():
        if shift is not None and g % R.M + 1 > top:
            continue  # D raises the eps order by one: above the order kept
        acc_r, acc_i = re - re, im - im
        for var, image in images:
            acc_r = acc_r + re.derivative(var) * image
            acc_i = acc_i + im.derivative(var) * image
        out[g if shift is None else g + shift] = R.reduce((acc_r, acc_i))
    D = PoissonSeries(R, out, f.shift)
    if shift is not None:
        return D
    if regroup:  # each component rebuilt by its own grade and summed: they may share terms
        D = R.zero()
        for re, im in out.values():
            terms = {e: (c, 0) for e, c in re.to_dict().items()}
            for e, c in im.to_dict().items():
                terms[e] = (terms.get(e, (0, 0))[0], c)
            D = D + R.from_dict(terms, f.shift)
    return truncate_eps(D, eps_order, degrees)


def _key_shift(R: SeriesRing, images: Images) -> int | None:
    """The change of key that D makes, where every image changes a parameter's key by the
    same amount (one eps order, and the same grade); None where not."""
    shifts = set()
    for var, image in images:
        before = [0] * (2 + len(R.params))
        before[var] = 1
        for e in image.to_dict():
            shifts.add(R.key(tuple(int(x) for x in e)) - R.key(tuple(before)))
    if len(shifts) != 1:
        return None
    shift = shifts.pop()
    return shift if shift % R.M == 1 else None


def _parameter_images(R: SeriesRing, eps_order: int) -> list[tuple[int, flint.fmpq_mpoly]]:
    """[(variable index, D of that parameter as a polynomial)] for the ring's parameters."""
    gens = dict(zip(R.params, R.ctx.gens()[2:], strict=True))

    def var(name: str) -> int:
        return 2 + R.params.index(name)

    out = []
    if eps_order >= 1:
        out.append((var("delta"), gens["d1"]))
        out.append((var("c2t"), -2 * gens["s2t"] * gens["t1"]))
        out.append((var("s2t"), 2 * gens["c2t"] * gens["t1"]))
    for k in range(1, eps_order):
        out.append((var(f"d{k}"), gens[f"d{k + 1}"]))
        out.append((var(f"t{k}"), gens[f"t{k + 1}"]))
    return out


def normalize_slow(
    H: PoissonSeries,
    order: object,
    eps_order: int,
    images: Images | None = None,
    degrees: tuple[int, ...] | None = None,
) -> Normalization:
    """Normalize H(psi, I; p(s)) to grade N + 1 and eps order K in the extended phase space.

    H is a series of `slow_ring(K)` without derivative parameters (the frozen Hamiltonian);
    the generators chi_(n, k) remove the angle at grade n + 1, eps order k. Another ring
    gives its parameters' time derivatives (``images``, as `time_derivative` takes them) and
    eps orders (``degrees``)."""
    N = Fraction(str(order))
    K = check_eps_order(eps_order)
    H = truncate_eps(H.truncate(N + 1), K, degrees)
    _check_h0(H)

    def transform(H: PoissonSeries, chi: PoissonSeries) -> PoissonSeries:
        D_chi = time_derivative(chi, K, images, degrees)
        H = H.exp_lie(chi, N + 1) + _phi1(-D_chi, chi, N + 1)
        return truncate_eps(H, K, degrees)

    # each pass at a grade leaves only terms of one eps order higher there
    gens, nf = remove_angle(H, N, transform, passes=K + 1)
    return Normalization(H.ring, N, H, gens, nf, "zero_average")
