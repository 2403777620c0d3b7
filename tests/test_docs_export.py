"""The FMPy snippet of docs/export.md runs, from a fresh folder, after the export it names."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("fmpy")


@pytest.mark.usefixtures("cmake_on_path")
def test_the_fmpy_snippet_runs_in_a_fresh_folder(tmp_path, monkeypatch):
    text = (ROOT / "docs" / "export.md").read_text()
    section = text[text.index("### In FMPy") :]
    command = re.search(r"`(lieavg export --format fmu [^`]+)`", section).group(1)
    (code,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)[:1]
    monkeypatch.chdir(tmp_path)
    args = command.split()[1:]
    subprocess.run([sys.executable, "-m", "lieavg.runtime.cli", *args], check=True)
    namespace: dict = {}
    exec(compile(code, "docs/export.md FMPy snippet", "exec"), namespace)  # noqa: S102
    res = namespace["res"]
    assert res["time"][-1] == pytest.approx(315576.0)
    assert 0 < res["e"][-1] < 1 and res["n_sigma"][-1] >= 1
