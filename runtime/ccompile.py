"""Compile C sources into a cached shared library (no shell; content-addressed cache).

The cache lives under ``$XDG_CACHE_HOME/lieavg`` (or ``~/.cache/lieavg``); the key is the
sha256 of the sources, the compiler's identity and the flags. The library is linked under a
temporary name in the cache folder and renamed into place, so concurrent runs never load a
half-written file.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from functools import cache
from pathlib import Path

from lieavg.symbolic.progress import report

DEFAULT_FLAGS = ("-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra", "-Werror", "-pedantic")


class CompilerError(RuntimeError):
    """No C compiler, or the compiler rejected the source (message has its stderr)."""


def cache_dir() -> Path:
    from lieavg.symbolic.derived_cache import cache_root

    return cache_root()


def find_compiler(cc: str | None = None) -> str:
    """Path of the C compiler: ``cc`` argument, $CC, then cc, gcc, clang."""
    for cand in [cc, os.environ.get("CC"), "cc", "gcc", "clang"]:
        if cand:
            path = shutil.which(cand)
            if path:
                return path
    raise CompilerError("no C compiler found (tried $CC, cc, gcc, clang); install one or set CC")


@cache
def _cpu_identity() -> str:
    """The processor's model and feature flags (a shared cache may serve several machines)."""
    import platform

    try:
        with open("/proc/cpuinfo") as fh:
            lines = [ln for ln in fh if ln.startswith(("model name", "flags"))]
        return "".join(sorted(set(lines)))
    except OSError:
        return platform.processor() + platform.machine()


@cache
def _compiler_identity(path: str) -> str:
    try:
        out = subprocess.run([path, "--version"], capture_output=True, text=True, check=False)
    except OSError as exc:  # pragma: no cover - which() found it
        raise CompilerError(f"cannot run the C compiler {path}: {exc}") from exc
    return path + "\n" + out.stdout


def raise_if_interrupted(proc: subprocess.CompletedProcess) -> None:
    """A compiler stopped by Ctrl-C (SIGINT reaches the whole process group) is the user's
    interrupt, not a failed compile: raise it as one."""
    import signal

    if proc.returncode in (-signal.SIGINT, 128 + signal.SIGINT):
        raise KeyboardInterrupt


def is_gcc(cc: str | None = None) -> bool:
    """Whether the C compiler is GCC (its --version names the FSF; clang's does not)."""
    return "Free Software Foundation" in _compiler_identity(find_compiler(cc))


def compile_shared(
    sources: dict[str, str],
    *,
    flags: Sequence[str] = DEFAULT_FLAGS,
    cc: str | None = None,
    libs: Sequence[str] = ("-lm",),
    out_dir: Path | None = None,
) -> Path:
    """Build {filename: text} (.c and .h) into a shared library and return its path.

    Files ending in .c are compiled; the rest are written next to them for #include.
    """
    compiler = find_compiler(cc)
    h = hashlib.sha256()
    h.update(_compiler_identity(compiler).encode())
    for f in list(flags) + list(libs):
        h.update(f.encode() + b"\0")
    if any("native" in f for f in flags):  # code for this CPU: never reuse it on another one
        h.update(_cpu_identity().encode())
    for name in sorted(sources):
        h.update(name.encode() + b"\0" + sources[name].encode() + b"\0")
    key = h.hexdigest()
    target_dir = Path(out_dir) if out_dir is not None else cache_dir()
    trusted_folder(target_dir)
    lib = target_dir / f"lib{key[:32]}.so"
    stamp = target_dir / f"lib{key[:32]}.sha256"  # the library's hash, written after it
    if lib.exists() and _intact(lib, stamp):
        return lib  # else damaged or not vouched for: built again below, renamed over it
    from lieavg.symbolic.files import exclusive

    # one build of a library at a time: an ensemble's threads or xdist workers that miss the
    # same library wait for the first build (without POSIX locks each builds; renames stay atomic)
    with exclusive(target_dir / f".{lib.stem}.lock"):
        if lib.exists() and _intact(lib, stamp):
            return lib  # built by another thread or process while this one waited
        _build(sources, compiler, flags, libs, target_dir, lib, stamp)
    return lib


def _build(sources, compiler, flags, libs, target_dir: Path, lib: Path, stamp: Path) -> None:
    _remove_stale(target_dir)
    with tempfile.TemporaryDirectory(prefix="lieavg-cc-", dir=target_dir) as tmp:
        tmpdir = Path(tmp)
        for name, text in sources.items():
            (tmpdir / name).write_text(text)
        c_files = [str(tmpdir / n) for n in sorted(sources) if n.endswith(".c")]
        if not c_files:
            raise CompilerError("no .c source given")
        fd, partial = tempfile.mkstemp(prefix=f".{lib.name}.", suffix=".tmp", dir=target_dir)
        os.close(fd)
        cmd = [compiler, *flags, "-I", str(tmpdir), *c_files, "-o", partial, *libs]
        report("compiling C", 0, 1)
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        report("compiling C", 1, 1)
        if proc.returncode != 0:
            os.unlink(partial)
            raise_if_interrupted(proc)
            raise CompilerError(f"{' '.join(cmd[:1])} failed:\n{proc.stderr.strip()}")
        if os.path.getsize(partial) == 0:  # a compiler that reports success and writes nothing
            os.unlink(partial)
            raise CompilerError(f"{cmd[0]} exited 0 but wrote no library")
        from lieavg.symbolic.files import write_atomic

        os.chmod(partial, 0o755)  # whatever the umask: a group-writable library is not trusted
        # the stamp first: whoever sees the library also sees its hash
        write_atomic(stamp, hashlib.sha256(Path(partial).read_bytes()).hexdigest())
        os.replace(partial, lib)


def trusted_folder(folder: Path) -> None:
    """`derived_cache.trusted_dir` as a CompilerError: code is compiled and loaded from here."""
    from lieavg.symbolic.derived_cache import UntrustedCacheError, trusted_dir

    try:
        trusted_dir(folder)
    except UntrustedCacheError as exc:
        raise CompilerError(str(exc)) from None


def refuse_an_untrusted_cache() -> None:
    """The CompilerError that compiling would raise later for a cache folder others can write
    (none without a compiler: the no-compiler fallback compiles nothing)."""
    try:
        find_compiler()
    except CompilerError:
        return
    trusted_folder(cache_dir())


def _intact(lib: Path, stamp: Path) -> bool:
    """The cached library is this user's, not writable by others, and has the content its
    builder recorded (a library cut short by a crash, or replaced, is rebuilt)."""
    from lieavg.symbolic.derived_cache import UntrustedCacheError, check_owned

    try:
        check_owned(lib)
        return stamp.read_text().strip() == hashlib.sha256(lib.read_bytes()).hexdigest()
    except (OSError, UntrustedCacheError):
        return False


STALE_AFTER_S = 3600.0  # a compile takes minutes at most: older temporaries are orphans


def _remove_stale(folder: Path) -> None:
    """Temporaries of compiles that were killed (partial libraries, build folders)."""
    import shutil
    import time

    now = time.time()
    stale = [*folder.glob(".lib*.so.*.tmp"), *folder.glob(".lib*.sha256.*.tmp"),
             *folder.glob("lieavg-cc-*")]  # fmt: skip
    for p in stale:
        try:
            if now - p.lstat().st_mtime > STALE_AFTER_S:
                shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
        except OSError:
            pass


def load(sources: dict[str, str], **kwargs: object) -> ctypes.CDLL:
    """compile_shared, then load the library with ctypes."""
    return ctypes.CDLL(str(compile_shared(sources, **kwargs)))  # type: ignore[arg-type]
