"""The generated source of one model's integrator, as the runtime loads it (no SymPy here, so a
cached source is loaded without importing the symbolic machinery)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class IntegratorSource:
    """Everything the runtime needs to compile and call one model's integrator."""

    model: str
    state_names: tuple[str, ...]
    param_names: tuple[str, ...]
    quad_names: tuple[str, ...]
    guard: bool
    sources: dict[str, str]
    input_hash: str
    # the recorded crossings' names (Sigma first); with more than one, each record row ends
    # with the index of its crossing
    crossings: tuple[str, ...] = ("sigma",)
