"""Compile and call the generated Taylor integrators (ctypes; the GIL is released in C).

`TaylorIntegrator.run` has the signature of `integrate.Integrator.run` and returns the same
`Trajectory`; `run_batch` integrates many initial conditions in SIMD lanes (per-lane step
sizes, lanes refilled as trajectories finish), split over threads.
"""

from __future__ import annotations

import ctypes
import math
import os
from concurrent.futures import ThreadPoolExecutor
from functools import cache

import numpy as np

from lieavg.runtime import ccompile, isa
from lieavg.runtime.trajectory import Trajectory, from_interface, n_times, record_width
from lieavg.symbolic.names import has_attitude
from lieavg.symbolic.sources import COUNTS, options

_dptr = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_lptr = np.ctypeslib.ndpointer(dtype=np.int64, flags="C_CONTIGUOUS")
# -O3 lets the compiler vectorize the lane loops; -march (runtime.isa: native unless
# $LIEAVG_MARCH says otherwise) picks the SIMD width (the library cache is keyed by the flags as
# well as the source, and by the CPU for native code).
# -ffp-contract=fast: fused multiply-adds where the target has them (ISO C mode turns them off);
# -fno-math-errno: sqrt inline and sin/cos pairs as one sincos call (errno is never read);
# -fopenmp-simd with LIEAVG_OMP_SIMD: every lane loop is an `omp simd` loop (no OpenMP runtime).
BASE_FLAGS = ("-std=c99", "-O3", "-ffp-contract=fast", "-fno-math-errno", "-fopenmp-simd",
              "-DLIEAVG_OMP_SIMD", "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror",
              "-pedantic")  # fmt: skip


def taylor_flags() -> tuple[str, ...]:
    """Compiler flags of the Taylor kernels for the target instruction set (`runtime.isa`).

    With AVX-512, -mprefer-vector-width=512 puts 8 lanes of doubles in one register (GCC's
    default is 256 bits); elsewhere it has nothing to widen and is left out.
    """
    flags: tuple[str, ...] = (*BASE_FLAGS, f"-march={isa.march()}")
    if "avx512f" in isa.features():
        flags += ("-mprefer-vector-width=512",)
    return flags


# Lanes of the batch kernel: 8 (one AVX-512 register, two AVX2 ones, four SSE ones); the
# averaged models (no attitude, ~17 nodes: a small workspace) run twice that where the target
# has AVX-512, and 8 elsewhere, where 16 lanes were slower (docs/taylor.md, decisions).
DEFAULT_LANES = 8
SMALL_MODEL_LANES = 16


def default_lanes(m) -> int:
    """The lane count of a model's batch kernel by default (see SMALL_MODEL_LANES); ``m`` a
    `registry.ModelKey` or a model object."""
    wide = "avx512f" in isa.features()
    return SMALL_MODEL_LANES if wide and not has_attitude(m.state_names) else DEFAULT_LANES


# A batch whose estimated work is at least this many lane-steps (times (p/10)^2 at order p > 10)
# runs on a kernel compiled for its Taylor order (-DLIEAVG_FIXED_ORDER: constant loop bounds,
# recurrences fully unrolled, faster per step); smaller ones use the any-order kernel rather
# than wait for the compiler (a compile that grows as p^2, once: the library is cached; both
# measured in docs/taylor.md, decisions). Both give the same results to rounding (the sums are
# associated differently).
SPECIALIZE_MIN_LANE_STEPS = 5e6


# GCC only: its first instruction scheduler (off by default on x86-64), register-pressure aware,
# interleaves the unrolled kernel's independent sums: faster steps with the same results bit for
# bit, for a longer compile (docs/taylor.md, decisions).
GCC_SCHED_FLAGS = ("-fschedule-insns", "-fsched-pressure")


def _fixed_flags(order: int) -> tuple[str, ...]:
    sched = GCC_SCHED_FLAGS if ccompile.is_gcc() else ()
    return (*taylor_flags(), *sched, f"-DLIEAVG_FIXED_ORDER={order}")


def _load(source, flags=None):
    flags = taylor_flags() if flags is None else flags
    return ctypes.CDLL(str(ccompile.compile_shared(source.sources, flags=flags)))


class TaylorIntegrator:
    """A compiled Taylor integrator for one model (see ``symbolic.emit_taylor``).

    ``source`` is the one-lane source (used by `run`, `coefficients`, `rhs`); ``batch_source``
    the multi-lane one for `run_batch` (built lazily from ``model`` when not given).
    """

    def __init__(self, source, batch_source=None, model=None, real: str = "double",
                 lanes: int = DEFAULT_LANES):  # fmt: skip
        self.source = source
        self.lanes = lanes  # of the batch kernel
        self.model = source.model
        self.state_names = source.state_names
        self.param_names = source.param_names
        self.quad_names = source.quad_names
        self.ns, self.nq = len(source.state_names), len(source.quad_names)
        self.crossings = source.crossings
        self.real = real
        self._sfx = "" if real == "double" else "_ld"
        self._model_obj = model
        self._batch_source = batch_source
        self._batch_fn = None
        self._fixed_fns: dict[int, object] = {}
        self._lib = _load(source)
        self._fn = self._entry(self._lib)
        coeffs = getattr(self._lib, f"lieavg_{self.model}_taylor_coeffs")
        coeffs.restype = ctypes.c_int
        coeffs.argtypes = [_dptr, _dptr, ctypes.c_int, _dptr]
        self._coeffs = coeffs
        rhs = getattr(self._lib, f"lieavg_{self.model}_taylor_rhs")
        rhs.restype = ctypes.c_int
        rhs.argtypes = [_dptr, _dptr, _dptr]
        self._rhs = rhs
        info = np.zeros(6, dtype=np.int64)
        fn = getattr(self._lib, f"lieavg_{self.model}_taylor_info")
        fn.argtypes = [_lptr]
        fn(info)
        self.n_nodes, self.n_consts, _, self.max_order, self.real_bytes = map(int, info[:5])
        self.order_gain = int(info[5]) / 1000  # of the default order (emit_taylor.order_gain)

    def _entry(self, lib):
        fn = getattr(lib, f"lieavg_{self.model}_taylor{self._sfx}")
        fn.restype = ctypes.c_int
        fn.argtypes = [_dptr, ctypes.c_long, _dptr, ctypes.c_long, _dptr, _dptr, _dptr,
                       ctypes.c_long, _dptr, _lptr, _dptr]  # fmt: skip
        return fn

    # -- helpers ---------------------------------------------------------------------------------
    def params_vector(self, values: dict[str, float]) -> np.ndarray:
        missing = [n for n in self.param_names if n not in values]
        if missing:
            raise KeyError(f"missing parameters for {self.model}: {missing}")
        return np.array([float(values[n]) for n in self.param_names])

    def _pvec(self, params) -> np.ndarray:
        p = params if isinstance(params, np.ndarray) else self.params_vector(params)
        return np.ascontiguousarray(p, dtype=np.float64)

    def order_for(self, rtol: float, atol: float) -> int:
        """The Taylor order the integrator uses at this tolerance by default (see
        `emit_taylor.taylor_order`), within 2..max_order."""
        from lieavg.symbolic.emit_taylor import taylor_order

        return min(max(2, taylor_order(min(rtol, atol), self.order_gain)), self.max_order)

    def coefficients(self, y, params, order: int) -> np.ndarray:
        """Normalized Taylor coefficients (order + 1, ns + nq) of the solution through y."""
        out = np.zeros((order + 1) * (self.ns + self.nq))
        y0 = np.asarray(y, dtype=float)
        y = np.zeros(self.ns + self.nq)
        y[: len(y0)] = y0[: self.ns + self.nq]
        if self._coeffs(self._pvec(params), np.ascontiguousarray(y), order, out) != 0:
            raise ValueError(f"order must be in 1..{self.max_order}, got {order}")
        return out.reshape(order + 1, self.ns + self.nq)

    def rhs(self, y, params) -> np.ndarray:
        """The rhs and the quadrature integrands at y, from the decomposition (order 0)."""
        out = np.zeros(self.ns + self.nq)
        self._rhs(self._pvec(params), np.ascontiguousarray(y[: self.ns], dtype=float), out)
        return out

    # -- integration -----------------------------------------------------------------------------
    def _call(self, fn, y0s, p, p_stride, t1, t0, rtol, atol, hmax, max_steps, max_records, t_out,
              order):  # fmt: skip
        n = len(y0s)
        y = np.zeros((n, self.ns + self.nq))
        y[:, : self.ns] = y0s
        nrec = record_width(self.ns, self.nq, self.crossings)
        records = np.zeros((n, max_records, nrec))
        t_out = np.ascontiguousarray([] if t_out is None else t_out, dtype=np.float64)
        # NaN where a lane never reached a requested time (a stop), not a false zero state
        samples = np.full((n, max(len(t_out), 1), self.ns + self.nq), np.nan)
        counts = np.zeros((n, len(COUNTS)), dtype=np.int64)
        times = np.full((n, n_times(self.nq)), np.nan)
        opts = np.array(options(t0=t0, t1=t1, rtol=rtol, atol=atol, hmax=hmax, max_steps=max_steps,
                                max_records=max_records, order=order or 0))  # fmt: skip
        rc = fn(opts, n, p, p_stride, y, records, t_out, len(t_out),
                samples, counts, times)  # fmt: skip
        if rc == -2:
            raise ValueError(f"this kernel was compiled for another Taylor order than {order}")
        if rc != 0:
            raise MemoryError("the Taylor integrator could not allocate its workspace")
        p_order = order or self.order_for(rtol, atol)
        extra = {"integrator": "taylor", "order": min(p_order, self.max_order), "real": self.real}
        return [
            from_interface(
                model=self.model,
                state_names=self.state_names,
                quad_names=self.quad_names,
                crossings=self.crossings,
                t0=t0,
                y_end=y[m].copy(),
                records=records[m],
                samples=samples[m, : len(t_out)].copy(),
                counts=counts[m],
                times=times[m],
                extra=extra,
            )  # fmt: skip
            for m in range(n)
        ]

    def run(
        self,
        y0,
        params: dict[str, float] | np.ndarray,
        t1: float,
        *,
        t0: float = 0.0,
        rtol: float = 1e-12,
        atol: float = 1e-12,
        h0: float = 0.0,
        hmax: float = 0.0,
        max_steps: int = 100_000_000,
        max_records: int | None = None,
        t_out=None,
        taylor_order: int | None = None,
    ) -> Trajectory:
        """Integrate one initial condition (as `Integrator.run`; h0 is unused: the Taylor
        step comes from the coefficients). ``taylor_order`` overrides the order the tolerance
        gives (the Taylor series' order, not the model's averaging order)."""
        del h0
        order = taylor_order
        if max_records is None:
            max_records = (64 + int(abs(t1 - t0))) * len(self.crossings)
        y0s = np.asarray(y0, dtype=float)[None, : self.ns]
        return self._call(self._fn, y0s, self._pvec(params), 0, t1, t0, rtol, atol, hmax,
                          max_steps, max_records, t_out, order)[0]  # fmt: skip

    def run_batch(
        self,
        y0s,
        params: dict[str, float] | np.ndarray,
        t1: float,
        *,
        t0: float = 0.0,
        rtol: float = 1e-12,
        atol: float = 1e-12,
        hmax: float = 0.0,
        max_steps: int = 100_000_000,
        max_records: int | None = None,
        t_out=None,
        taylor_order: int | None = None,
        threads: int | None = None,
        specialize: bool | None = None,
    ) -> list[Trajectory]:
        """Integrate many initial conditions (rows of y0s) in SIMD lanes on ``threads`` threads
        (default: the CPUs available). ``params``: one set for all, or an array with one row
        per trajectory. ``specialize``: run on a kernel compiled for this Taylor order (True),
        on the any-order one (False), or decide from the estimated work (None, see
        `SPECIALIZE_MIN_LANE_STEPS`)."""
        order = taylor_order
        y0s = np.ascontiguousarray(np.atleast_2d(np.asarray(y0s, dtype=float))[:, : self.ns])
        n = len(y0s)
        if max_records is None:
            max_records = (64 + int(abs(t1 - t0))) * len(self.crossings)
        if isinstance(params, np.ndarray) and params.ndim == 2:
            pm = np.ascontiguousarray(params, dtype=np.float64)
            if pm.shape != (n, len(self.param_names)):
                raise ValueError(f"params must be ({n}, {len(self.param_names)}), got {pm.shape}")
            stride = pm.shape[1]
        else:
            pm, stride = self._pvec(params), 0
        p_order = min(max(2, order), self.max_order) if order else self.order_for(rtol, atol)
        if threads is None:
            threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
        threads = max(1, min(int(threads), n))
        est = np.zeros(0)  # estimated steps per trajectory, when a decision needs them
        if specialize is None or n > self.lanes:
            est = self._steps_estimate(y0s, pm, stride, p_order, abs(t1 - t0), rtol, atol)
        if specialize is None:
            # from the job alone (not from what is in the cache), so a run repeats bit for bit;
            # compiling the unrolled kernel takes ~p^2 (10 s at order 10, 40 s at 24, full_g)
            need = SPECIALIZE_MIN_LANE_STEPS * max(1.0, (p_order / 10) ** 2)
            specialize = bool(est.sum() >= need)
        if specialize:
            fn, order = self._fixed_entry(p_order), p_order
        else:
            fn = self._batch_entry()
        if n > self.lanes:  # lanes are refilled: the order of the trajectories matters
            chunks = _longest_first(est, threads)
        else:
            chunks = [np.arange(k, n, threads) for k in range(threads)]

        def work(idx):
            p = pm[idx] if stride else pm
            return self._call(fn, y0s[idx], np.ascontiguousarray(p), stride, t1, t0, rtol, atol,
                              hmax, max_steps, max_records, t_out, order)  # fmt: skip

        if len(chunks) == 1:
            parts = [work(chunks[0])]
        else:
            with ThreadPoolExecutor(len(chunks)) as ex:
                parts = list(ex.map(work, chunks))
        out: list[Trajectory] = [None] * n  # type: ignore[list-item]
        for idx, part in zip(chunks, parts, strict=True):
            for i, tr in zip(idx, part, strict=True):
                out[i] = tr
        return out

    def _steps_estimate(self, y0s, pm, stride, order, span, rtol, atol) -> np.ndarray:
        """span / first step of each trajectory (`step_estimate`): close to the steps a
        trajectory of full_g takes, more where the libration nears the separatrix (how close:
        docs/taylor.md, decisions)."""
        h = np.array([self.step_estimate(y, pm[i] if stride else pm, order, rtol, atol)
                      for i, y in enumerate(y0s)])  # fmt: skip
        ok = np.isfinite(h) & (h > 0)
        return np.where(ok, span / np.where(ok, h, 1.0), 0.0)

    def step_estimate(self, y, params, order: int, rtol: float, atol: float) -> float:
        """The integrator's first step from y at this order (the rule of the C driver:
        rho E^(1/order), rho from the last RHO_ORDERS coefficients). It leaves out the driver's
        cap for cut sine-cosine pairs (`taylor_decompose.trig_step_cap`), which the paper's
        models stay far from: the Sun's longitude turns by ~1e-5 rad a step, the cap ~1e-2."""
        from lieavg.symbolic.emit_taylor import RHO_ORDERS, local_error_log

        cf = self.coefficients(y, params, order)[:, : self.ns]
        xinf = float(np.abs(cf[0]).max())
        sc = 1.0 if rtol * xinf <= atol else xinf
        rho = math.inf
        for k in range(min(RHO_ORDERS, order)):
            m = float(np.abs(cf[order - k]).max()) or 1e-300
            rho = min(rho, (sc / m) ** (1 / (order - k)))
        return rho * math.exp(local_error_log(min(rtol, atol)) / order)

    def _fixed_entry(self, order: int):
        if order not in self._fixed_fns:
            self._fixed_fns[order] = self._entry(_load(self._batch_src(), _fixed_flags(order)))
        return self._fixed_fns[order]

    def _batch_src(self):
        if self._batch_source is None:
            from lieavg.symbolic import emit_taylor

            m = self._model_obj
            if hasattr(m, "kind"):  # a registry.ModelKey
                from lieavg.symbolic.registry import model_object

                m = model_object(m)
            self._batch_source = emit_taylor.taylor_source(
                m, real=self.real, lanes=self.lanes, with_coeffs=False
            )
        return self._batch_source

    def _batch_entry(self):
        if self._batch_fn is None:
            self._batch_fn = self._entry(_load(self._batch_src()))
        return self._batch_fn


def _longest_first(est: np.ndarray, threads: int) -> list[np.ndarray]:
    """Trajectory indices per thread: each, longest estimated first, to the thread with the
    least estimated work so far, so that the lanes' last refills are short ones and the threads
    finish together (a batch costs its longest lane; the plain order's cost: docs/taylor.md,
    decisions)."""
    load = [0.0] * threads
    parts: list[list[int]] = [[] for _ in range(threads)]
    for i in np.argsort(-est, kind="stable"):
        k = min(range(threads), key=lambda t: (load[t], len(parts[t])))  # ties: fewer first
        parts[k].append(int(i))
        load[k] += float(est[i])
    return [np.array(q, dtype=int) for q in parts if q]


@cache
def taylor_integrator(
    model_name,
    averaging_order: int | None = None,
    gg: bool = False,
    eps_order: int = 0,
    *,
    real: str = "double",
    lanes: int | None = None,
) -> TaylorIntegrator:
    """The compiled Taylor integrator of a named model (built once per process, cached on
    disk): ``model_name`` a `registry.ModelKey`, or a kind with the key's fields.
    ``averaging_order`` is the averaged model's (the Taylor order comes from the
    tolerance, or a run's ``taylor_order``); ``lanes`` those of the batch kernel (default:
    `default_lanes`)."""
    from lieavg.runtime.source_cache import source_of
    from lieavg.symbolic.registry import ModelKey, model_key

    key = (model_name if isinstance(model_name, ModelKey)
           else model_key(model_name, averaging_order, gg, eps_order))  # fmt: skip
    lanes = default_lanes(key) if lanes is None else lanes
    # the SymPy emission takes seconds (tens for the gravity-gradient averaged models): cached
    return _integrator_from(lambda kind, build: source_of(key, kind, build), key, real, lanes)


def model_taylor_integrator(m, *, real: str = "double", lanes: int = DEFAULT_LANES):
    """The compiled Taylor integrator of a model object (a `lieavg.System`'s), its sources
    cached by the model's equations."""
    from lieavg.runtime.source_cache import cached_source

    return _integrator_from(lambda kind, build: cached_source(m, kind, build), m, real, lanes)


def _integrator_from(source, model, real: str, lanes: int) -> TaylorIntegrator:
    """The single-lane and batch sources through ``source(kind, build)``, compiled."""

    def emit(**kw):
        from lieavg.symbolic import emit_taylor

        return lambda mm: emit_taylor.taylor_source(mm, real=real, **kw)

    single = source(f"taylor-{real}-1", emit(lanes=1))
    batch = source(f"taylor-{real}-{lanes}-nocoeffs", emit(lanes=lanes, with_coeffs=False))
    return TaylorIntegrator(single, batch, model=model, real=real, lanes=lanes)
