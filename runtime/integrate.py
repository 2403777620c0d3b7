"""Compile and call the generated DOP853 integrators (ctypes; the GIL is released in C)."""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from lieavg.runtime import ccompile

STOP_REASONS = ("done", "guard", "max_steps", "step_underflow", "records_full", "rhs_error",
                "nonfinite")  # fmt: skip
# the default flags with -O3: the stage loops of the integrator gain ~15 % over -O2
INTEGRATOR_FLAGS = tuple("-O3" if f == "-O2" else f for f in ccompile.DEFAULT_FLAGS)
_dptr = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
_lptr = np.ctypeslib.ndpointer(dtype=np.int64, flags="C_CONTIGUOUS")


@dataclass
class Trajectory:
    """One integration: final state, Sigma records and counters (times in the model's units)."""

    model: str
    state_names: tuple[str, ...]
    quad_names: tuple[str, ...]
    t0: float
    t_end: float
    y_end: np.ndarray
    records: np.ndarray  # (n, 1 + ns + 2 nq): t, state, quadratures, integrands at Sigma
    samples: np.ndarray  # (n_out, n_states + n_quad) at the requested times
    stop_reason: str
    steps: int
    rejected: int
    nfev: int
    phi_upcrossings: int = 0
    t_first_up: float = float("nan")
    t_last_up: float = float("nan")
    region_switches: int = 0
    final_region: int = 0
    extra: dict = field(default_factory=dict)

    def state(self, name: str) -> float:
        return float(self.y_end[self.state_names.index(name)])

    def quad_average(self, name: str) -> float:
        """Time average of a quadrature integrand over [t0, t_end]."""
        i = len(self.state_names) + self.quad_names.index(name)
        return float(self.y_end[i] / (self.t_end - self.t0))

    def period_average(self, name: str) -> float:
        """Average of a quadrature integrand over the whole attitude periods of the run
        (between the first and the last upward zero crossing of Phi): no windowing error."""
        if self.phi_upcrossings < 2:
            return float("nan")
        k = self.quad_names.index(name)
        dq = self.extra["quad_last_up"][k] - self.extra["quad_first_up"][k]
        return float(dq / (self.t_last_up - self.t_first_up))

    @property
    def omega_measured(self) -> float:
        """Attitude angular frequency from the upward zero crossings of Phi."""
        if self.phi_upcrossings < 2:
            return float("nan")
        return 2 * np.pi * (self.phi_upcrossings - 1) / (self.t_last_up - self.t_first_up)


class Integrator:
    """A compiled integrator for one model (see ``symbolic.emit_integrator``)."""

    def __init__(self, source):
        self.source = source
        self.model = source.model
        self.state_names = source.state_names
        self.param_names = source.param_names
        self.quad_names = source.quad_names
        self.ns, self.nq = len(source.state_names), len(source.quad_names)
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
            max_records = 64 + int(abs(t1 - t0))  # at most one crossing per time unit
        records = np.zeros((max_records, 1 + self.ns + 2 * self.nq))
        t_out = np.ascontiguousarray([] if t_out is None else t_out, dtype=np.float64)
        samples = np.zeros((max(len(t_out), 1), self.ns + self.nq))
        counts = np.zeros(8, dtype=np.int64)
        times = np.full(3 + 2 * self.nq, np.nan)
        opts = np.array([t0, t1, rtol, atol, h0, hmax, float(max_steps), float(max_records)])
        self._fn(opts, np.ascontiguousarray(p, dtype=np.float64), y, records.ravel(), t_out,
                 len(t_out), samples.ravel(), counts, times)  # fmt: skip
        return Trajectory(
            model=self.model,
            state_names=self.state_names,
            quad_names=self.quad_names,
            t0=t0,
            t_end=float(times[0]),
            y_end=y,
            records=records[: counts[3]].copy(),
            samples=samples[: len(t_out)].copy(),
            stop_reason=STOP_REASONS[int(counts[4])],
            steps=int(counts[0]),
            rejected=int(counts[1]),
            nfev=int(counts[2]),
            phi_upcrossings=int(counts[5]),
            t_first_up=float(times[1]),
            t_last_up=float(times[2]),
            region_switches=int(counts[6]),
            final_region=int(counts[7]),
            extra={
                "quad_first_up": times[3 : 3 + self.nq].copy(),
                "quad_last_up": times[3 + self.nq :].copy(),
            },
        )


@cache
def _generator_code() -> dict[str, str]:
    """The symbolic package's modules: an emitter changed in place (a checkout, an upgrade
    without a version bump) must not be served its predecessor's cached output."""
    import importlib.resources

    root = importlib.resources.files("lieavg.symbolic")
    return {p.name: p.read_text() for p in sorted(root.iterdir(), key=lambda q: q.name)
            if p.name.endswith(".py")}  # fmt: skip


def _source_path(key: str):
    """Where a generated source is cached: a folder only this user can write (its C is
    compiled and run)."""
    folder = ccompile.cache_dir() / "sources"
    ccompile.trusted_folder(folder)
    return folder / f"{key}.json"


def _read_source(path):
    """The cached `IntegratorSource` at ``path``, or None (absent, unreadable, another layout)."""
    import json

    from lieavg.symbolic.sources import IntegratorSource

    try:
        fields = json.loads(path.read_text())
        for name in ("state_names", "param_names", "quad_names"):
            fields[name] = tuple(fields[name])
        return IntegratorSource(**fields)
    except (OSError, ValueError, TypeError):
        return None


def _write_source(path, src) -> None:
    import dataclasses
    import json

    from lieavg.runtime.rundir import write_atomic

    write_atomic(path, json.dumps(dataclasses.asdict(src)).encode())


def cached_source(m, kind: str = "dop853", build=None):
    """The integrator source of model ``m`` (``kind`` names the generator, ``build`` makes it;
    default: the DOP853 integrator), from the on-disk cache when its inputs match.

    Emitting C for the large averaged models with gravity-gradient terms takes tens of seconds
    of SymPy work; the key is the hash of everything the source depends on (model equations,
    templates, the code of the symbolic package that emits it), so a changed input never
    reuses a stale file.
    """
    from lieavg.symbolic import emit_integrator
    from lieavg.symbolic.codegen_common import GENERATOR_VERSION, sha256_text
    from lieavg.symbolic.emit_c import template_sources

    key = sha256_text(
        kind, GENERATOR_VERSION, m.name, m.states, m.params, m.rhs, m.observables, m.switching,
        [(r.name, r.index, r.lit, r.rhs, r.srp) for r in m.regions],
        template_sources(None), _generator_code(),
    )  # fmt: skip
    path = _source_path(key)
    src = _read_source(path)
    if src is None:
        src = (build or emit_integrator.integrator_source)(m)
        _write_source(path, src)
    return src


def _identity_key(kind: str, key) -> str:
    """A source's cache key from the model's identity instead of its equations: the identity,
    the symbolic package's code (which derives the equations and emits the C) and the
    templates determine the source as fully as the equations do."""
    import hashlib
    import importlib.resources
    from importlib.metadata import version

    from lieavg.symbolic.derived_cache import code_hash

    libs = [version(name) for name in ("scipy", "jinja2")]  # DOP853 tables, the templates' engine
    h = hashlib.sha256(repr((kind, key, libs)).encode() + code_hash().encode())
    root = importlib.resources.files("lieavg.templates")
    for p in sorted(root.iterdir(), key=lambda q: q.name):
        if p.name.endswith(".j2"):
            h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return "id-" + h.hexdigest()


def source_of(key, kind: str = "dop853", build=None):
    """The integrator source of the model named by ``key`` (a `registry.ModelKey`): from the
    identity-keyed cache without building the model (no SymPy), else through `cached_source`."""
    path = _source_path(_identity_key(kind, key))
    src = _read_source(path)
    if src is None:
        from lieavg.symbolic.registry import model_object

        src = cached_source(model_object(key), kind, build)
        _write_source(path, src)
    return src


@cache
def integrator(model_name: str, order: int | None = None, gg: bool = False) -> Integrator:
    """The compiled integrator of a named model (built once per process, cached on disk);
    ``order``: the averaging order of the averaged model."""
    from lieavg.symbolic.registry import model_key, model_object

    key = model_key(model_name, order, gg)
    try:
        return Integrator(source_of(key))
    except ccompile.CompilerError as exc:
        if "no C compiler" not in str(exc):
            raise
        from lieavg.runtime.fallback import FallbackIntegrator

        return FallbackIntegrator(model_object(key), reason=str(exc))
