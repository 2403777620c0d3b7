"""The ranges of the values a user gives, stated once for the CLI and the Python API alike.

The sail and orbit are checked by `runtime.case`; this module holds the rest: orders,
tolerances, spans, output folders and scheduler addresses. Every check raises `UsageError`
naming the option, the value and what is allowed, before any work starts or anything is
written.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from lieavg.runtime.errors import UsageError

MAX_ORDER = 200  # averaging order: beyond it the normalization takes hours and the terms ~1e-100
TOL_RANGE = (1e-15, 1e-3)  # below: under the rounding of double; above: not an accurate run
MAX_YEARS = 100.0  # a crossing record per orbit: ~4e5 rows per trajectory at 100 years


def _given(name: str, value) -> str:
    """How a message names the value: ``--flag 5`` for an option, ``keyword=5`` for the API's
    keyword (the CLI writes the keyword back as its flag, `cli.in_cli_terms`)."""
    return f"{name} {value!r}" if name.startswith("-") else f"{name}={value!r}"


def order(value, name: str = "--order", minimum: int = 0) -> int:
    import operator

    try:
        n = operator.index(value)  # int and numpy integers, not floats or bools
    except TypeError:
        n = None
    if isinstance(value, bool) or n is None or not minimum <= n <= MAX_ORDER:
        raise UsageError(f"{_given(name, value)}: allowed integers {minimum}..{MAX_ORDER}")
    return n


def eps_order(value, name: str = "--eps-order", *, gg: bool = True,
              fix: str = "add --gg") -> int:  # fmt: skip
    """The eps order K of the slowly varying normal form (`symbolic.adiabatic`), checked by
    `series_numeric.check_eps_order` (the one statement of its range and of its need for the
    gravity-gradient terms) and reported in the user's terms: K > 0 where they are off (``gg``
    false) gets the ``fix`` that turns them on."""
    from lieavg.symbolic.series_numeric import MAX_EPS_ORDER, check_eps_order

    try:
        K = check_eps_order(value)
    except ValueError:
        raise UsageError(
            f"{_given(name, value)}: allowed integers 0..{MAX_EPS_ORDER} "
            "(the order in eps of the slow-rate corrections)"
        ) from None
    try:
        check_eps_order(K, gg)
    except ValueError:
        raise UsageError(
            f"{_given(name, value)} corrects the gravity-gradient terms: {fix}"
        ) from None
    return K


def tolerance(value, name: str = "--tol") -> float:
    lo, hi = TOL_RANGE
    if not _real(value) or not lo <= value <= hi:
        raise UsageError(f"{_given(name, value)}: allowed [{lo:g}, {hi:g}]")
    return float(value)


def years(value, name: str = "--years", maximum: float = MAX_YEARS) -> float:
    if not _real(value) or not 0 < value <= maximum:
        raise UsageError(f"{_given(name, value)}: allowed (0, {maximum:g}] years")
    return float(value)


MAX_OUTPUT_TIMES = 10_000_000  # 10^7 rows of states: about a GB of samples


def output_times(values, span: float, name: str = "t_eval", unit: str = " s") -> np.ndarray:
    """Output times from the start, as an array: finite, nondecreasing, within [0, span]
    (``unit``: how the message writes the times' unit)."""
    try:
        ts = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise UsageError(f"{name}: numbers (times from the start), not {values!r}") from None
    if ts.ndim == 0:
        ts = ts.reshape(1)
    if ts.ndim != 1 or not len(ts):
        raise UsageError(f"{name}: a nonempty list of times, not an array of shape {ts.shape}")
    if len(ts) > MAX_OUTPUT_TIMES:
        raise UsageError(f"{name}: {len(ts)} times; at most {MAX_OUTPUT_TIMES}")
    if not np.all(np.isfinite(ts)):
        raise UsageError(f"{name}: every time must be finite")
    if np.any(np.diff(ts) < 0):
        raise UsageError(f"{name}: times must be nondecreasing")
    if ts[0] < 0 or ts[-1] > span * (1 + 1e-15):
        raise UsageError(f"{name}: times from {ts[0]:g} to {ts[-1]:g}{unit}; allowed "
                         f"[0, {span:g}]{unit}, the run's span")  # fmt: skip
    return np.minimum(ts, span)


def _real(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float) and math.isfinite(value)


def out_folder(
    text,
    name: str = "--out",
    *,
    force: bool | None = None,
    marker: str | tuple[str, ...] | None = None,
):
    """The output folder, refused before any work if it cannot be one: an empty name, an
    existing file, a place this user cannot create or write, or (without ``force``) a
    non-empty folder that holds no ``marker`` (globs) of an earlier lieavg output. ``force``
    None: the command has no --force."""
    if text is None or str(text).strip() == "":
        raise UsageError(f"{name}: an empty path names no folder")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{name} {path}: exists and is not a folder")
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not _can_create_in(probe):
        raise UsageError(f"{name} {path}: {probe} is not a writable folder")
    markers = (marker,) if isinstance(marker, str) else tuple(marker or ())
    ours = path.is_dir() and any(any(path.glob(m)) for m in markers)
    if path.is_dir() and any(path.iterdir()) and not force and not ours:
        what = f"no lieavg {markers[0]}" if markers else "files"
        hint = "pass --force to write into it" if force is not None else \
            "choose another folder or remove it"  # fmt: skip
        raise UsageError(f"{name} {path}: folder is not empty and holds {what}; {hint}")
    return path


def out_file(text, name: str = "--out", *, suffix: str, ours=None) -> Path:
    """An output file, refused before any work: an empty name, a wrong suffix, a folder, a
    place this user cannot write, or an existing file that ``ours(path)`` does not recognise
    as an earlier output of the same command (it is then replaced)."""
    if text is None or str(text).strip() == "":
        raise UsageError(f"{name}: an empty path names no file")
    path = Path(text)
    if path.suffix != suffix:
        raise UsageError(f"{name} {path}: the file name must end in {suffix}")
    if path.is_dir():
        raise UsageError(f"{name} {path}: is a folder, not a {suffix} file")
    if path.exists() and not (ours and ours(path)):
        raise UsageError(f"{name} {path}: exists and is not an earlier lieavg export; "
                         "choose another name or remove it")  # fmt: skip
    probe = path.parent
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not _can_create_in(probe):
        raise UsageError(f"{name} {path}: {probe} is not a writable folder")
    return path


def _can_create_in(folder: Path) -> bool:
    """Whether this process can create a folder in ``folder`` (tried and removed: permission
    bits do not tell for root, nor for /proc and read-only mounts)."""
    import tempfile

    try:
        os.rmdir(tempfile.mkdtemp(prefix=".lieavg-probe-", dir=folder))
    except OSError:
        return False
    return True


def scheduler(address: str | None, timeout_s: float = 3.0) -> str | None:
    """A Dask scheduler address that answers within ``timeout_s`` (None: local threads)."""
    if address is None:
        return None
    import socket
    from urllib.parse import urlparse

    url = urlparse(address if "://" in address else f"tcp://{address}")
    try:
        port = url.port
    except ValueError:
        port = None
    if not url.hostname or port is None:
        raise UsageError(f"--scheduler {address!r}: expected tcp://HOST:PORT")
    try:
        with socket.create_connection((url.hostname, port), timeout=timeout_s):
            pass
    except OSError as exc:
        raise UsageError(f"--scheduler {address}: cannot be reached ({exc.strerror or exc})") \
            from None  # fmt: skip
    return address


def resonance(value, name: str = "--resonance", *, gg: bool = True, fix: str = "add --gg"):
    """ "off", "auto" or (k, m) from "off", "auto", "K:M" or a pair: the resonance an averaged gg
    model keeps (`symbolic.resonant_model`). A resonance other than "off" needs the gravity-
    gradient terms (``gg``), through which the orbit forces the attitude."""
    if value in ("off", "auto"):
        pair = value
    else:
        try:
            given = value
            if isinstance(given, str):
                k_text, m_text = given.split(":")
                given = (int(k_text), int(m_text))
            from lieavg.symbolic.resonant_model import check_resonance

            pair = check_resonance(tuple(given))
        except (ValueError, TypeError) as exc:
            allowed = "auto, off or K:M, K 1 or 2 (the attitude's harmonic), M >= 1 (the orbit's)"
            raise UsageError(f"{_given(name, value)}: allowed {allowed}") from exc
    if pair != "off" and not gg:
        raise UsageError(f"{_given(name, value)} needs the gravity-gradient terms: {fix}")
    return pair


def resonant_orbit(case, form) -> None:
    """A resonant form needs the case's initial orbit bound and with 0 < e <= RESONANT_E_MAX
    (where its forcing's quadrature in E is tested, and its anomaly is defined)."""
    if form == "off":
        return
    from lieavg.runtime.experiment import osculating_elements
    from lieavg.symbolic.names import RESONANT_E_MAX

    a, e, _ = osculating_elements(np.array([case.orbit_state()]))[0]
    if not (a > 0 and 0 < e <= RESONANT_E_MAX):
        raise UsageError(f"the resonant form needs a bound orbit with 0 < e <= {RESONANT_E_MAX} "
                         f"(where its forcing's quadrature is tested); the case's orbit has "
                         f"a = {a:.6g}, e = {e:.6g}")  # fmt: skip
