"""The names the stages share without importing each other (SymPy-free): which states are the
attitude, and so whether a model has it. The Taylor emitter and runtime and the FMU ask
`has_attitude` of a model's (or a `registry.ModelKey`'s) state names here."""

from __future__ import annotations

from collections.abc import Iterable

# the sail's attitude angle and rate, the fast states of the full models
ATTITUDE_STATES = ("phi", "Phi")
# the full models' states, in order (`symbols.FULL_STATES` are these names)
FULL_STATE_NAMES = (*ATTITUDE_STATES, "x", "y", "vx", "vy", "lam")
# the averaged models' states: the orbit and the Sun's longitude
AVERAGED_STATE_NAMES = FULL_STATE_NAMES[2:]
# a resonant averaged model's further states: the mean action and the mean angle
RESONANT_EXTRA_STATES = ("J", "psi")
# the eccentricity up to which its forcing's quadrature nodes are tested (`resonant_forcing`)
RESONANT_E_MAX = 0.4


def has_attitude(state_names: Iterable[str]) -> bool:
    """Whether the sail's attitude is among the states (the full models; not the averaged)."""
    return set(ATTITUDE_STATES) <= set(state_names)


def resonance_label(resonance: tuple[int, int] | None) -> str:
    """The `normal_form` a run records: "nonresonant" or "resonant k:m"."""
    return "nonresonant" if resonance is None else f"resonant {resonance[0]}:{resonance[1]}"
