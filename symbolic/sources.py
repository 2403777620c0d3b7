"""The generated source of one model's integrator, as the runtime loads it (no SymPy here, so a
cached source is loaded without importing the symbolic machinery)."""

from __future__ import annotations

from dataclasses import dataclass

# The generated integrators' C interface, by field: the templates index the arrays through
# enums rendered from these names (OPT_T0, COUNT_STEPS, TIME_END, STOP_DONE, ...) and the
# runtime reads them by the same names.
# opts (in): what to integrate and how; DOP853 reads the first eight, Taylor all nine
OPTIONS = ("t0", "t1", "rtol", "atol", "h0", "hmax", "max_steps", "max_records", "order")
# counts (out, long): per trajectory
COUNTS = ("steps", "rejected", "nfev", "records", "stop", "phi_upcrossings", "region_switches",
          "final_region")  # fmt: skip
# times (out, double): per trajectory, then from TIME_QUAD the NQ quadratures at the first and
# the NQ at the last upward zero crossing of Phi
TIMES = ("end", "first_up", "last_up", "quad")
# the stop reason in counts[COUNT_STOP]
STOP_REASONS = ("done", "guard", "max_steps", "step_underflow", "records_full", "rhs_error",
                "nonfinite")  # fmt: skip


def options(**values: float) -> list[float]:
    """The opts array of a call, from its fields by name (unnamed ones 0)."""
    unknown = set(values) - set(OPTIONS)
    if unknown:
        raise KeyError(f"unknown integrator options: {sorted(unknown)}")
    return [float(values.get(name, 0.0)) for name in OPTIONS]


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
