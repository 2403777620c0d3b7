"""Run directories: a manifest plus one .npz file per trajectory, each written atomically.

A re-run with the same manifest skips finished trajectories; an interrupted run loses nothing
that finished, since every file appears under its final name only when complete.
"""

from __future__ import annotations

import json
import os
import platform
import tempfile
from pathlib import Path

import numpy as np

from lieavg.runtime.errors import UsageError

MANIFEST = "manifest.json"


def write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def versions() -> dict[str, str]:
    import numpy
    import scipy

    from lieavg.symbolic import __version__

    return {"lieavg": __version__, "numpy": numpy.__version__, "scipy": scipy.__version__,
            "python": platform.python_version()}  # fmt: skip


class RunDir:
    """A results folder. ``identity`` is what must match for a re-run to resume it."""

    def __init__(self, path: str | Path, identity: dict, extra: dict | None = None):
        self.path = Path(path)
        self.identity = identity
        manifest = self.path / MANIFEST
        if manifest.exists():
            old = json.loads(manifest.read_text())
            if old.get("identity") != json.loads(json.dumps(identity)):
                raise UsageError(
                    f"{self.path} holds a different run (its manifest differs); "
                    "choose another --out or remove it"
                )
        elif self.path.exists() and any(self.path.iterdir()):
            raise UsageError(f"{self.path} exists, is not empty and is not a lieavg run")
        else:
            body = {"identity": identity, "versions": versions(), **(extra or {})}
            write_atomic(manifest, json.dumps(body, indent=2, sort_keys=True).encode())

    def file(self, key: str) -> Path:
        return self.path / f"{key}.npz"

    def done(self, key: str) -> bool:
        return self.file(key).exists()

    def save(self, key: str, arrays: dict[str, np.ndarray], summary: dict) -> None:
        import io

        buf = io.BytesIO()
        np.savez(buf, summary=np.array(json.dumps(summary, sort_keys=True)), **arrays)
        write_atomic(self.file(key), buf.getvalue())

    def load_summary(self, key: str) -> dict:
        with np.load(self.file(key)) as z:
            return json.loads(str(z["summary"]))
