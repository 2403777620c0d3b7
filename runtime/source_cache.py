"""Generated integrator sources cached on disk: keyed by everything a source depends on (the
model's equations, or its identity plus the code that derives them), in a folder only this
user can write, since its C is compiled and run."""

from __future__ import annotations

from functools import cache

from lieavg.runtime import ccompile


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
        for name in ("state_names", "param_names", "quad_names", "crossings"):
            fields[name] = tuple(fields[name])
        return IntegratorSource(**fields)
    except (OSError, ValueError, TypeError, KeyError):  # a damaged file: built again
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
    from lieavg.symbolic.codegen_common import GENERATOR_VERSION
    from lieavg.symbolic.emit_c import template_sources
    from lieavg.symbolic.hashing import sha256_text

    key = sha256_text(kind, GENERATOR_VERSION, m.fingerprint(), template_sources(None),
                      _generator_code())  # fmt: skip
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
