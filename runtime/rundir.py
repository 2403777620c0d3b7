"""Run directories: a manifest plus one .npz file per trajectory, each written atomically.

A re-run with the same manifest skips finished trajectories; an interrupted run loses nothing
that finished, since every file appears under its final name only when complete.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import platform
import sys
from pathlib import Path

import numpy as np

from lieavg.runtime.errors import UsageError
from lieavg.symbolic.files import write_atomic

MANIFEST = "manifest.json"


def write_csv_atomic(path: Path, header: list, rows) -> Path:
    import csv
    import io

    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(rows)
    write_atomic(path, buf.getvalue().encode())
    return path


def versions() -> dict[str, str]:
    import numpy
    import scipy

    from lieavg.symbolic import __version__

    return {"lieavg": __version__, "numpy": numpy.__version__, "scipy": scipy.__version__,
            "python": platform.python_version()}  # fmt: skip


@functools.cache
def code_identity() -> dict[str, str]:
    """What produced the results: the lieavg version and the hash of the symbolic code (which
    derives the models and emits their C). A resume under another one would mix results.
    Read once per process: the code a run uses is what it loaded, so files changed on disk
    during a long run (an upgrade) do not make its own run folder look foreign."""
    from lieavg.runtime.source_cache import generation_inputs
    from lieavg.symbolic import __version__
    from lieavg.symbolic.derived_cache import identity

    code = identity("run", generation_inputs())  # the C comes from the templates too
    return {"version": __version__, "code": code[:16]}


class RunDir:
    """A results folder. ``identity`` is what must match for a re-run to resume it (with the
    code that produced it: `code_identity`). Each trajectory file has a checksum beside it;
    a resume recomputes a file that is missing, damaged or unverified, and says so."""

    def __init__(self, path: str | Path, identity: dict, extra: dict | None = None,
                 force: bool = False):  # fmt: skip
        """``force``: a folder that holds another run (or another lieavg's) is emptied of that
        run's files (its manifest, trajectories and tables) and started again."""
        self.path = Path(path)
        self.identity = {**identity, "lieavg": code_identity()}
        verdict = self.check(self.path, identity, force)
        if verdict == "replace":
            self._remove_run()
        if verdict != "resume":
            body = {"identity": self.identity, "versions": versions(), **(extra or {})}
            write_atomic(self.path / MANIFEST, json.dumps(body, indent=2, sort_keys=True).encode())

    @staticmethod
    def check(path: str | Path, identity: dict, force: bool = False) -> str:
        """What opening ``path`` for ``identity`` would do, writing nothing: "resume" (the same
        run), "new" (an empty or absent folder; with ``force``, one with other files) or
        "replace" (``force``, another run there); otherwise the UsageError it would raise."""
        path = Path(path)
        manifest = path / MANIFEST
        new = json.loads(json.dumps({**identity, "lieavg": code_identity()}))
        if not manifest.exists():
            if path.exists() and any(path.iterdir()) and not force:
                raise UsageError(f"{path} exists, is not empty and is not a lieavg run")
            return "new"
        try:
            old = json.loads(manifest.read_text()).get("identity", {})
        except (OSError, ValueError, AttributeError):
            if force:
                return "replace"
            raise UsageError(f"{manifest} is damaged: choose another --out or remove it") \
                from None  # fmt: skip
        if old == new:
            return "resume"
        if force:
            return "replace"
        if isinstance(old, dict) and old.get("lieavg") != new["lieavg"] and \
                {k: v for k, v in old.items() if k != "lieavg"} == identity:  # fmt: skip
            raise UsageError(
                f"{path} holds results of lieavg {old.get('lieavg')}, this is "
                f"{new['lieavg']}: a resume would mix the two; choose another --out or remove it"
            )
        raise UsageError(f"{path} holds a different run (its manifest differs); choose another "
                         "--out or remove it")  # fmt: skip

    def _remove_run(self) -> None:
        """The files of the run this folder holds (what this class writes), nothing else."""
        for pattern in ("*.npz", "*.npz.sha256", "*.records.*", "*.samples.*", MANIFEST):
            for f in self.path.glob(pattern):
                if f.is_file():
                    f.unlink()

    def file(self, key: str) -> Path:
        return self.path / f"{key}.npz"

    def _checksum_file(self, key: str) -> Path:
        return self.path / f"{key}.npz.sha256"

    def done(self, key: str) -> bool:
        """Whether the trajectory is stored and intact (its checksum matches and it loads); a
        damaged one is removed, to be recomputed, with a line on stderr."""
        path = self.file(key)
        if not path.exists():
            return False
        why = self._damage(key)
        if why is None:
            return True
        print(f"lieavg: {path} is damaged ({why}): recomputing it", file=sys.stderr)
        path.unlink(missing_ok=True)
        self._checksum_file(key).unlink(missing_ok=True)
        return False

    def _damage(self, key: str) -> str | None:
        try:
            data = self.file(key).read_bytes()
            recorded = self._checksum_file(key).read_text().strip()
        except FileNotFoundError:
            return "no checksum"
        except OSError as exc:
            return str(exc)
        if hashlib.sha256(data).hexdigest() != recorded:
            return "checksum mismatch"
        try:
            with np.load(io.BytesIO(data)) as z:
                json.loads(str(z["summary"]))
        except Exception as exc:  # any failure to read it back is damage
            return f"unreadable: {type(exc).__name__}"
        return None

    def save(self, key: str, arrays: dict[str, np.ndarray], summary: dict) -> None:
        buf = io.BytesIO()
        np.savez(buf, summary=np.array(json.dumps(summary, sort_keys=True)), **arrays)  # type: ignore[arg-type]
        data = buf.getvalue()
        write_atomic(self.file(key), data)  # then its checksum: a file without one is redone
        write_atomic(self._checksum_file(key), hashlib.sha256(data).hexdigest().encode())

    def load_summary(self, key: str) -> dict:
        with np.load(self.file(key)) as z:
            return json.loads(str(z["summary"]))
