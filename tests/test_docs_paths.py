"""README.md and docs/*.md name what exists: each path they name is in the checkout or is a
file the code writes, each relative link resolves, and each `lieavg ...` command names a
command and options the parser has (the concrete ones parse whole)."""

from __future__ import annotations

import functools
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
CODE = [p for d in ("api", "runtime", "symbolic", "bench") for p in (ROOT / d).rglob("*.py")]
# tokens in backticks that look like paths but name none, each with the reason
NOT_PATHS = {
    "src/lieavg/": "the layout the architecture table says the project does not use",
    "../victim.txt": "a hostile path in an example of what is refused",
    "L/T_s": "a unit",
    "rad/t_unit": "a unit",
    "casadi/<model>_{rhs,jac,obs}.casadi": "the export's files, one per model",
    "casadi/<model>_rhs.casadi": "the export's file of one model",
    "~/.cache/lieavg/sources/<hash>.json": "a cache entry, made at run time",
    "~/.cache/lieavg/derived/<function>-<hash>.json": "a cache entry, made at run time",
}
PATHLIKE = re.compile(r"\.(py|md|j2|c|h|toml|json|png|csv|txt|xml|fmu|casadi|sh|cfg|ini)$")
TOP = {p.name for p in ROOT.iterdir() if not p.name.startswith(".git")}


def _doc_tokens() -> list[tuple[Path, str]]:
    """(doc, token) for every backticked token without spaces outside code blocks."""
    out = []
    for doc in DOCS:
        text = re.sub(r"```.*?```", "", doc.read_text(), flags=re.S)
        out += [(doc, t) for t in re.findall(r"`([^`\s]+)`", text)]
    return out


def _is_path(tok: str) -> bool:
    if tok.startswith(("-", "$", "~", ".")) and not tok.startswith(("./", "../", ".ci/")):
        return tok.startswith("~")
    if "://" in tok or "=" in tok or tok.startswith(("lieavg.", "http")):
        return False
    head = tok.split("/")[0]
    return bool(PATHLIKE.search(tok.split("::")[0])) or ("/" in tok and head in TOP | {"DIR"})


def _alternatives(tok: str) -> list[str]:
    """a{45,60}_b -> a45_b, a60_b."""
    m = re.search(r"\{([^{}]*)\}", tok)
    if not m:
        return [tok]
    return [x for alt in m.group(1).split(",") for x in _alternatives(tok.replace(m[0], alt, 1))]


@functools.cache
def _code_text() -> str:
    return "\n".join(p.read_text() for p in CODE)


def _written_by_the_code(name: str) -> bool:
    """name is a file the code writes: it appears there as a string literal."""
    return re.search(rf"""["']{re.escape(name)}["']""", _code_text()) is not None


def _tracked_names() -> set[str]:
    """The names of the checkout's files and folders (git's, where it is a git checkout)."""
    import subprocess

    try:
        files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                               check=True).stdout.split()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return {p.name for p in ROOT.rglob("*") if ".git" not in p.parts}
    return {part for f in files for part in Path(f).parts}


def _resolves(doc: Path, tok: str, names: set[str]) -> bool:
    if tok in NOT_PATHS:
        return True
    for alt in _alternatives(tok):
        path, _, node = alt.partition("::")
        bare = path.rstrip("/")
        if "*" in bare:
            found = [*ROOT.glob(bare), *doc.parent.glob(bare)]
            found += [] if "/" in bare else list(ROOT.rglob(bare))
        else:
            found = [p for p in (ROOT / bare, doc.parent / bare) if p.exists()]
            found += [] if found or "/" in bare or bare not in names else [ROOT]
        if not found:  # an output: the code writes a file or folder of that name
            if not _written_by_the_code(bare.split("/")[-1]):
                return False
            continue
        if node:  # a test's node id: the file defines the test (parameters aside)
            test = node.split("[")[0].split("::")[-1]
            file = found[0]
            if not isinstance(file, Path) or not file.is_file():
                return False
            if not re.search(rf"^def {re.escape(test)}\b", file.read_text(), re.M):
                return False
    return True


def test_every_path_the_docs_name_exists():
    names = _tracked_names()
    stale = [f"{d.relative_to(ROOT)}: `{t}`" for d, t in _doc_tokens()
             if _is_path(t) and not _resolves(d, t, names)]  # fmt: skip
    assert not stale, "paths named in the docs that do not exist:\n" + "\n".join(stale)


def test_the_exceptions_are_still_in_the_docs():
    named = {t for _, t in _doc_tokens()}
    assert set(NOT_PATHS) <= named, set(NOT_PATHS) - named


def test_every_relative_link_resolves():
    bad = []
    for doc in DOCS:
        for target in re.findall(r"\]\(([^)\s]+)\)", doc.read_text()):
            path = target.split("#")[0]
            if path and not re.match(r"[a-z]+:", path) and not (doc.parent / path).exists():
                bad.append(f"{doc.relative_to(ROOT)}: ({target})")
    assert not bad, bad


def test_a_stale_path_is_found(tmp_path):
    doc = tmp_path / "stale.md"
    doc.write_text("The C interface is `templates/stop_reasons.c.j2`; see `stop_reasons.c.j2`.")
    names = _tracked_names()
    assert not _resolves(doc, "templates/stop_reasons.c.j2", names)
    assert not _resolves(doc, "stop_reasons.c.j2", names)
    assert _resolves(doc, "templates/interface.c.j2", names)
    assert _resolves(doc, "interface.c.j2", names)
    assert not _resolves(doc, "tests/test_model.py::test_no_such_test", names)
    assert _resolves(doc, "tests/test_model.py::test_lambdified_model_matches_direct_evaluation"
                          "[full_g]", names)  # fmt: skip


# --- commands ---------------------------------------------------------------------------------
def _commands() -> list[tuple[Path, str, bool]]:
    """Each `lieavg SUB ...` the docs show: (doc, command, whether it is a whole command line).
    The lines of shell blocks are; a command named inline in the prose may be a part of one."""
    out = []
    for doc in DOCS:
        text = doc.read_text()
        for block in re.findall(r"```(?:sh|bash|console)\n(.*?)```", text, re.S):
            for line in block.splitlines():
                line = re.split(r"\s#\s|\s+>\s", line)[0].strip()
                out += [(doc, c.strip(), True) for c in line.split("&&")
                        if c.strip().startswith("lieavg ")]  # fmt: skip
        prose = re.sub(r"```.*?```", "", text, flags=re.S)
        out += [(doc, c, False) for c in re.findall(r"`(lieavg [a-z][^`]*)`", prose)]
    return out


def _subparsers():
    import argparse

    from lieavg.runtime.cli import build_parser

    action = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


METAVAR = re.compile(r"[A-Z][A-Z_]*(\.\w+)?")


def _check_command(cmd: str, subs, whole: bool = True) -> str | None:
    """Why cmd is not a command of this version, or None. A whole command line must parse."""
    words = cmd.replace("\\|", "|").split()
    if len(words) < 2 or words[1] not in subs:
        return f"no command {words[1:2]}"
    parser = subs[words[1]]
    known = {o for a in parser._actions for o in a.option_strings}
    flags = set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", cmd))
    if flags - known:
        return f"no option {sorted(flags - known)} in `lieavg {words[1]}`"
    synopsis = re.search(r"[\[\]|()]|\.\.\.", cmd) or any(METAVAR.fullmatch(w) for w in words[2:])
    if not whole or synopsis:
        return None  # a synopsis: the names are checked, the form is not a command line
    from lieavg.runtime.errors import UsageError

    try:
        parser.parse_args(shlex.split(cmd)[2:])
    except (UsageError, SystemExit) as exc:
        return f"does not parse: {exc}"
    return None


def test_every_command_the_docs_show_is_one_the_cli_takes():
    subs = _subparsers()
    cmds = _commands()
    assert len(cmds) > 40  # the reader found them
    assert sum(whole for *_, whole in cmds) >= 8
    bad = [f"{d.relative_to(ROOT)}: `{c}`: {why}" for d, c, whole in cmds
           if (why := _check_command(c, subs, whole))]  # fmt: skip
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize(
    "cmd",
    [
        "lieavg simulat --model full",
        "lieavg simulate --modle full",
        "lieavg simulate --model fast --j 0",
        "lieavg compare [--no-such-flag]",
        "lieavg reproduce all --ics 480",
    ],  # fmt: skip
)
def test_a_wrong_command_is_found(cmd):
    assert _check_command(cmd, _subparsers()) is not None
