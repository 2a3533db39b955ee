"""Wind files (CF NetCDF through xarray, .npz) and the `gridded` flow of scenario files.

The NetCDF files here are written with xarray directly, in CF's (time, z, y, x) order with
other names, units and a decreasing axis, not with pe_ros's own writer, so a reader that
merely inverts the writer's layout would fail.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pe_ros import scenario_file
from pe_ros.core.flow.gridded_flow import GriddedFlow, WindSamples
from pe_ros.wind_files import WindFileError, read_wind_file, write_netcdf, write_npz

X = np.array([0.0, 20.0, 50.0, 100.0])             # [m]
Y = np.array([0.0, 40.0, 90.0, 128.0])
Z = np.array([0.0, 10.0, 30.0, 70.0, 128.0])
T = np.array([0.0, 30.0, 60.0])                    # [s]


def field(x, y, z, t):
    """Linear in each variable separately: the interpolant must reproduce it exactly."""
    return np.stack([3.0 + 0.1 * x - 0.05 * y + 1e-4 * x * y * z + 0.01 * t,
                     -2.0 + 0.02 * x * 0.5 + 0.03 * y * t / 60.0,
                     0.5 - 0.002 * z + 1e-5 * x * z], axis=-1)


def cf_dataset() -> xr.Dataset:
    """A CF-1.8 wind file as another tool would write it: dims (time, z, y, x); y stored
    north-to-south (decreasing); x in km; time in minutes since a date; variables named
    uwnd/vwnd/wwnd, found by their standard names."""
    tt, zz, yy, xx = np.meshgrid(T, Z, Y[::-1], X, indexing="ij")
    w = field(xx, yy, zz, tt)
    dims = ("time", "z", "y", "x")
    ds = xr.Dataset(
        {"uwnd": (dims, w[..., 0], {"standard_name": "eastward_wind", "units": "m s-1"}),
         "vwnd": (dims, w[..., 1], {"standard_name": "northward_wind", "units": "m/s"}),
         "wwnd": (dims, w[..., 2], {"standard_name": "upward_air_velocity",
                                    "units": "m s-1"}),
         "temperature": (dims, np.zeros(w.shape[:-1]), {"units": "K"})},
        coords={"x": ("x", X / 1000.0, {"units": "km", "axis": "X"}),
                "y": ("y", Y[::-1], {"units": "m", "standard_name": "projection_y_coordinate"}),
                "z": ("z", Z, {"units": "m", "positive": "up", "axis": "Z"}),
                "time": ("time", T / 60.0, {"units": "minutes since 2000-01-01 00:00:00",
                                            "axis": "T"})},
        attrs={"Conventions": "CF-1.8"})
    return ds


def write(ds: xr.Dataset, path: Path) -> Path:
    ds.to_netcdf(path, engine="h5netcdf")
    return path


def test_netcdf_round_trip_of_an_analytic_field(tmp_path: Path) -> None:
    """Standard names, km and minutes converted, CF's axis order transposed to (t, x, y, z),
    the decreasing y axis flipped with its data: the samples equal the field at the nodes,
    and the flow equals the field between them. Catches swapped axes, units left unapplied,
    an axis flipped without its data."""
    samples = read_wind_file(write(cf_dataset(), tmp_path / "wind.nc"))
    for got, want in zip(samples.axes + (samples.times,), (X, Y, Z, T)):
        np.testing.assert_allclose(got, want, rtol=1e-15, atol=1e-12)
    tt, xx, yy, zz = np.meshgrid(T, X, Y, Z, indexing="ij")
    np.testing.assert_allclose(samples.values, field(xx, yy, zz, tt), rtol=1e-14, atol=1e-13)
    flow = GriddedFlow(samples)
    rng = np.random.default_rng(7)
    p = rng.uniform([0, 0, 0], [100, 128, 128], (500, 3))
    t = rng.uniform(0.0, 60.0, 500)
    np.testing.assert_allclose(flow.velocity(p, t), field(*p.T, t), atol=1e-12)


def test_netcdf_3_classic_files_read_through_scipy(tmp_path: Path) -> None:
    """A NetCDF-3 file (written by scipy, not HDF5): catches a reader tied to one backend."""
    path = tmp_path / "classic.nc"
    cf_dataset().to_netcdf(path, engine="scipy")
    assert path.read_bytes()[:3] == b"CDF"
    samples = read_wind_file(path)
    assert samples.shape == (4, 4, 5) and samples.times.tolist() == T.tolist()


def test_own_writers_round_trip(tmp_path: Path) -> None:
    """write_netcdf (float64) and write_npz read back to the same samples, steady and not."""
    rng = np.random.default_rng(8)
    axes = (X, Y, Z)
    for times in (T, None):
        shape = ((3,) if times is not None else ()) + (4, 4, 5, 3)
        samples = WindSamples(axes, rng.normal(size=shape), times)
        for path, writer in ((tmp_path / "a.nc", lambda p, s: write_netcdf(p, s, float32=False)),
                             (tmp_path / "a.npz", write_npz)):
            writer(path, samples)
            back = read_wind_file(path)
            np.testing.assert_array_equal(back.values, samples.values)
            assert (back.times is None) == (times is None)
            for a, b in zip(back.axes, axes):
                np.testing.assert_array_equal(a, b)


def test_npz_written_by_hand_in_the_documented_layout(tmp_path: Path) -> None:
    """The docstring's .npz layout, written with numpy alone, 2D and steady."""
    xx, yy = np.meshgrid(X, Y, indexing="ij")
    path = tmp_path / "w2.npz"
    np.savez(path, x=X, y=Y, u=1.0 + xx, v=2.0 * yy)
    flow = GriddedFlow(read_wind_file(path))
    assert flow.dimension == 2 and flow.is_steady
    np.testing.assert_allclose(flow.velocity(np.array([[10.0, 20.0]]), 0.0), [[11.0, 40.0]])


def _drop(name):
    return lambda ds: ds.__delitem__(name)


def _set(var, index, value):
    def change(ds):
        ds[var][index] = value
    return change


def _attr(var, key, value):
    def change(ds):
        if value is None:
            del ds[var].attrs[key]
        else:
            ds[var].attrs[key] = value
    return change


BAD_NETCDF = [
    ("no_w", _drop("wwnd"), r"no wind variable w \(upward_air_velocity\): a grid with a "
                            r"vertical axis needs u, v and w"),
    ("no_v", _drop("vwnd"), r"no wind variable v \(northward_wind or y_wind\) \(variables: "
                            r"uwnd, wwnd, temperature\)"),
    ("nan", _set("uwnd", (1, 2, 0, 3), np.nan),
     r"u has 1 NaN or infinite sample\(s\), the first at time=30, x=100, y=128, z=30$"),
    ("no_units", _attr("x", "units", None), r"coordinate 'x' has no units attribute"),
    ("bad_units", _attr("vwnd", "units", "K"), r"variable vwnd has units 'K' \(known: m s-1"),
    ("lonlat", _attr("x", "units", "degrees_east"), r"longitude/latitude axis"),
    ("depth", _attr("z", "positive", "down"), r"positive: down"),
    ("bad_time", _attr("time", "units", "fortnights since 2000-01-01"),
     r"coordinate 'time' has units 'fortnights since"),
]


@pytest.mark.parametrize("name,change,message", BAD_NETCDF, ids=[b[0] for b in BAD_NETCDF])
def test_bad_netcdf_files_name_the_file_and_the_problem(tmp_path, name, change, message):
    """Each defect gets its own message, prefixed by the file (one line)."""
    ds = cf_dataset()
    change(ds)
    path = write(ds, tmp_path / f"{name}.nc")
    with pytest.raises(WindFileError, match=message) as info:
        read_wind_file(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)


def test_non_monotonic_axis_and_mismatched_dimensions(tmp_path: Path) -> None:
    """A shuffled axis is refused (a decreasing one is flipped, above); components on other
    dimensions than u's are refused instead of broadcast."""
    ds = cf_dataset()
    ds = ds.assign_coords(z=("z", Z[[0, 2, 1, 3, 4]], ds["z"].attrs))
    with pytest.raises(WindFileError, match=r"axis z is not strictly increasing "
                                            r"\(z\[1\] = 30, z\[2\] = 10\)"):
        read_wind_file(write(ds, tmp_path / "shuffled.nc"))
    ds = cf_dataset()
    ds["vwnd"] = ds["vwnd"].isel(time=0, drop=True)
    with pytest.raises(WindFileError, match=r"vwnd has dimensions \('z', 'y', 'x'\)"):
        read_wind_file(write(ds, tmp_path / "dims.nc"))


def test_bad_files_of_other_kinds(tmp_path: Path) -> None:
    with pytest.raises(WindFileError, match="no such file"):
        read_wind_file(tmp_path / "absent.nc")
    (tmp_path / "w.csv").write_text("x,y\n")
    with pytest.raises(WindFileError, match=r"unknown wind file type '.csv'"):
        read_wind_file(tmp_path / "w.csv")
    (tmp_path / "junk.nc").write_bytes(b"not a netcdf file")
    with pytest.raises(WindFileError, match="cannot be read as NetCDF"):
        read_wind_file(tmp_path / "junk.nc")
    np.savez(tmp_path / "short.npz", x=X, y=Y, z=Z, u=np.zeros((4, 4, 5)), v=np.zeros((4, 4, 5)))
    with pytest.raises(WindFileError, match=r"missing array\(s\) w \(a 3D .npz has x, y, z, "
                                            r"u, v, w and optionally time\)"):
        read_wind_file(tmp_path / "short.npz")


# -- the gridded model in scenario files ---------------------------------------------------

SCENARIO = """
name: wind
dimension: 3
domain: {{lower: [0, 0, 0], upper: [{x_max}, 128, 128]}}
flow: {{model: gridded, file: {file}{extra}}}
simulation: {{t_max: {t_max}}}
vehicles:
  - {{id: p1, role: pursuer, position: [10, 10, 10], max_speed: 30}}
  - {{id: e1, role: evader, position: [50, 50, 50], max_speed: 15}}
"""


def scenario(tmp_path: Path, *, x_max=100, file="../flows/wind.nc", extra="", t_max=1.0):
    (tmp_path / "flows").mkdir(exist_ok=True)
    write(cf_dataset(), tmp_path / "flows" / "wind.nc")
    (tmp_path / "scenarios").mkdir(exist_ok=True)
    path = tmp_path / "scenarios" / "wind.yaml"
    path.write_text(SCENARIO.format(x_max=x_max, file=file, extra=extra, t_max=t_max))
    return path


def test_scenario_reads_the_file_relative_to_itself(tmp_path, monkeypatch) -> None:
    """Run from another folder: a path taken relative to the working directory fails."""
    path = scenario(tmp_path)
    monkeypatch.chdir(tmp_path)             # ../flows/wind.nc from here does not exist
    sc = scenario_file.load(str(path))
    assert isinstance(sc.flow, GriddedFlow) and sc.flow.name == "gridded:wind.nc"
    np.testing.assert_allclose(sc.flow.velocity(np.array([[50.0, 60.0, 40.0]]), 12.0),
                               field(50.0, 60.0, 40.0, 12.0)[None], atol=1e-12)


@pytest.mark.parametrize("kw,message", [
    (dict(file="../flows/other.nc"), r"flows/other.nc: no such file$"),
    (dict(file="[1, 2]"), r"flow.file: must be the path of a .nc or .npz file, got \[1, 2\]$"),
    (dict(t_max=90.0), r"flows/wind.nc: the sampled times 0..60 s do not cover the run's "
                       r"0..90 s \(time_outside 'hold' or 'periodic' extends them\)$"),
])
def test_scenario_wind_file_errors_name_flow_file(tmp_path, kw, message) -> None:
    with pytest.raises(scenario_file.ScenarioError, match=message) as info:
        scenario_file.load(str(scenario(tmp_path, **kw)))
    assert info.value.field == "flow.file"


def test_scenario_time_outside_options(tmp_path) -> None:
    sc = scenario_file.load(str(scenario(tmp_path, t_max=90.0, extra=", time_outside: hold")))
    assert sc.flow.time_outside == "hold"
    with pytest.raises(scenario_file.ScenarioError, match=r"must be error, hold or periodic, "
                                                          r"got 'loop'") as info:
        scenario_file.load(str(scenario(tmp_path, extra=", time_outside: loop")))
    assert info.value.field == "flow.time_outside"


def test_cli_refuses_a_wind_file_that_does_not_cover_the_domain(tmp_path) -> None:
    """The real command line: one line naming the scenario, the field and the wind file,
    exit status 2, no traceback, before anything starts."""
    path = scenario(tmp_path, x_max=128)
    out = subprocess.run([sys.executable, "-m", "pe_ros.cli", "launch", str(path)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    wind = path.parent / "../flows/wind.nc"
    assert out.stderr.strip().splitlines() == [
        f"error: {path}: flow.file: {wind}: the grid's x 0..100 m does not cover the "
        f"domain's x 0..128 m"]
