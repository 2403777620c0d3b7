"""A run's result as named, labelled tables: each column with its unit and description, the
run's case and settings as attributes; as a pandas DataFrame, an xarray Dataset, and CSV, JSON
or netCDF files that other tools read. pandas and xarray are optional (``lieavg[data]``)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lieavg.runtime.columns import Column
from lieavg.runtime.errors import UsageError

FORMATS = ("csv", "json", "netcdf")
SUFFIXES = {"csv": ".csv", "json": ".json", "netcdf": ".nc"}


def _need(module: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"this needs {module}: python3 -m pip install 'lieavg[data]'") \
            from None  # fmt: skip


def flat_attrs(fields: dict) -> dict:
    """Attributes that netCDF can hold: numbers and strings; a bool as 0/1, a dict or list
    as its JSON text; non-finite numbers and None left out."""
    out: dict = {}
    for k, v in fields.items():
        if isinstance(v, bool):
            out[k] = int(v)
        elif isinstance(v, int | float | np.integer | np.floating):
            if math.isfinite(float(v)):
                out[k] = v.item() if isinstance(v, np.generic) else v
        elif isinstance(v, str):
            out[k] = v
        elif isinstance(v, dict | list | tuple):
            from lieavg.runtime.commands._common import json_text

            out[k] = json_text(v, indent=None)
    return out


def pick(tables: dict, table: str | None, default: str | None) -> Table:
    """``tables[table]``, or the default table when ``table`` is None, with a clear error."""
    name = default if table is None else table
    if name is None or not tables:
        raise ValueError("this result has no tables (a run with output times or crossings has)")
    if name not in tables:
        raise ValueError(f"no table {name!r}; tables: {', '.join(tables)}")
    return tables[name]


@dataclass
class Table:
    """One table of a run: ``data`` (rows, columns) in ``columns``' units."""

    name: str
    description: str
    columns: tuple[Column, ...]
    data: np.ndarray
    attrs: dict = field(default_factory=dict)

    def __post_init__(self):
        self.data = np.asarray(self.data, dtype=float).reshape(-1, len(self.columns))

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.columns]

    @property
    def units(self) -> dict[str, str]:
        return {c.name: c.unit for c in self.columns}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.names:
            raise KeyError(f"no column {name!r} in {self.name}; columns: {', '.join(self.names)}")
        return self.data[:, self.names.index(name)]

    def __len__(self) -> int:
        return len(self.data)

    def to_dataframe(self):
        """A pandas DataFrame, one column per name; ``df.attrs``: the units, the descriptions
        and the run's attributes."""
        pd = _need("pandas")
        df = pd.DataFrame(self.data, columns=self.names)
        df.attrs = {"table": self.name, "units": self.units,
                    "descriptions": {c.name: c.description for c in self.columns},
                    **flat_attrs(self.attrs)}  # fmt: skip
        return df

    def to_xarray(self):
        """An xarray Dataset along the time ``t`` (coordinate, seconds); each variable has
        ``units`` and ``long_name``; the run's case and settings are the Dataset's attributes."""
        xr = _need("xarray")

        def meta(c: Column) -> dict:  # no units attribute where none is stated
            out = {"long_name": c.description}
            return {"units": c.unit, **out} if c.unit else out

        t_col = self.columns[0]
        coords = {t_col.name: (t_col.name, self[t_col.name], meta(t_col))}
        data_vars = {c.name: (t_col.name, self[c.name], meta(c)) for c in self.columns[1:]}
        attrs = {"table": self.name, "description": self.description, **flat_attrs(self.attrs)}
        return xr.Dataset(data_vars, coords=coords, attrs=attrs)

    def to_json_dict(self) -> dict:
        """Strict-JSON-able: the columns with units and descriptions, the data by column."""
        return {"table": self.name, "description": self.description,
                "columns": [{"name": c.name, "unit": c.unit, "description": c.description}
                            for c in self.columns],
                "data": {n: self[n].tolist() for n in self.names},
                "attrs": self.attrs}  # fmt: skip

    def encode(self, fmt: str) -> bytes:
        """The table as a file's bytes: CSV (the header of names, a ``#`` comment line per
        column with its unit and description, the rows), JSON, or netCDF 3 (xarray's scipy
        engine)."""
        if fmt == "csv":
            import csv
            import io

            buf = io.StringIO(newline="")
            w = csv.writer(buf)
            w.writerow(self.names)  # first: numpy's names=True and pandas' header read it
            buf.write(f"# {self.name}: {self.description}\n")
            for c in self.columns:
                buf.write(f"# {c.name} [{c.unit}]: {c.description}\n")
            w.writerows([repr(float(v)) for v in row] for row in self.data)
            return buf.getvalue().encode()
        if fmt == "json":
            from lieavg.runtime.commands._common import json_text

            return json_text(self.to_json_dict()).encode()
        if fmt == "netcdf":
            return bytes(self.to_xarray().to_netcdf(engine="scipy"))
        raise UsageError(f"format {fmt!r}: allowed {', '.join(FORMATS)}")

    def write(self, path: str | Path, fmt: str | None = None) -> Path:
        """Write the table to ``path`` atomically (format from ``fmt`` or the suffix)."""
        from lieavg.symbolic.files import write_atomic

        path = Path(path)
        if fmt is None:
            by_suffix = {s: f for f, s in SUFFIXES.items()}
            if path.suffix not in by_suffix:
                raise UsageError(f"{path}: a .csv, .json or .nc file (or give the format)")
            fmt = by_suffix[path.suffix]
        write_atomic(path, self.encode(fmt))
        return path


def read_json_table(path: str | Path) -> Table:
    """A table back from its JSON file."""
    body = json.loads(Path(path).read_text())
    cols = tuple(Column(c["name"], c["unit"], c["description"], "1") for c in body["columns"])
    data = np.array([[math.nan if v is None else v for v in body["data"][c.name]]
                     for c in cols], dtype=float).T  # fmt: skip
    return Table(body["table"], body["description"], cols, data, body.get("attrs", {}))
