"""The package's layering: no import cycle among its modules' top-level imports, and no module
of the symbolic half imports the runtime (the data flow goes one way: docs/architecture.md)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"lieavg": "api", "lieavg.symbolic": "symbolic", "lieavg.runtime": "runtime",
            "lieavg.runtime.commands": "runtime/commands"}  # fmt: skip


def _modules() -> dict[str, Path]:
    out = {}
    for package, folder in PACKAGES.items():
        for path in sorted((ROOT / folder).glob("*.py")):
            name = package if path.stem == "__init__" else f"{package}.{path.stem}"
            out[name] = path
    return out


# Imports inside a function that close a cycle, on purpose (each with its reason):
LAZY_BACK_EDGES: set[tuple[str, str]] = set()  # none: a cache miss derives through the
# function its key names (`derived_cache.derived`), not through an import back


def _imports(name: str, path: Path, known: set[str], everywhere: bool = False) -> set[str]:
    """The lieavg modules ``name`` imports: when it is imported (statements at module level),
    or with ``everywhere`` also inside its functions."""
    package = name if path.stem == "__init__" else name.rsplit(".", 1)[0]
    found = set()
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree) if everywhere else tree.body:
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        found |= {t for t in targets if t in known and t != name}
    return found


def _cycle(graph: dict[str, set[str]]) -> list[str]:
    """One cycle of ``graph`` (a list of modules, first = last), or []."""
    state: dict[str, int] = {}

    def visit(n: str, stack: list[str]) -> list[str]:
        state[n] = 1
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                return [*stack[stack.index(m) :], n, m] if m in stack else [n, m]
            if state.get(m) is None and (found := visit(m, [*stack, n])):
                return found
        state[n] = 2
        return []

    for n in sorted(graph):
        if state.get(n) is None and (found := visit(n, [])):
            return found
    return []


def test_no_import_cycle_at_import_time():
    mods = _modules()
    graph = {n: _imports(n, p, set(mods)) for n, p in mods.items()}
    assert not (c := _cycle(graph)), " -> ".join(c)


def test_no_import_cycle_through_functions_either():
    mods = _modules()
    graph = {n: _imports(n, p, set(mods), everywhere=True) for n, p in mods.items()}
    for a, b in LAZY_BACK_EDGES:
        assert b in graph[a], f"{a} -> {b} is listed as a back edge but no longer exists"
        graph[a].discard(b)
    assert not (c := _cycle(graph)), " -> ".join(c)


# The symbolic half's stages along the data flow (docs/architecture.md): a module imports only
# from its own stage or an earlier one, at import time or inside functions. The folder stays
# flat (the stages are this table, not subpackages: docs/architecture.md, decisions).
STAGES = [
    # exact data and its storage: symbols, parameters, Poisson series, caches, sources
    {"symbols", "parameters", "series", "trig", "files", "sources", "hashing", "cache_codec",
     "derived_cache", "names", "progress"},
    {"derivation", "scaling", "orbit_forcing", "resonant_forcing"},  # physics: torque, force,
    # constants, the orbit's Kepler elements, Hansen coefficients and its resonant forcing
    {"model"},  # the model objects: what runs
    {"series_convert", "lie", "adiabatic", "series_numeric", "inversion", "forced"},  # engine
    {"codegen_common", "emit_c", "emit_integrator", "taylor_decompose", "emit_taylor",
     "emit_casadi", "emit_fmu"},  # emitters: any OdeModel to code
    {"system_core"},  # a fast-slow System: its ring and normalization, shared by
    {"forced_system"},  # its forced form (a periodic forcing, the resonance module) and
    {"system"},  # the System itself: its declaration, models, normalization and emitted code
    {"sail_system", "averaged"},  # the sail's attitude as a System, and its series results
    {"averaged_model", "baseline_model", "resonant_model", "resonance_zones", "registry"},
    # the sail's averaged models (at a commensurability too, and which one a run needs) and
    # their names
]  # fmt: skip


def test_the_symbolic_stages_import_only_earlier_ones():
    mods = _modules()
    stage = {m: k for k, names in enumerate(STAGES) for m in names}
    symbolic = {n.rsplit(".", 1)[1]: n for n in mods if n.startswith("lieavg.symbolic.")}
    assert set(symbolic) == set(stage), "every symbolic module has a stage (and only those)"
    for short, name in symbolic.items():
        for dep in _imports(name, mods[name], set(mods), everywhere=True):
            if dep.startswith("lieavg.symbolic."):
                d = dep.rsplit(".", 1)[1]
                assert stage[d] <= stage[short], f"{short} (stage {stage[short]}) imports {d}"


def test_the_symbolic_half_does_not_import_the_runtime():
    mods = _modules()
    for name, path in mods.items():
        if name.startswith("lieavg.symbolic"):
            text = path.read_text()
            assert "lieavg.runtime" not in text, name


def test_a_commands_start_does_not_import_sympy():
    """The command line, the validation and a model's identity load without SymPy (otherwise
    every command's start pays its import): SymPy comes in only where a result is derived."""
    import subprocess
    import sys

    code = ("import sys, lieavg.runtime.cli, lieavg.runtime.simulate, lieavg.runtime.validate, "
            "lieavg.symbolic.registry; print('sympy' in sys.modules)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr


def test_has_attitude_is_defined_once():
    """One definition (`names.has_attitude`), asked of state names by the Taylor emitter and
    runtime and the FMU; the state names it knows are the symbols' own."""
    from lieavg.symbolic.names import AVERAGED_STATE_NAMES, FULL_STATE_NAMES
    from lieavg.symbolic.symbols import AVERAGED_STATES, FULL_STATES

    assert tuple(s.name for s in FULL_STATES) == FULL_STATE_NAMES
    assert tuple(s.name for s in AVERAGED_STATES) == AVERAGED_STATE_NAMES
    defs = [p for p in _modules().values() if "def has_attitude" in p.read_text()]
    assert [p.name for p in defs] == ["names.py"]


def test_the_users_model_names_are_mapped_once():
    """The users' model names (full, piecewise, averaged) become kinds in one table,
    `registry.USER_NAMES`: no other module spells the mapping."""
    from lieavg.runtime import api
    from lieavg.symbolic.registry import USER_NAMES, kind_of, user_name_of

    assert api.MODEL_KINDS is USER_NAMES
    assert all(user_name_of(kind_of(n)) == n for n in USER_NAMES)
    spelled = [p.name for p in _modules().values()
               if '"piecewise": "full_piecewise"' in p.read_text()
               or '"full_piecewise": "piecewise"' in p.read_text()]  # fmt: skip
    assert spelled == ["registry.py"]


def test_one_cache_identity():
    """The derived results, the generated sources and the run folders key on one function,
    `derived_cache.identity`; no other module builds a key from the code's hash itself."""
    mods = {name.split(".")[-1]: p.read_text() for name, p in _modules().items()}
    for name in ("source_cache", "rundir"):
        assert "identity(" in mods[name] and "code_hash" not in mods[name], name
    assert "identity(name, args" in mods["derived_cache"]


def test_a_tasks_model_key_is_composed_once_and_carried():
    """A run's model identity is `ensemble.Task.model_key`: composed in one place from the
    task the API or CLI built, and handed whole to the integrators (which find their sources
    and caches by it); the simulation layer composes none of its own."""
    mods = {name: p.read_text() for name, p in _modules().items()}
    composing = sorted(n.split(".")[-1] for n, text in mods.items() if "model_key(" in text)
    # registry defines it; ensemble composes a task's; integrate, taylor and export take a
    # kind and its fields from a caller that has no task (their public name-based forms)
    assert composing == ["ensemble", "export", "integrate", "registry", "taylor"]
    sim = next(text for n, text in mods.items() if n.endswith("runtime.simulate"))
    assert "integrator(key)" in sim and "taylor_integrator(key)" in sim
    from lieavg.runtime.api import make_task
    from lieavg.symbolic.registry import ModelKey

    task = make_task(None, "averaged", order=4, j=0, gg=True, eps_order=1)
    assert task.model_key == ModelKey("averaged", 4, True, 1)
