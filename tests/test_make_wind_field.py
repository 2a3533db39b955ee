"""tools/make_wind_field.py and the field it ships (config/flows/synthetic_wind.nc)."""

import runpy
from pathlib import Path

import numpy as np
import pytest

from pe_ros.core.domain import Box
from pe_ros.core.flow.gridded_flow import GriddedFlow
from pe_ros.wind_files import read_wind_file

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "config" / "flows" / "synthetic_wind.nc"


@pytest.fixture(scope="module")
def tool() -> dict:
    return runpy.run_path(str(ROOT / "tools" / "make_wind_field.py"))


def test_shipped_file_is_what_the_tool_makes(tool) -> None:
    """Catches a generator changed without regenerating the file (or a writer that stores
    another layout than the reader expects); the file stays small."""
    shipped = read_wind_file(SHIPPED)
    made = tool["make_samples"]()
    np.testing.assert_array_equal(shipped.values, made.values)
    np.testing.assert_array_equal(shipped.times, made.times)
    for a, b in zip(shipped.axes, made.axes):
        np.testing.assert_array_equal(a, b)
    assert SHIPPED.stat().st_size < 2_000_000


def test_the_analytic_field_is_divergence_free_periodic_and_still_at_the_ground(tool) -> None:
    """div w = 0 by central differences (a sign slip in one curl component leaves
    |div w| ~ |w| / r_c ~ 0.5 /s), w(t + T) = w(t) (the shipped record copies its first
    snapshot to its end), and no wind at z = 0 (log law, damped eddy, imaged roll)."""
    wind, period = tool["synthetic_wind"], tool["PERIOD"]
    rng = np.random.default_rng(5)
    p = rng.uniform([-8.0, -8.0, 0.5], [136.0, 136.0, 136.0], (2000, 3))
    h = 1e-3
    for t in (0.0, 2.7):
        div = sum((wind(*(p + h * e).T, t)[:, k] - wind(*(p - h * e).T, t)[:, k]) / (2 * h)
                  for k, e in enumerate(np.eye(3)))
        grad_scale = np.abs((wind(*(p + h * np.eye(3)[0]).T, t)
                             - wind(*(p - h * np.eye(3)[0]).T, t)) / (2 * h)).max()
        assert np.abs(div).max() < 1e-6 * grad_scale, np.abs(div).max()
    np.testing.assert_allclose(wind(*p.T, 1.3 + period), wind(*p.T, 1.3), atol=1e-12)
    ground = p.copy()
    ground[:, 2] = 0.0
    assert np.abs(wind(*ground.T, 0.4)).max() < 1e-12


def test_shipped_field_has_the_stated_magnitudes() -> None:
    """The docstring's numbers, measured on the shipped samples (m/s): |w| up to ~32 over
    the domain, 14-24 at the six players' starting points (t = 0)."""
    flow = GriddedFlow(read_wind_file(SHIPPED), time_outside="periodic")
    assert 30.0 < flow.speed_bound(Box((0.0, 0.0, 0.0), (128.0, 128.0, 128.0))) < 33.0
    players = np.array([[45, 20, 30], [55, 45, 45], [50, 70, 35], [45, 95, 40],
                        [70, 40, 40], [60, 90, 30]], dtype=float)
    speeds = np.linalg.norm(flow.velocity(players, 0.0), axis=-1)
    assert np.all((speeds > 14.0) & (speeds < 24.5)), speeds
