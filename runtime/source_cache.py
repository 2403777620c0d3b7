"""Generated integrator sources cached on disk: keyed by everything a source depends on (the
model's equations, or its identity plus the code that derives them), in a folder only this
user can write, since its C is compiled and run."""

from __future__ import annotations

from functools import cache

from lieavg.runtime import ccompile


@cache
def generation_inputs() -> tuple:
    """What every generated source depends on besides its model and the symbolic package
    (which `derived_cache.identity` covers): the templates, and the libraries the emission
    reads (scipy's DOP853 tables, jinja2 that renders the templates)."""
    import importlib.resources
    from importlib.metadata import version

    root = importlib.resources.files("lieavg.templates")
    templates = tuple((p.name, p.read_text()) for p in sorted(root.iterdir(), key=lambda q: q.name)
                      if p.name.endswith(".j2"))  # fmt: skip
    return templates, tuple(version(name) for name in ("scipy", "jinja2"))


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

    from lieavg.symbolic.files import write_atomic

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
    from lieavg.symbolic.derived_cache import identity

    key = identity("source", kind, GENERATOR_VERSION, m.fingerprint(), generation_inputs())
    path = _source_path(key)
    src = _read_source(path)
    if src is None:
        from lieavg.symbolic.progress import report

        report(f"emitting C ({kind})", 0, 1)
        src = (build or emit_integrator.integrator_source)(m)
        report(f"emitting C ({kind})", 1, 1)
        _write_source(path, src)
    return src


def _identity_key(kind: str, key) -> str:
    """A source's cache key from the model's identity instead of its equations: the identity,
    the symbolic package's code (which derives the equations and emits the C) and the
    templates determine the source as fully as the equations do."""
    from lieavg.symbolic.derived_cache import identity

    return "id-" + identity("source-of-key", kind, key, generation_inputs())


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
