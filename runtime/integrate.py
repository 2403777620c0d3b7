"""Compile and call the generated DOP853 integrators (ctypes; the GIL is released in C), and
`integrator`, the compiled integrator of a named model (or the no-compiler fallback)."""

from __future__ import annotations

import ctypes
from functools import cache

import numpy as np

from lieavg.runtime import ccompile
from lieavg.runtime.source_cache import cached_source, source_of
from lieavg.runtime.trajectory import (
    STOP_REASONS,
    Trajectory,
    from_interface,
    n_times,
    record_width,
)
from lieavg.symbolic.sources import COUNTS, options

# the default flags with -O3: its stage loops are faster than at -O2 (docs/taylor.md, decisions)
INTEGRATOR_FLAGS = tuple("-O3" if f == "-O2" else f for f in ccompile.DEFAULT_FLAGS)
_dptr = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_lptr = np.ctypeslib.ndpointer(dtype=np.int64, flags="C_CONTIGUOUS")


class Integrator:
    """A compiled integrator for one model (see ``symbolic.emit_integrator``)."""

    def __init__(self, source):
        self.source = source
        self.model = source.model
        self.state_names = source.state_names
        self.param_names = source.param_names
        self.quad_names = source.quad_names
        self.ns, self.nq = len(source.state_names), len(source.quad_names)
        self.crossings = source.crossings
        lib = ctypes.CDLL(str(ccompile.compile_shared(source.sources, flags=INTEGRATOR_FLAGS)))
        fn = getattr(lib, f"lieavg_{self.model}_integrate")
        fn.restype = ctypes.c_int
        fn.argtypes = [_dptr, _dptr, _dptr, _dptr, _dptr, ctypes.c_long, _dptr, _lptr, _dptr]
        self._fn = fn
        self._lib = lib

    def params_vector(self, values: dict[str, float]) -> np.ndarray:
        missing = [n for n in self.param_names if n not in values]
        if missing:
            raise KeyError(f"missing parameters for {self.model}: {missing}")
        return np.array([float(values[n]) for n in self.param_names])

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
    ) -> Trajectory:
        p = params if isinstance(params, np.ndarray) else self.params_vector(params)
        y = np.zeros(self.ns + self.nq)
        y[: self.ns] = np.asarray(y0, dtype=float)
        if max_records is None:
            # at most one crossing of each kind per time unit
            max_records = (64 + int(abs(t1 - t0))) * len(self.crossings)
        records = np.zeros((max_records, record_width(self.ns, self.nq, self.crossings)))
        t_out = np.ascontiguousarray([] if t_out is None else t_out, dtype=np.float64)
        # NaN where the run never reached a requested time (a stop), not a false zero state
        samples = np.full((max(len(t_out), 1), self.ns + self.nq), np.nan)
        counts = np.zeros(len(COUNTS), dtype=np.int64)
        times = np.full(n_times(self.nq), np.nan)
        opts = np.array(options(t0=t0, t1=t1, rtol=rtol, atol=atol, h0=h0, hmax=hmax,
                                max_steps=max_steps, max_records=max_records))  # fmt: skip
        self._fn(opts, np.ascontiguousarray(p, dtype=np.float64), y, records.ravel(), t_out,
                 len(t_out), samples.ravel(), counts, times)  # fmt: skip
        return from_interface(
            model=self.model, state_names=self.state_names, quad_names=self.quad_names,
            crossings=self.crossings, t0=t0, y_end=y, records=records,
            samples=samples[: len(t_out)].copy(), counts=counts, times=times,
        )  # fmt: skip


@cache
def integrator(
    model_name, averaging_order: int | None = None, gg: bool = False, eps_order: int = 0
) -> Integrator:
    """The compiled integrator of a named model (built once per process, cached on disk):
    ``model_name`` a `registry.ModelKey`, or a kind with ``averaging_order`` (the averaged
    model's), ``gg`` and ``eps_order`` (its slow-rate order)."""
    from lieavg.symbolic.registry import ModelKey, model_key, model_object

    key = (model_name if isinstance(model_name, ModelKey)
           else model_key(model_name, averaging_order, gg, eps_order))  # fmt: skip
    try:
        return Integrator(source_of(key))
    except ccompile.CompilerError as exc:
        if "no C compiler" not in str(exc):
            raise
        from lieavg.runtime.fallback import FallbackIntegrator

        return FallbackIntegrator(model_object(key), reason=str(exc))


__all__ = ["INTEGRATOR_FLAGS", "STOP_REASONS", "Integrator", "Trajectory", "cached_source",
           "integrator", "source_of"]  # fmt: skip
