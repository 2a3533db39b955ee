"""clamp_speed at the edge of the floats (issue 15: ``[1e308, 1e308]`` as a velocity command).

Warnings are errors in this suite, so an overflow inside the norm fails these tests by
itself; the expected values are the closed form max_speed * u / |u| computed by hand."""

import math

import numpy as np
import pytest

from pe_ros import scenario_file
from pe_ros.core.sim.fleet import Fleet, clamp_speed

SCENARIO = """
name: clamp
domain: {lower: [-10, -10], upper: [10, 10]}
flow: {model: uniform, velocity: [0.0, 0.0]}
simulation: {dt: 0.1, t_max: 1.0, capture_radius: 0.1}
vehicles:
  - {id: p1, role: pursuer, position: [0, 0], max_speed: 2.0}
  - {id: e1, role: evader, position: [5, 5], max_speed: 1.0, behaviour: stationary}
"""


@pytest.mark.parametrize("u, expected", [
    # bug caught: |u| overflowed to inf (RuntimeWarning) and u * (2 / inf) = [0, 0]: the
    # largest command stopped the vehicle instead of sending it at max speed
    ([1e308, 1e308], [math.sqrt(2.0), math.sqrt(2.0)]),
    ([-1e308, 0.0], [-2.0, 0.0]),
    ([1.7e308, -1.7e308], [math.sqrt(2.0), -math.sqrt(2.0)]),
    ([1e200, 0.0, 1e200], [math.sqrt(2.0), 0.0, math.sqrt(2.0)]),
    # just above the threshold of the scaled path, and an ordinary over-speed command
    ([3e150, 4e150], [1.2, 1.6]),
    ([3.0, 4.0], [1.2, 1.6]),
])
def test_huge_commands_keep_their_direction_at_max_speed(u, expected) -> None:
    got = clamp_speed(np.array(u, dtype=float), 2.0)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, expected, rtol=1e-15, atol=0)


def test_ordinary_commands_are_clamped_exactly_as_before() -> None:
    """Bug caught: a rewrite that scaled every command before the norm would change the last
    bits of ordinary runs (and the regression pins); below the threshold the result must be
    the plain formula's, bit for bit, and a command within max speed is returned unchanged."""
    rng = np.random.default_rng(15)
    for u in rng.normal(scale=3.0, size=(200, 2)):
        s = float(np.linalg.norm(u))
        want = u if s <= 2.0 else u * (2.0 / s)
        assert np.array_equal(clamp_speed(u, 2.0), want)
    slow = np.array([0.5, -0.25])
    assert clamp_speed(slow, 2.0) is slow
    tiny = np.array([1e-200, 1e-200])          # its square underflows to 0: below max speed
    assert clamp_speed(tiny, 2.0) is tiny


def test_fleet_takes_a_huge_command_as_max_speed() -> None:
    """The live path (fleet_sim -> Fleet.set_command): the stored command is finite, at max
    speed along the commanded direction, and one step moves the pursuer by max_speed * dt."""
    fleet = Fleet(scenario_file.parse(SCENARIO))
    applied = fleet.set_command("p1", [1e308, 1e308])
    np.testing.assert_allclose(applied, [math.sqrt(2.0)] * 2, rtol=1e-15)
    fleet.step()
    np.testing.assert_allclose(fleet.positions[0], [0.1 * math.sqrt(2.0)] * 2, rtol=1e-12)
