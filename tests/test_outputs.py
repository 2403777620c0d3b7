"""A run's outputs: the state at requested times (dense output), the named tables in SI units
with pandas, xarray and netCDF, the files --format writes, and the averaged model's A_eff."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

import lieavg
from lieavg.runtime.cli import main
from lieavg.runtime.columns import COLUMNS
from lieavg.runtime.errors import UsageError
from lieavg.symbolic.parameters import YEAR_S

TOL = 1e-10
YEARS = 0.003
ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(
    "model, integrator",
    [("full", "dop853"), ("full", "taylor"), ("averaged", "dop853"), ("averaged", "taylor")],
)
def test_output_times_agree_with_runs_stopped_there(model, integrator):
    """The dense output at t against a run that stops at t. Both runs take the same steps up
    to the one that holds t, so they differ by the interpolant's error inside that step (the
    DOP853 continuous extension, of order 7, or the step's Taylor polynomial: each within the
    step's error estimate, <= tol in the error norm) plus the stopped run's shortened last
    step's error (<= tol): within 10 tol (1 + |y|) per component, the error norm's scale."""
    span = YEARS * YEAR_S
    ts = np.array([0.25, 0.5, 0.9]) * span
    kw = {"model": model, "j": 300, "tol": TOL, "integrator": integrator, "order": 4}
    run = lieavg.simulate(years=YEARS, t_eval=ts, **kw)
    names = list(run.final_state)
    for k, t in enumerate(ts):
        stopped = lieavg.simulate(years=t / YEAR_S, **kw)
        y = np.array([stopped.final_state[n] for n in names])
        dense = run.arrays["samples"][k, : len(names)]
        np.testing.assert_array_less(np.abs(dense - y), 10 * TOL * (1 + np.abs(y)))
    table = run.tables["samples"]
    np.testing.assert_array_equal(table["t"], ts)  # the times as asked, in seconds
    plain = lieavg.simulate(years=YEARS, **kw)  # output times change no step: same end
    assert plain.final_state == run.final_state
    assert run.to_dict()["sample_columns"][0] == "t"


@pytest.mark.parametrize(
    "t_eval, why",
    [([2.0, 1.0], "nondecreasing"), ([0.0, 2 * YEARS * YEAR_S], "span"), ([math.nan], "finite"),
     ([], "nonempty"), ("soon", "numbers")],
)  # fmt: skip
def test_bad_output_times_are_refused(t_eval, why):
    with pytest.raises(UsageError, match=why):
        lieavg.simulate(model="full", j=300, years=YEARS, t_eval=t_eval)


@pytest.fixture(scope="module")
def full_run():
    ts = np.linspace(0.0, YEARS * YEAR_S, 7)
    return lieavg.simulate(model="full", j=300, years=YEARS, tol=TOL, t_eval=ts)


def test_tables_are_named_and_in_si_units(full_run):
    """Every column is in the one table (columns.COLUMNS) with its unit; values are the model's
    times the unit's factor (x in m = x in L times L; t in s = t times the fast time unit)."""
    case = lieavg.Case.from_dict(full_run.case)
    L, tu = case.sail.L, full_run.time_unit_s
    rec = full_run.tables["records"]
    assert rec.names[:2] == ["t", "tau"]
    assert set(rec.names) <= set(COLUMNS)
    raw = full_run.arrays["records"]
    cols = full_run.record_columns
    np.testing.assert_allclose(rec["x"], raw[:, cols.index("x")] * L, rtol=1e-15)
    np.testing.assert_allclose(rec["t"], raw[:, 0] * tu, rtol=1e-15)
    np.testing.assert_allclose(rec["tau"], rec["t"] / case.constants().T_s, rtol=1e-15)
    np.testing.assert_allclose(rec["a"], full_run.arrays["elements"][:, 0] * L, rtol=1e-15)
    assert rec.units["vx"] == "m s-1" and rec.units["Phi"] == "rad s-1"
    first = full_run.tables["samples"]
    np.testing.assert_allclose(first["phi"][0], full_run.phi0, rtol=0)  # the start, exact


@pytest.mark.parametrize("integrator", ["dop853", "taylor"])
def test_an_output_time_at_the_span_end_is_the_final_state(integrator):
    """A time at the end of the span (its conversion to the model's time unit may land an
    ulp past t1) gives the final state, not an unwritten row: to rounding (the Taylor step's
    polynomial at its end against the step's own sum: a few roundings, 8 ulp of 1 + |y|)."""
    for years in (1e-4, 0.0123):
        ts = np.linspace(0.0, years * YEAR_S, 3)
        run = lieavg.simulate(model="full", j=300, years=years, tol=TOL, integrator=integrator,
                              t_eval=ts)  # fmt: skip
        y = np.array(list(run.final_state.values()))
        last = run.arrays["samples"][-1, : len(y)]
        np.testing.assert_array_less(np.abs(last - y), 8 * np.finfo(float).eps * (1 + np.abs(y)))


def test_every_model_names_all_its_columns():
    """The records of each model (full, piecewise, averaged with and without gg) name only
    columns of the table, so every output column has a unit and a description."""
    from lieavg.runtime.integrate import integrator

    for key in ("full_g", "full_piecewise"):
        integ = integrator(key)
        names = [*integ.state_names, *integ.quad_names,
                 *(f"{q}_integral" for q in integ.quad_names)]  # fmt: skip
        assert set(names) <= set(COLUMNS), key
    averaged = lieavg.simulate(model="averaged", order=2, j=10, years=1e-4, gg=True)
    assert set(averaged.record_columns) <= set(COLUMNS)


def test_dataframe_and_xarray_round_trip_through_netcdf(full_run):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("pandas")
    df = full_run.to_dataframe()
    assert list(df.columns) == full_run.tables["samples"].names
    assert df.attrs["units"]["x"] == "m" and df.attrs["model"] == "full_g"
    ds = full_run.to_xarray("records")
    assert ds["t"].attrs["units"] == "s"
    for name in ds.data_vars:
        assert ds[name].attrs["units"] == COLUMNS[name].unit
        assert ds[name].attrs["long_name"] == COLUMNS[name].description
    assert json.loads(ds.attrs["case"]) == full_run.case
    back = xr.open_dataset(io.BytesIO(full_run.tables["records"].encode("netcdf")),
                           engine="scipy", decode_timedelta=False)  # fmt: skip
    xr.testing.assert_identical(back.load(), ds)
    assert back.to_dataframe().shape == (len(ds["t"]), len(ds.data_vars))


def test_format_writes_tables_that_read_back(tmp_path, capsys):
    """simulate --out --format csv/json/netcdf: each file holds the same table; CSV has its
    units in # lines (numpy and pandas skip them), JSON and netCDF as fields."""
    from lieavg.runtime.tables import read_json_table

    out = tmp_path / "run"
    assert main(["simulate", "--model", "averaged", "--order", "2", "--j", "300", "--years",
                 "0.002", "--every", "1d", "--out", str(out), "--format", "csv", "--format",
                 "json", "--format", "netcdf", "--quiet"]) == 0  # fmt: skip
    capsys.readouterr()
    csv = next(out.glob("*.samples.csv"))
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert "# x [m]: position, x component" in csv.read_text()
    table = read_json_table(next(out.glob("*.samples.json")))
    np.testing.assert_array_equal(data["x"], table["x"])
    np.testing.assert_array_equal(table["t"], np.arange(len(table)) * 86400.0)
    xr = pytest.importorskip("xarray")
    ds = xr.open_dataset(next(out.glob("*.samples.nc")), engine="scipy", decode_timedelta=False)
    np.testing.assert_array_equal(ds["x"].values, table["x"])
    assert ds["vx"].attrs["units"] == "m s-1"
    ds.close()
    assert len(list(out.glob("*.records.*"))) == 3


def test_format_needs_out(capsys):
    assert main(["simulate", "--model", "full", "--j", "1", "--format", "csv"]) == 2
    assert "--format writes the tables into the --out folder" in capsys.readouterr().err


def test_averaged_area_factor_is_reported():
    """The averaged run's A_eff is the order-N series at its J (the value its rhs flies with);
    the gg model's varies along the orbit, and the output says so instead of a bare nan."""
    from lieavg.runtime.case import paper
    from lieavg.symbolic.series_numeric import area_factors_numeric

    case = paper()
    run = lieavg.simulate(model="averaged", order=4, j=300, years=1e-4)
    assert run.A_eff == area_factors_numeric(run.J, case.sail.alpha, case.sail.eta, 4)[0]
    gg = lieavg.simulate(model="averaged", order=2, j=300, years=1e-4, gg=True)
    assert math.isnan(gg.A_eff) and "varies along the orbit" in gg.A_eff_note


def test_docs_list_every_column_with_its_unit():
    text = (ROOT / "docs" / "outputs.md").read_text()
    for c in COLUMNS.values():
        assert f"| `{c.name}` | {c.unit} |" in text, c.name
