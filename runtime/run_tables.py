"""A sail run's named tables in SI units (`columns.COLUMNS`), from its summary and arrays:
``records`` (one row per crossing of Sigma, with the osculating elements there) and, when
output times were asked for, ``samples``."""

from __future__ import annotations

import numpy as np

from lieavg.runtime.columns import COLUMNS, TABLES, Column, model_scales
from lieavg.runtime.tables import Table

# the summary's fields that describe a run (the tables' attributes); its results stay in it
ATTRS = ("model", "alpha_deg", "phi0", "gravity_gradient", "order", "eps_order", "J",
         "A_eff", "integrator", "stop_reason", "tol", "case")  # fmt: skip


def _si(names: list[str], raw: np.ndarray, T: float, scales: dict) -> tuple:
    """(columns, data): the raw model-unit columns ``names`` in SI, with tau after t."""
    cols, data = [], []
    for k, name in enumerate(names):
        col = COLUMNS[name]
        cols.append(col)
        data.append(raw[:, k] * scales[col.scale])
        if name == "t":
            cols.append(COLUMNS["tau"])
            data.append(data[-1] / T)
    return cols, data


def sail_tables(summary: dict, arrays: dict, task=None) -> dict[str, Table]:
    """{"records": ..., "samples": ...} of one sail run (``samples`` only with t_eval)."""
    from lieavg.runtime.case import Case

    case = Case.from_dict(summary["case"])
    c, p = case.constants(), case.sail
    time_unit = summary["time_unit_s"]
    scales = model_scales(c, p, time_unit)
    attrs = {k: summary[k] for k in ATTRS if k in summary}
    if task is not None:
        attrs |= {"order": task.order, "tol": task.tol, "years": task.years}
    attrs = {k: v for k, v in attrs.items() if v is not None}
    records = np.asarray(arrays["records"], dtype=float).reshape(-1, len(summary["record_columns"]))
    cols, data = _si(summary["record_columns"], records, c.T_s, scales)
    elements = np.asarray(arrays["elements"], dtype=float).reshape(-1, 3)
    for k, name in enumerate(("a", "e", "gamma")):
        col: Column = COLUMNS[name]
        cols.append(col)
        data.append(elements[:, k] * scales[col.scale])
    out = {"records": Table("records", TABLES["records"], tuple(cols), np.column_stack(data),
                            attrs)}  # fmt: skip
    if "samples" in arrays:
        t = np.asarray(arrays["t_eval"], dtype=float) / time_unit
        raw = np.column_stack([t, arrays["samples"]])
        cols, data = _si(summary["sample_columns"], raw, c.T_s, scales)
        data[0] = np.asarray(arrays["t_eval"], dtype=float)  # the times as asked, not rescaled
        out["samples"] = Table("samples", TABLES["samples"], tuple(cols),
                               np.column_stack(data), attrs)  # fmt: skip
    return out
