"""Fleet stepping: clamping, stale commands, behaviours, capture."""

import numpy as np
import pytest

from pe_ros import scenario_file
from pe_ros.core.sim.fleet import Fleet

SCENARIO = """
name: tiny
dimension: 2
domain: {lower: [-50, -50], upper: [50, 50]}
flow: {model: uniform, velocity: [0.1, 0.0]}
simulation: {dt: 0.1, t_max: 5.0, capture_radius: 0.2, command_timeout: 0.25}
vehicles:
  - {id: p1, role: pursuer, position: [0, 0], max_speed: 1.0}
  - {id: e1, role: evader, position: [1, 0], max_speed: 0.5,
     behaviour: {type: fixed_velocity, velocity: [0.0, 0.5]}}
  - {id: e2, role: evader, position: [10, 10], max_speed: 0.5, behaviour: stationary}
  - {id: e3, role: evader, position: [-10, 0], max_speed: 0.5,
     behaviour: {type: constant_bearing, bearing: 3.141592653589793}}
"""


@pytest.fixture
def fleet() -> Fleet:
    sc = scenario_file.parse(SCENARIO)
    return Fleet(sc)


def test_overspeed_is_clamped_and_nan_rejected(fleet: Fleet) -> None:
    assert np.linalg.norm(fleet.set_command("p1", [3.0, 4.0])) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="not finite"):
        fleet.set_command("p1", [np.nan, 0.0])
    np.testing.assert_allclose(fleet.commands[0], [0.6, 0.8])   # previous one kept


def test_stale_command_holds_zero(fleet: Fleet) -> None:
    fleet.set_command("p1", [1.0, 0.0])
    fleet.step()
    fleet.step()
    assert fleet.controls()[0, 0] == pytest.approx(1.0)     # 0.2 s old: still valid
    fleet.step()
    assert np.all(fleet.controls()[0] == 0.0)               # 0.3 s old > 0.25 s


def test_behaviours(fleet: Fleet) -> None:
    for _ in range(10):
        fleet.step()
    pos = dict(zip(fleet.ids, fleet.positions))
    np.testing.assert_allclose(pos["e1"], [1.0 + 0.1, 0.5], atol=1e-12)    # u + w
    np.testing.assert_allclose(pos["e2"], [10.0, 10.0])                     # moored
    np.testing.assert_allclose(pos["e3"], [-10.0 - 0.5 + 0.1, 0.0], atol=1e-12)


def test_capture_stops_the_evader(fleet: Fleet) -> None:
    caps = []
    while not caps and fleet.time < 3.0:
        e1 = fleet.positions[1]
        fleet.set_command("p1", (e1 - fleet.positions[0]) * 10)
        caps = fleet.step()
    assert [c.evader_id for c in caps] == ["e1"]
    assert caps[0].distance < 0.2
    before = fleet.positions[1].copy()
    fleet.step()
    np.testing.assert_array_equal(fleet.positions[1], before)


def test_three_dimensional_fleet_in_the_hurricane_flow() -> None:
    from scipy.integrate import solve_ivp

    sc = scenario_file.parse("""
name: hurricane3d
dimension: 3
domain: {lower: [0, 0, 0], upper: [128, 128, 128]}
flow: {model: hurricane, A: [[0.2, 0.3, 0], [-0.15, 0.1, 0], [0, 0, 0]], center: [55, 40, 0],
       height: 128}
simulation: {dt: 0.1, t_max: 2.0, capture_radius: 1.0}
vehicles:
  - {id: p1, role: pursuer, position: [60, 20, 30], max_speed: 30}
  - {id: e1, role: evader, position: [50, 50, 40], max_speed: 20,
     behaviour: {type: constant_bearing, direction: [0, 0, 1]}}
""")
    flow = sc.flow
    fleet = Fleet(sc)
    for _ in range(10):
        fleet.step()
    # evader: dX/dt = 20 e_z + w(X), integrated independently
    ref = solve_ivp(lambda t, x: np.array([0, 0, 20.0]) + flow.velocity(x, t), (0, 1.0),
                    [50.0, 50.0, 40.0], rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(fleet.positions[1], ref.y[:, -1], atol=1e-7)
    assert fleet.snapshot().positions.shape == (2, 3)
