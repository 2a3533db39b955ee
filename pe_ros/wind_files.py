"""Wind files -> :class:`~pe_ros.core.flow.gridded_flow.WindSamples` (section 5.5).

The edge of the ``gridded`` flow model: find the wind variables and their coordinates,
convert units to SI, order the arrays ``(time, x, y[, z])``, flip axes stored in decreasing
order, and report every problem as one :class:`WindFileError`, ``"<file>: <what is wrong>"``.
It lives outside the core because NetCDF is read through xarray.

**NetCDF** (CF conventions; NetCDF-4/HDF5 through h5netcdf, NetCDF-3 through scipy):

* wind: variables with the CF standard names ``eastward_wind`` (or ``x_wind``),
  ``northward_wind`` (``y_wind``) and ``upward_air_velocity``, else named ``u``, ``v``,
  ``w``; units ``m s-1`` (also ``m/s``, ``km h-1``, ``knots``). A grid with a vertical axis
  needs all three, a 2D grid u and v; all with the same dimensions.
* coordinates: the dimension coordinates of the wind variables, recognised by the CF
  ``axis`` attribute (X, Y, Z, T), else ``standard_name`` (``projection_x_coordinate``,
  ``projection_y_coordinate``, ``height`` / ``altitude``, ``time``), else their name
  (``x``, ``y``, ``z``, ``time``). x points east, y north, z up (``positive: down`` is
  refused); space units ``m`` or ``km``; a longitude/latitude grid is refused. Time units
  ``s``, ``min``, ``h`` or ``d``, alone or as ``"<unit> since <date>"``: the values count
  from that date, and simulation time 0 is the date.
* missing values (``_FillValue``, ``missing_value``) are decoded to NaN and refused as NaNs.

**npz** (SI, no units stored; :func:`write_npz` writes it): 1D node coordinates ``x``,
``y`` [, ``z``] [m], optional ``time`` [s], components ``u``, ``v`` [, ``w``] [m/s], each
of shape ``([n_t,] n_x, n_y[, n_z])``, indexed ``[t, i, j, k]`` with ``i`` along x.

Refused, naming the file: a missing file or variable, missing or unknown units, NaN or
fill values, a non-monotonic axis, dimensions that disagree. Coverage of a scenario's domain
is checked by :mod:`pe_ros.scenario_file` with
:meth:`~pe_ros.core.flow.gridded_flow.GriddedFlow.check_covers`.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .core.flow.gridded_flow import AXIS_NAMES, COMPONENT_NAMES, WindSamples

NETCDF_SUFFIXES = (".nc", ".nc4", ".cdf", ".netcdf")
LENGTH_UNITS = {"m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
                "km": 1000.0}
SPEED_UNITS = {"m s-1": 1.0, "m/s": 1.0, "m s^-1": 1.0, "m s**-1": 1.0, "m.s-1": 1.0,
               "meter second-1": 1.0, "metre second-1": 1.0, "meters per second": 1.0,
               "km h-1": 1.0 / 3.6, "km/h": 1.0 / 3.6, "knots": 1852.0 / 3600.0,
               "kt": 1852.0 / 3600.0}
TIME_UNITS = {**dict.fromkeys(("s", "sec", "secs", "second", "seconds"), 1.0),
              **dict.fromkeys(("min", "mins", "minute", "minutes"), 60.0),
              **dict.fromkeys(("h", "hr", "hrs", "hour", "hours"), 3600.0),
              **dict.fromkeys(("d", "day", "days"), 86400.0)}
#: CF standard names of the wind components, in component order
WIND_STANDARD_NAMES = (("eastward_wind", "x_wind"), ("northward_wind", "y_wind"),
                       ("upward_air_velocity",))
_AXIS_STANDARD_NAMES = {"projection_x_coordinate": "X", "projection_y_coordinate": "Y",
                        "height": "Z", "altitude": "Z", "height_above_ground_level": "Z",
                        "time": "T"}
_AXIS_BY_NAME = {"x": "X", "y": "Y", "z": "Z", "time": "T", "t": "T"}
_CF_TIME_UNITS = "seconds since 2000-01-01 00:00:00"


class WindFileError(ValueError):
    """A wind file that cannot be used: ``path`` and ``problem``, ``"<path>: <problem>"``."""

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path, self.problem = str(path), problem
        super().__init__(f"{path}: {problem}")


def read_wind_file(path: str | Path) -> WindSamples:
    """The samples of a ``.nc`` (CF NetCDF) or ``.npz`` wind file (module docstring).
    Raises :class:`WindFileError` naming the file and what is wrong."""
    p = Path(path)
    if not p.is_file():
        raise WindFileError(p, "no such file")
    suffix = p.suffix.lower()
    try:
        if suffix == ".npz":
            return _read_npz(p)
        if suffix in NETCDF_SUFFIXES:
            return _read_netcdf(p)
    except WindFileError:
        raise
    except ValueError as exc:           # WindSamples' checks: axes, shapes, NaNs
        raise WindFileError(p, _one_line(exc)) from None
    raise WindFileError(p, f"unknown wind file type {p.suffix!r} "
                           f"(NetCDF {', '.join(NETCDF_SUFFIXES)} or .npz)")


# -- npz ----------------------------------------------------------------------------------

def write_npz(path: str | Path, samples: WindSamples) -> None:
    """Write ``samples`` as the ``.npz`` layout of the module docstring (compressed)."""
    arrays: dict[str, NDArray[np.float64]] = dict(zip(AXIS_NAMES, samples.axes))
    if samples.times is not None:
        arrays["time"] = samples.times
    for c in range(samples.dimension):
        arrays[COMPONENT_NAMES[c]] = samples.values[..., c]
    np.savez_compressed(path, **arrays)  # type: ignore[arg-type]


def _read_npz(p: Path) -> WindSamples:
    try:
        with np.load(p, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise WindFileError(p, f"cannot be read as .npz ({_one_line(exc)})") from None
    d = 3 if "z" in data else 2
    need = list(AXIS_NAMES[:d]) + list(COMPONENT_NAMES[:d])
    missing = [k for k in need if k not in data]
    if missing:
        raise WindFileError(p, f"missing array(s) {', '.join(missing)} (a {d}D .npz has "
                               f"{', '.join(need)} and optionally time)")
    if d == 2 and "w" in data:
        raise WindFileError(p, "has w but no z axis")
    axes = [np.asarray(data[n], dtype=float) for n in AXIS_NAMES[:d]]
    times = np.asarray(data["time"], dtype=float) if "time" in data else None
    comps = [np.asarray(data[c], dtype=float) for c in COMPONENT_NAMES[:d]]
    shapes = {c: a.shape for c, a in zip(COMPONENT_NAMES, comps)}
    if len(set(shapes.values())) != 1:
        raise WindFileError(p, f"components have different shapes {shapes}")
    return _samples(axes, times, comps)


# -- NetCDF -------------------------------------------------------------------------------

def _xarray(p: Path) -> Any:
    try:
        import xarray as xr
    except ImportError:
        raise WindFileError(p, "reading NetCDF needs xarray and h5netcdf "
                               "(pip install -r requirements/runtime.txt)") from None
    return xr


def _units(attrs: dict, table: dict[str, float], what: str, p: Path) -> float:
    raw = attrs.get("units")
    if raw is None:
        raise WindFileError(p, f"{what} has no units attribute (CF needs one)")
    key = " ".join(str(raw).strip().lower().split())
    if key not in table:
        raise WindFileError(p, f"{what} has units {raw!r} (known: {', '.join(table)})")
    return table[key]


def _time_factor(attrs: dict, what: str, p: Path) -> float:
    raw = attrs.get("units")
    if raw is None:
        raise WindFileError(p, f"{what} has no units attribute (CF needs one)")
    m = re.fullmatch(r"\s*([A-Za-z]+)(\s+since\s+.+)?\s*", str(raw))
    if m is None or m.group(1).lower() not in TIME_UNITS:
        raise WindFileError(p, f"{what} has units {raw!r} (a time unit: s, min, h or d, "
                               f"optionally '<unit> since <date>')")
    return TIME_UNITS[m.group(1).lower()]


def _wind_variable(ds: Any, c: int) -> Any | None:
    for var in ds.data_vars.values():
        if var.attrs.get("standard_name") in WIND_STANDARD_NAMES[c]:
            return var
    return ds.data_vars.get(COMPONENT_NAMES[c])


def _axis_of(ds: Any, dim: str, var: str, p: Path) -> str:
    if dim not in ds.variables:
        raise WindFileError(p, f"dimension {dim!r} of {var} has no coordinate variable "
                               f"(CF: its node coordinates, with units)")
    attrs = ds[dim].attrs
    units = str(attrs.get("units", "")).lower()
    if attrs.get("standard_name") in ("longitude", "latitude") or units.startswith("degree"):
        raise WindFileError(p, f"coordinate {dim!r} is a longitude/latitude axis; a wind "
                               f"grid needs x, y, z in metres")
    axis = str(attrs.get("axis", "")).upper()
    role = axis if axis in ("X", "Y", "Z", "T") else (
        _AXIS_STANDARD_NAMES.get(attrs.get("standard_name", "")) or _AXIS_BY_NAME.get(dim))
    if role is None:
        raise WindFileError(p, f"dimension {dim!r} of {var} is not an x, y, z or time axis "
                               f"(CF axis attribute X, Y, Z or T)")
    return role


def _read_netcdf(p: Path) -> WindSamples:
    xr = _xarray(p)
    try:
        ds = xr.open_dataset(p, decode_times=False, decode_timedelta=False)
    except (OSError, ValueError, TypeError) as exc:
        raise WindFileError(p, f"cannot be read as NetCDF ({_one_line(exc)})") from None
    with ds:
        found = [_wind_variable(ds, c) for c in range(3)]
        if found[0] is None or found[1] is None:
            missing = [f"{COMPONENT_NAMES[c]} ({' or '.join(WIND_STANDARD_NAMES[c])})"
                       for c in (0, 1) if found[c] is None]
            raise WindFileError(p, f"no wind variable {' or '.join(missing)} "
                                   f"(variables: {', '.join(map(str, ds.data_vars)) or 'none'})")
        u = found[0]
        roles = {_axis_of(ds, str(dim), str(u.name), p): str(dim) for dim in u.dims}
        if len(roles) != u.ndim:
            raise WindFileError(p, f"{u.name} has two dimensions on one axis {u.dims}")
        d = 3 if "Z" in roles else 2
        if "X" not in roles or "Y" not in roles:
            raise WindFileError(p, f"{u.name} must have x and y dimensions, has {u.dims}")
        if d == 3 and found[2] is None:
            raise WindFileError(p, f"no wind variable w ({WIND_STANDARD_NAMES[2][0]}): a grid "
                                   f"with a vertical axis needs u, v and w")
        if d == 2 and found[2] is not None:
            raise WindFileError(p, f"has vertical wind {found[2].name} but no z axis")
        comps_vars = found[:d]
        for var in comps_vars[1:]:
            if set(var.dims) != set(u.dims):
                raise WindFileError(p, f"{var.name} has dimensions {var.dims}, "
                                       f"{u.name} has {u.dims}")
        order = ([roles["T"]] if "T" in roles else []) + [roles[a] for a in "XYZ"[:d]]
        axes = []
        for a in "XYZ"[:d]:
            coord = ds[roles[a]]
            if a == "Z" and str(coord.attrs.get("positive", "up")).lower() == "down":
                raise WindFileError(p, f"coordinate {roles[a]!r} has positive: down; store "
                                       f"height (positive up)")
            factor = _units(coord.attrs, LENGTH_UNITS, f"coordinate {roles[a]!r}", p)
            axes.append(np.asarray(coord.values, dtype=float) * factor)
        times = None
        if "T" in roles:
            coord = ds[roles["T"]]
            times = np.asarray(coord.values, dtype=float) * _time_factor(
                coord.attrs, f"coordinate {roles['T']!r}", p)
        comps = []
        for var in comps_vars:
            factor = _units(var.attrs, SPEED_UNITS, f"variable {var.name}", p)
            comps.append(np.asarray(var.transpose(*order).values, dtype=float) * factor)
    return _samples(axes, times, comps)


def write_netcdf(path: str | Path, samples: WindSamples, *, attrs: dict[str, str] | None = None,
                 float32: bool = True) -> None:
    """Write ``samples`` as a CF-1.8 NetCDF-4 file (h5netcdf, zlib level 4): coordinates
    ``x``, ``y`` [, ``z``] [m] and ``time`` (seconds since a reference date = simulation
    time 0), variables ``u``, ``v`` [, ``w``] [m s-1] with their CF standard names,
    dimensions in CF order ``(time, z, y, x)``. ``float32`` stores the components in single
    precision (coordinates stay double); ``attrs`` are global attributes."""
    xr = _xarray(Path(path))
    d = samples.dimension
    std = {"x": "projection_x_coordinate", "y": "projection_y_coordinate", "z": "height"}
    coords: dict[str, Any] = {}
    for n, ax in zip(AXIS_NAMES, samples.axes):
        a = {"units": "m", "axis": n.upper(), "standard_name": std[n]}
        if n == "z":
            a["positive"] = "up"
        coords[n] = (n, np.asarray(ax), a)
    space = tuple(reversed(AXIS_NAMES[:d]))                  # CF order: (z,) y, x
    dims: tuple[str, ...] = space
    vals = samples.snapshots()                               # (n_t, x, y[, z], d)
    if samples.times is not None:
        coords["time"] = ("time", np.asarray(samples.times),
                          {"units": _CF_TIME_UNITS, "axis": "T", "standard_name": "time"})
        dims = ("time",) + space
    data_vars = {}
    encoding = {}
    for c in range(d):
        comp = np.transpose(vals[..., c], (0,) + tuple(range(d, 0, -1)))
        if samples.times is None:
            comp = comp[0]
        name = COMPONENT_NAMES[c]
        data_vars[name] = (dims, comp, {"units": "m s-1",
                                        "standard_name": WIND_STANDARD_NAMES[c][0]})
        encoding[name] = {"zlib": True, "complevel": 4,
                          **({"dtype": "float32"} if float32 else {})}
    ds = xr.Dataset(data_vars, coords=coords,
                    attrs={"Conventions": "CF-1.8", **(attrs or {})})
    ds.to_netcdf(path, engine="h5netcdf", encoding=encoding)


# -- shared -------------------------------------------------------------------------------

def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


def _samples(axes: list[NDArray[np.float64]], times: NDArray[np.float64] | None,
             comps: list[NDArray[np.float64]]) -> WindSamples:
    """Stack components, flip axes stored in decreasing order, validate (ValueError)."""
    values = np.stack(comps, axis=-1)
    lead = 0 if times is None else 1
    if times is not None and times.ndim == 1 and times.size > 1 and np.all(np.diff(times) < 0):
        times, values = times[::-1], values[::-1]
    for a, ax in enumerate(axes):
        if ax.ndim == 1 and ax.size > 1 and np.all(np.diff(ax) < 0):
            axes[a] = ax[::-1]
            values = np.flip(values, axis=lead + a)
    return WindSamples(tuple(axes), values, times)


__all__ = ["NETCDF_SUFFIXES", "WindFileError", "read_wind_file", "write_netcdf", "write_npz"]
