"""docs/api.md agrees with the code: its example runs, its schema tables list the schema."""

from __future__ import annotations

import re
from pathlib import Path

from lieavg.runtime.case import ORBIT_DOC, SAIL_KEYS, Case, template

DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", DOC.read_text(), re.S)


def test_the_notebook_example_runs(capsys):
    (example,) = _blocks("python")
    exec(compile(example, str(DOC), "exec"), {})
    out = capsys.readouterr().out
    assert "eps = " in out


def _table_keys(header: str) -> set[str]:
    table = DOC.read_text().split(header)[1].split("\n\n")[0]
    rows = re.findall(r"^\| (`[^|]+`) \|", table, re.M)
    return {k.strip("` ") for r in rows for k in r.split(",")}


def test_the_schema_tables_list_every_key():
    assert _table_keys("| `[sail]` key |") == set(SAIL_KEYS)
    assert _table_keys("| `[orbit]` key |") == set(ORBIT_DOC)


def test_the_toml_shown_is_a_valid_case_and_the_template_too():
    (toml,) = _blocks("toml")
    assert Case.from_toml_text(toml) == Case.from_toml_text(template())
