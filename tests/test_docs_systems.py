"""The tutorial docs/systems.md runs: its python blocks, in order, in one namespace."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_systems_tutorial_runs(tmp_path, monkeypatch):
    text = (ROOT / "docs" / "systems.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 4
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for k, code in enumerate(blocks):
        exec(compile(code, f"docs/systems.md block {k + 1}", "exec"), namespace)  # noqa: S102
