"""Derived symbolic results kept on disk, so that a command does not re-derive the model.

`disk_cached` wraps a pure function of hashable arguments: the first call in a process looks for
``$XDG_CACHE_HOME/lieavg/derived/<function>-<key>.json`` and derives only on a miss. The key
hashes the function's name, its arguments, the SymPy version and the code of the whole symbolic
package, so an edited derivation never reads a stale result. The files are data, never code
(`cache_codec`: no pickle, no eval); one that does not decode (cut short, edited, from another
layout) is derived again and replaced; files are written atomically. Processes that miss the
same key at once (xdist or Dask workers on a cold cache) take turns under a lock file in
``derived-locks/``: the first derives, the others read its file.
``LIEAVG_DERIVED_CACHE=0`` switches the disk cache off (every process derives).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.resources
import json
import os
from pathlib import Path


def cache_root() -> Path:
    """``$XDG_CACHE_HOME/lieavg`` (or ``~/.cache/lieavg``): every cache of lieavg lives here."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "lieavg"


class UntrustedCacheError(RuntimeError):
    """A cache folder or file that someone else could have written: its code is not run."""


def trusted_dir(path: Path) -> Path:
    """``path`` created (mode 0700) if missing, and refused unless it and the cache root belong
    to this user and are not writable by group or others: what is in them is compiled, loaded
    and evaluated, so whoever can write them could run code as this user."""
    root = cache_root()
    levels = [path]
    if path.is_relative_to(root):  # every level from the root down is made private
        levels = [root, *(root / Path(*path.relative_to(root).parts[: i + 1])
                          for i in range(len(path.relative_to(root).parts)))]  # fmt: skip
    for p in levels:
        if not p.exists():
            p.parent.mkdir(parents=True, exist_ok=True)
            with contextlib.suppress(FileExistsError):  # another process made it meanwhile
                p.mkdir(mode=0o700)
                os.chmod(p, 0o700)  # whatever the umask
        check_owned(p)
    return path


def check_owned(p: Path) -> None:
    """Refuse a file or folder that is not this user's or that group or others may write (a
    link is judged by what it points to)."""
    st = p.stat()
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise UntrustedCacheError(f"{p} belongs to another user: lieavg will not use it")
    if st.st_mode & 0o022:
        mode = f"{st.st_mode & 0o777:o}"
        raise UntrustedCacheError(f"{p} is writable by group or others (mode {mode}): lieavg "
                                  f"will not use it; chmod go-w {p}")  # fmt: skip


@functools.cache
def code_hash() -> str:
    """sha256 of the symbolic package's sources and the SymPy version."""
    from importlib.metadata import version

    h = hashlib.sha256(version("sympy").encode())
    root = importlib.resources.files("lieavg.symbolic")
    for p in sorted(root.iterdir(), key=lambda q: q.name):
        if p.name.endswith(".py"):
            h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def enabled() -> bool:
    return os.environ.get("LIEAVG_DERIVED_CACHE", "1") != "0"


def identity(*parts: object) -> str:
    """The one cache identity of lieavg: sha256 of the parts' repr (what a result is derived
    or generated from: a function's name and arguments, a model's fingerprint or key, the
    templates) and of `code_hash` (the symbolic package that derives and emits it). The
    derived results, the generated sources and the run folders key on it."""
    return hashlib.sha256(repr((parts, code_hash())).encode()).hexdigest()


def _path(name: str, args: tuple, kwargs: dict) -> Path:
    key = identity(name, args, sorted(kwargs.items()))
    return cache_root() / "derived" / f"{name}-{key[:32]}.json"


def _trusted_folder(path: Path) -> bool:
    """Whether the derived cache's folder may be read and written: what it holds becomes
    models whose C is compiled and run (see `trusted_dir`)."""
    try:
        trusted_dir(path.parent)
    except (OSError, UntrustedCacheError):
        return False
    return True


def _load(path: Path, check=None):
    from .cache_codec import decode

    try:
        check_owned(path)
        with open(path, "rb") as fh:
            value = decode(json.loads(fh.read()))
        if check is not None:
            check(value)
        return True, value
    except FileNotFoundError:
        return False, None
    except Exception:  # damaged, foreign or not ours in any way: derive again and replace it
        return False, None


def _store(path: Path, value: object) -> None:
    from .cache_codec import CodecError, encode

    try:
        data = json.dumps(encode(value), separators=(",", ":")).encode()
    except (CodecError, TypeError, ValueError):
        return  # a value without a data form: derived again next time
    from .files import write_atomic

    # a read-only or full cache only costs the next process a derivation
    with contextlib.suppress(OSError):
        write_atomic(path, data)


_HELD: set[Path] = set()  # the keys whose lock this process holds (a derivation within one)


@contextlib.contextmanager
def _turn(path: Path):
    """Hold the lock of path's key (`files.exclusive`); re-entered within this process
    without waiting. Without a usable lock folder the block runs unguarded."""
    from .files import exclusive

    if path in _HELD:
        yield
        return
    with contextlib.ExitStack() as held:
        try:
            lock = trusted_dir(cache_root() / "derived-locks") / f"{path.stem}.lock"
            held.enter_context(exclusive(lock))
        except (OSError, UntrustedCacheError):
            pass  # a read-only or untrusted cache: derive unguarded
        _HELD.add(path)
        try:
            yield
        finally:
            _HELD.discard(path)


def cached_result(name: str, args: tuple, compute, kwargs: dict | None = None, check=None):
    """The value of ``name(*args, **kwargs)`` from the disk cache, ``compute()`` on a miss
    (then stored). The key is the one `disk_cached` gives a function of that name, so a caller
    that must not import the function's module (SymPy) reads the same file. ``check(value)``
    raising makes a hit a miss (a file that decodes but is not usable). A cache folder that
    others could write is not used at all."""
    if not enabled():
        from .cache_codec import RawJSON

        value = compute()
        return value.data if isinstance(value, RawJSON) else value
    from .cache_codec import RawJSON

    path = _path(name, args, kwargs or {})
    usable = _trusted_folder(path)
    hit, value = _load(path, check) if usable else (False, None)
    if hit:
        return value
    with _turn(path) if usable else contextlib.nullcontext():
        hit, value = _load(path, check) if usable else (False, None)  # stored while we waited
        if hit:
            return value
        if usable:  # a damaged file goes first: compute() may read the same key again
            with contextlib.suppress(OSError):
                path.unlink()
        value = compute()
        if usable:
            _store(path, value)

    return value.data if isinstance(value, RawJSON) else value  # as a hit would return it


def disk_cached(fn):
    """Memoise ``fn`` in the process and on disk (see the module docstring). ``.uncached`` is
    ``fn`` itself: what a `cached_result` of the same key computes on a miss."""
    name = f"{fn.__module__.rsplit('.', 1)[-1]}.{fn.__qualname__}"

    @functools.cache
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        return cached_result(name, args, lambda: fn(*args, **kwargs), kwargs)

    wrapper.uncached = fn
    return wrapper


def derived(name: str, args: tuple, check=None):
    """The value of the `disk_cached` function ``name`` ("module.function" of the symbolic
    package) at ``args``: from the disk cache, or on a miss from that function, found by its
    name. A reader of a derived result (`series_numeric`, SymPy-free) thus names what derives
    it instead of importing it: the data flow has no import loop back to the derivation."""

    def compute():
        import importlib

        module, function = name.rsplit(".", 1)
        fn = getattr(importlib.import_module(f"{__package__}.{module}"), function)
        return fn.uncached(*args)

    return cached_result(name, args, compute, check=check)
