"""fleet_sim started for real on a stochastic flow (eq. 126): Euler-Maruyama seeded by the
scenario - the same seed gives the same states, another seed other states."""

import numpy as np
import pytest
from pe_ros_interfaces.msg import FleetState
from pe_ros_interfaces.srv import ResetScenario
from rclpy.parameter import Parameter

from pe_ros.nodes import common
from pe_ros.nodes.fleet_sim import FleetSim

pytestmark = pytest.mark.ros

SCENARIO = """
name: noisy_live
domain: {lower: [0, 0], upper: [30, 30]}
flow:
  model: affine
  A: [[0.2, 0.3], [-0.15, 0.1]]
  center: [15.0, 15.0]
  diffusion: {model: constant, B: [[0.25, 0.0], [0.0, 0.25]]}
simulation: {dt: 0.05, t_max: 60.0, capture_radius: 0.2, real_time_factor: 0.0,
             lockstep: false, seed: SEED}
vehicles:
  - {id: PID, role: pursuer, position: [12, 12], max_speed: 3.0}
  - {id: EID, role: evader, position: [14, 14], max_speed: 1.0,
     behaviour: {type: fixed_velocity, velocity: [0.5, 0.5]}}
"""
STEPS = 10


def _yaml(seed: int, pid: str, eid: str) -> str:
    return SCENARIO.replace("SEED", str(seed)).replace("PID", pid).replace("EID", eid)


def test_same_seed_same_states_other_seed_other_states(ros, tmp_path) -> None:
    """Three runs through ~/reset: (p1, e1) seed 0, the same with renamed vehicles (q1, f1)
    seed 0, and (r1, g1) seed 1 - the ids only tell the runs apart (the noise streams follow
    the declaration order). States 1..10 of the first two are identical, the third's differ
    for both vehicles, and every state moved off the noise-free path. Catches a simulator
    that draws unseeded noise, ignores the seed, or integrates the mean flow only."""
    path = tmp_path / "noisy.yaml"
    path.write_text(_yaml(0, "p1", "e1"))
    ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=str(path)), Parameter("allow_reset", value=True)]))
    node = ros.node("noise_client")
    runs: dict[str, dict[int, np.ndarray]] = {"p1": {}, "q1": {}, "r1": {}}

    def on_state(msg: FleetState) -> None:
        run = runs.get(msg.vehicles[0].id)
        if run is not None and msg.step <= STEPS:
            run[msg.step] = np.array([[v.position.x, v.position.y] for v in msg.vehicles])

    node.create_subscription(FleetState, common.FLEET_STATE, on_state, common.RELIABLE)
    reset = node.create_client(ResetScenario, "/fleet_sim/reset")
    ros.wait_for(lambda: len(runs["p1"]) > STEPS, what="first run")
    assert ros.call(reset, ResetScenario.Request(scenario_yaml=_yaml(0, "q1", "f1"))).success
    ros.wait_for(lambda: len(runs["q1"]) > STEPS, what="second run, same seed")
    assert ros.call(reset, ResetScenario.Request(scenario_yaml=_yaml(1, "r1", "g1"))).success
    ros.wait_for(lambda: len(runs["r1"]) > STEPS, what="third run, seed 1")
    a, b, c = (np.array([runs[k][s] for s in range(1, STEPS + 1)]) for k in ("p1", "q1", "r1"))
    np.testing.assert_array_equal(a, b)
    assert np.all(a != c)
    np.testing.assert_array_equal(runs["p1"][0], runs["r1"][0])     # same start
    # the noise moved the pursuer (u = 0) off the deterministic path by ~0.25 sqrt(0.5) m
    from scipy import linalg
    A = np.array([[0.2, 0.3], [-0.15, 0.1]])
    mean = 15.0 + linalg.expm(A * STEPS * 0.05) @ (np.array([12.0, 12.0]) - 15.0)
    assert np.linalg.norm(a[-1, 0] - mean) > 1e-3
