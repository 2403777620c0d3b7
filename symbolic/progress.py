"""Progress of long work (derivations, compiles, ensembles) for whoever is watching.

The work calls `report(stage, done, total)`; what is shown is set by `reporting(progress)`:
True a tqdm bar on stderr, False nothing, a callable(stage, done, total) is called, None
(the default) a bar when stderr is a terminal. One reporter per process (ensembles report from
their threads): a lock keeps the bars whole.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Callable

Reporter = Callable[[str, float, float | None], None]

_lock = threading.Lock()
_setting: object = None  # True, False, None (auto) or a callable


class _Bars:
    """One tqdm bar per stage on stderr; a new stage closes the last one."""

    def __init__(self):
        self.stage: str | None = None
        self.bar = None

    def __call__(self, stage: str, done: float, total: float | None) -> None:
        from tqdm import tqdm

        if stage != self.stage or self.bar is None:
            self.close()
            self.stage = stage
            self.bar = tqdm(
                total=total,
                desc=stage,
                file=sys.stderr,
                leave=False,
                dynamic_ncols=True,
                bar_format=_FORMAT if total else None,
            )
        self.bar.n = done
        self.bar.refresh()
        if total is not None and done >= total:
            self.close()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        self.bar, self.stage = None, None


_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {n:g}/{total:g} [{elapsed}<{remaining}]"
_bars = _Bars()


def _reporter() -> Reporter | None:
    if callable(_setting):
        return _setting  # type: ignore[return-value]
    if _setting is None:
        return _bars if sys.stderr.isatty() else None
    return _bars if _setting else None


def report(stage: str, done: float, total: float | None = None) -> None:
    """``done`` of ``total`` (None: unknown) units of ``stage`` are finished."""
    with _lock:
        r = _reporter()
        if r is not None:
            r(stage, float(done), None if total is None else float(total))


def check(progress: object) -> None:
    if not (progress is None or isinstance(progress, bool) or callable(progress)):
        raise TypeError(f"progress must be True, False, None or a callable(stage, done, "
                        f"total), not {type(progress).__name__}")  # fmt: skip


@contextlib.contextmanager
def reporting(progress: object):
    """Within: report to ``progress`` (see the module); the previous setting after."""
    global _setting
    check(progress)
    with _lock:
        old, _setting = _setting, progress
    try:
        yield
    finally:
        with _lock:
            _bars.close()
            _setting = old


def set_default(progress: object) -> None:
    """The process's setting outside any `reporting` block (the CLI's --quiet: False)."""
    global _setting
    check(progress)
    with _lock:
        _setting = progress
