"""The JSON a benchmark leaves: its name, the date and the machine (processor and instruction
set, since timings differ between machine kinds), then its own fields."""

from __future__ import annotations

import json
import time
from pathlib import Path

from lieavg.runtime import isa


def write_report(name: str, folder: str | Path, fields: dict) -> Path:
    """Write ``<folder>/<name>.json`` and print it."""
    body = {"benchmark": name, "date": time.strftime("%Y-%m-%d"), "cpu": isa.cpu_model(),
            "isa": isa.describe(), **fields}  # fmt: skip
    path = Path(folder) / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(body, indent=2) + "\n"
    path.write_text(text)
    print(text, end="")
    return path
