"""The result of one integration, whichever integrator ran it (DOP853, Taylor or the
no-compiler fallback): final state, Sigma records, counters and the averages built on them."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lieavg.symbolic.sources import COUNTS, STOP_REASONS, TIMES

__all__ = ["STOP_REASONS", "Trajectory", "from_interface", "n_times", "record_width",
           "split_records"]  # fmt: skip


@dataclass
class Trajectory:
    """One integration: final state, Sigma records and counters (times in the model's units)."""

    model: str
    state_names: tuple[str, ...]
    quad_names: tuple[str, ...]
    t0: float
    t_end: float
    y_end: np.ndarray
    records: np.ndarray  # (n, 1 + ns + 2 nq): t, state, quadratures, integrands at Sigma
    samples: np.ndarray  # (n_out, n_states + n_quad) at the requested times
    stop_reason: str
    steps: int
    rejected: int
    nfev: int
    phi_upcrossings: int = 0
    t_first_up: float = float("nan")
    t_last_up: float = float("nan")
    region_switches: int = 0
    final_region: int = 0
    extra: dict = field(default_factory=dict)
    # the records of the model's other crossings (`model.OdeModel.crossings` after Sigma), by
    # name, in the layout of `records`
    event_records: dict[str, np.ndarray] = field(default_factory=dict)

    def state(self, name: str) -> float:
        return float(self.y_end[self.state_names.index(name)])

    def quad_average(self, name: str) -> float:
        """Time average of a quadrature integrand over [t0, t_end]."""
        i = len(self.state_names) + self.quad_names.index(name)
        return float(self.y_end[i] / (self.t_end - self.t0))

    def period_average(self, name: str) -> float:
        """Average of a quadrature integrand over the whole attitude periods of the run
        (between the first and the last upward zero crossing of Phi): no windowing error."""
        if self.phi_upcrossings < 2:
            return float("nan")
        k = self.quad_names.index(name)
        dq = self.extra["quad_last_up"][k] - self.extra["quad_first_up"][k]
        return float(dq / (self.t_last_up - self.t_first_up))

    @property
    def omega_measured(self) -> float:
        """Attitude angular frequency from the upward zero crossings of Phi."""
        if self.phi_upcrossings < 2:
            return float("nan")
        return 2 * np.pi * (self.phi_upcrossings - 1) / (self.t_last_up - self.t_first_up)


def record_width(ns: int, nq: int, crossings: tuple[str, ...]) -> int:
    """Columns of an integrator's record rows: t, state, quadratures, integrands, and the
    crossing's index where the model records more than one."""
    return 1 + ns + 2 * nq + (len(crossings) > 1)


def split_records(rows: np.ndarray, crossings: tuple[str, ...]):
    """An integrator's record rows by crossing: Sigma's (the first crossing) and a dict of the
    others', each without the index column."""
    if len(crossings) == 1:
        return rows, {}
    which, body = rows[:, -1], rows[:, :-1]
    others = {name: body[which == k].copy() for k, name in enumerate(crossings) if k > 0}
    return body[which == 0].copy(), others


def n_times(nq: int) -> int:
    """Length of one trajectory's times array (`sources.TIMES`, then 2 nq quadratures)."""
    return TIMES.index("quad") + 2 * nq


def from_interface(*, model: str, state_names, quad_names, crossings, t0: float, y_end, records,
                   samples, counts, times, extra: dict | None = None) -> Trajectory:  # fmt: skip
    """One trajectory's result from the generated integrators' interface arrays (its rows of
    records, counts and times, read by field: `sources.COUNTS`, `sources.TIMES`)."""
    c = dict(zip(COUNTS, (int(v) for v in counts), strict=True))
    q, nq = TIMES.index("quad"), len(quad_names)
    sigma, others = split_records(records[: c["records"]].copy(), tuple(crossings))
    return Trajectory(
        model=model,
        state_names=state_names,
        quad_names=quad_names,
        t0=t0,
        t_end=float(times[TIMES.index("end")]),
        y_end=y_end,
        records=sigma,
        event_records=others,
        samples=samples,
        stop_reason=STOP_REASONS[c["stop"]],
        steps=c["steps"],
        rejected=c["rejected"],
        nfev=c["nfev"],
        phi_upcrossings=c["phi_upcrossings"],
        t_first_up=float(times[TIMES.index("first_up")]),
        t_last_up=float(times[TIMES.index("last_up")]),
        region_switches=c["region_switches"],
        final_region=c["final_region"],
        extra={
            "quad_first_up": times[q : q + nq].copy(),
            "quad_last_up": times[q + nq : q + 2 * nq].copy(),
            **(extra or {}),
        },  # fmt: skip
    )
