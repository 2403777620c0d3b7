"""Integration without a C compiler: the CasADi backend's rhs under scipy's DOP853.

The same events as the generated integrator (the model's recorded crossings, Sigma first, with
the state and the quadrature integrands, the region-G guard, upward zero crossings of Phi) and
the same ``Trajectory``, at a fraction of the speed. Used when no compiler is found; the
piecewise model needs the compiler (its region switching is done in the generated C).
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.integrate import solve_ivp

from lieavg.runtime.trajectory import Trajectory


class _Event:
    """A scipy event function offset + sign * y[i], with its direction and terminal flag."""

    def __init__(self, i: int, direction: int, *, terminal: bool = False, offset: float = 0.0,
                 sign: float = 1.0) -> None:  # fmt: skip
        self.i, self.direction, self.terminal = i, direction, terminal
        self.offset, self.sign = offset, sign

    def __call__(self, t, yy) -> float:
        return self.offset + self.sign * yy[self.i]


class FallbackIntegrator:
    def __init__(self, m, reason: str = ""):
        from lieavg.symbolic.emit_casadi import casadi_functions
        from lieavg.symbolic.emit_integrator import with_quadratures

        if m.regions:
            raise RuntimeError(f"{m.name} needs a C compiler ({reason})")
        quad, aug = with_quadratures(m)
        self.model = m.name
        self.state_names = m.state_names
        self.param_names = m.param_names
        self.quad_names = tuple(quad)
        self.ns, self.nq = len(m.states), len(quad)
        self._rhs = casadi_functions(aug)[f"{aug.name}_rhs"]
        self.crossings = tuple(c.name for c in m.crossings)
        self._crossing_table = m.crossing_table()
        self._guard, self._period = m.guard_table(), m.period_index()
        if reason:
            print(f"lieavg: {reason}; integrating {m.name} with the CasADi backend and scipy "
                  "(slower)", file=sys.stderr)  # fmt: skip

    def params_vector(self, values: dict[str, float]) -> np.ndarray:
        return np.array([float(values[n]) for n in self.param_names])

    def run(self, y0, params, t1, *, t0=0.0, rtol=1e-12, atol=1e-12, t_out=None, **_ignored):
        p = params if isinstance(params, np.ndarray) else self.params_vector(params)
        ny = self.ns + self.nq
        y = np.zeros(ny)
        y[: self.ns] = np.asarray(y0, dtype=float)
        rhs = self._rhs

        def f(t, yy):
            return np.asarray(rhs(t, yy, p)).ravel()

        table, guard, period = self._crossing_table, self._guard, self._period
        # the C kinds of sign change: 0 any, 1 downward, 2 upward
        events = [_Event(c["i"], (0, -1, 1)[c["kind"]]) for c in table]
        n_cross = len(table)
        if guard:  # limit -+ state reaches 0 from above (|state| = limit): terminal
            limit, ig = float(p[guard["limit"]]), guard["i"]
            events += [_Event(ig, -1, terminal=True, offset=limit, sign=s) for s in (-1.0, 1.0)]
        i_up = len(events)  # the period's upward zero crossings
        if period >= 0:
            events.append(_Event(period, 1))
        sol = solve_ivp(f, (t0, t1), y, method="DOP853", rtol=max(rtol, 2.3e-14), atol=atol,
                        events=events, t_eval=None if t_out is None else np.asarray(t_out),
                        dense_output=False)  # fmt: skip
        width = 1 + ny + self.nq
        found = []
        for k, c in enumerate(table):
            rows = [[t, *yy, *f(t, yy)[self.ns :]]
                    for t, yy in zip(sol.t_events[k], sol.y_events[k], strict=True)
                    if c["where"] < 0 or c["sign"] * yy[c["where"]] > 0]  # fmt: skip
            found.append(np.array(rows).reshape(-1, width))
        records, others = found[0], dict(zip(self.crossings[1:], found[1:], strict=True))
        stop = "done"
        if guard and any(len(sol.t_events[n_cross + k]) for k in (0, 1)):
            stop = "guard"
        ups = sol.t_events[i_up] if period >= 0 else []
        extra = {
            "quad_first_up": np.full(self.nq, np.nan),
            "quad_last_up": np.full(self.nq, np.nan),
        }
        if len(ups):
            extra["quad_first_up"] = sol.y_events[i_up][0][self.ns :]
            extra["quad_last_up"] = sol.y_events[i_up][-1][self.ns :]
        return Trajectory(
            model=self.model, state_names=self.state_names, quad_names=self.quad_names,
            t0=t0, t_end=float(sol.t[-1]), y_end=sol.y[:, -1].copy(), records=records,
            event_records=others,
            samples=_padded(sol.y.T, 0 if t_out is None else len(t_out)),
            stop_reason=stop if sol.status >= 0 else "rhs_error", steps=int(len(sol.t) - 1),
            rejected=0, nfev=int(sol.nfev), phi_upcrossings=int(len(ups)),
            t_first_up=float(ups[0]) if len(ups) else float("nan"),
            t_last_up=float(ups[-1]) if len(ups) else float("nan"), extra=extra,
        )  # fmt: skip


def _padded(rows: np.ndarray, n: int) -> np.ndarray:
    """The first n sample rows, NaN where a run that stopped early did not reach them."""
    out = np.full((n, rows.shape[1]), np.nan)
    out[: min(n, len(rows))] = rows[:n]
    return out
