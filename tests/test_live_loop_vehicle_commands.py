"""fleet_sim's per-vehicle ``<id>/cmd_vel`` subscriptions are made when a publisher appears
(issue 17): 1000 idle ones were 65 % of fleet_sim at 1000 vehicles (rclpy rebuilds the wait set
of every subscription at every spin), and a teleoperation or controller node must still be
heard once it publishes."""

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from rclpy.parameter import Parameter

from pe_ros.nodes import common
from pe_ros.nodes.fleet_sim import FleetSim

pytestmark = pytest.mark.ros

SCENARIO = """\
name: lazy_cmd_vel
dimension: 2
domain: {lower: [-50.0, -50.0], upper: [50.0, 50.0]}
flow: {model: uniform, velocity: [0.0, 0.0]}
simulation: {dt: 0.05, t_max: 1000.0, capture_radius: 0.1, real_time_factor: 1.0,
             lockstep: false}
planner: {mode: relay, law: zermelo, method: I}
vehicles:
  - {id: p0, role: pursuer, position: [0.0, 0.0], max_speed: 1.0}
  - {id: p1, role: pursuer, position: [0.0, 5.0], max_speed: 1.0}
  - {id: e0, role: evader, position: [40.0, 0.0], max_speed: 0.5,
     behaviour: {type: fixed_velocity, velocity: [0.0, 0.0]}}
"""


def _fleet_sim(ros, tmp_path, **params):  # type: ignore[no-untyped-def]
    path = tmp_path / "lazy.yaml"
    path.write_text(SCENARIO)
    overrides = [Parameter("scenario", value=str(path)),
                 Parameter("wait_for_subscribers", value=0),
                 Parameter("pursuer_commanders", value=["*"]),
                 *(Parameter(k, value=v) for k, v in params.items())]
    return ros.add(FleetSim(context=ros.context, parameter_overrides=overrides))


def _subscribers(node, vid: str) -> int:  # type: ignore[no-untyped-def]
    return node.count_subscribers(node.resolve_topic_name(common.cmd_vel_topic(vid)))


def test_cmd_vel_is_subscribed_once_it_has_a_publisher(ros, tmp_path) -> None:
    """Bugs caught: subscriptions made for every vehicle up front (p0, whose topic nobody
    publishes on, subscribed: the O(fleet) wait set per spin), and a lazy subscription that
    never comes or does not take the command (teleoperation of p1, later of p0, unheard).
    The negative (no p0 subscription) is checked after the positive event of the same lookup
    (p1 subscribed)."""
    sim = _fleet_sim(ros, tmp_path)
    node = ros.node("teleop")
    p1 = node.create_publisher(Twist, common.cmd_vel_topic("p1"), common.RELIABLE)
    ros.wait_for(lambda: _subscribers(node, "p1") == 1, what="fleet_sim subscribes p1/cmd_vel")
    assert _subscribers(node, "p0") == 0 and set(sim.cmd_subs) == {"p1"}
    ros.wait_matched(p1, sim.cmd_subs["p1"])     # both ends (see RosHarness.wait_matched)
    row1 = sim.fleet.index_of(["p1"])[0]

    p1.publish(Twist(linear=_v(0.5, -0.25)))
    ros.wait_for(lambda: np.allclose(sim.fleet.commands[row1], [0.5, -0.25]),
                 what="p1's teleop command taken")
    # a second commander appears later: subscribed at a later lookup, and heard
    p0 = node.create_publisher(Twist, common.cmd_vel_topic("p0"), common.RELIABLE)
    ros.wait_for(lambda: _subscribers(node, "p0") == 1, what="fleet_sim subscribes p0/cmd_vel")
    ros.wait_matched(p0, sim.cmd_subs["p0"])
    row0 = sim.fleet.index_of(["p0"])[0]
    p0.publish(Twist(linear=_v(-0.3, 0.4)))
    ros.wait_for(lambda: np.allclose(sim.fleet.commands[row0], [-0.3, 0.4]),
                 what="p0's teleop command taken")


def test_no_cmd_vel_subscription_without_vehicle_commands(ros, tmp_path) -> None:
    """Bug caught: the lazy lookup subscribing although ``vehicle_commands`` is false. The
    negative is read after a positive event of the same node: its odometry publisher of p1
    matched the test's subscriber (fleet_sim's graph lookups ran meanwhile)."""
    from nav_msgs.msg import Odometry

    sim = _fleet_sim(ros, tmp_path, vehicle_commands=False)
    node = ros.node("teleop")
    node.create_publisher(Twist, common.cmd_vel_topic("p1"), common.RELIABLE)
    got: list[Odometry] = []
    node.create_subscription(Odometry, common.odom_topic("p1"), got.append, common.SENSOR)
    ros.wait_for(lambda: len(got) >= 3, what="p1's odometry (published after the lookups)")
    assert _subscribers(node, "p1") == 0 and sim.cmd_subs == {}


def _v(x: float, y: float):  # type: ignore[no-untyped-def]
    from geometry_msgs.msg import Vector3

    return Vector3(x=x, y=y, z=0.0)
