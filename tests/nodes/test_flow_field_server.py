"""flow_field_server started for real: latched grid, query service, error statuses."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Point
from pe_ros_interfaces.msg import FlowGrid
from pe_ros_interfaces.srv import QueryFlow
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from pe_ros.conversions import flow_grid_arrays, seconds_from_stamp, stamp_from_seconds
from pe_ros.nodes import common
from pe_ros.nodes.flow_field_server import FlowFieldServer

pytestmark = pytest.mark.ros


def start(ros, scenario: str) -> FlowFieldServer:
    return ros.add(FlowFieldServer(context=ros.context,
                                   parameter_overrides=[Parameter("scenario", value=scenario)]))


def test_latched_grid_and_queries(ros) -> None:
    server = start(ros, "chapter2_one_target")
    client_node = ros.node("flow_client")
    grids: list[FlowGrid] = []
    client_node.create_subscription(FlowGrid, common.FLOW_GRID, grids.append, common.LATCHED)
    ros.wait_for(lambda: grids, what="latched flow grid")
    pts, vel = flow_grid_arrays(grids[0])
    assert grids[0].shape[:2].tolist() == [31, 31]
    np.testing.assert_allclose(vel, np.broadcast_to([-0.4, 0.3], vel.shape), atol=1e-15)
    assert pts.min() == -10.0 and pts.max() == 20.0

    client = client_node.create_client(QueryFlow, common.FLOW_QUERY)
    req = QueryFlow.Request(time=1.0, points=[Point(x=1.0, y=2.0), Point(x=3.0, y=-4.0)])
    res = ros.call(client, req)
    assert res.status == QueryFlow.Response.STATUS_OK
    assert res.velocities[1].x == pytest.approx(-0.2 - 0.2 * math.cos(1.0))
    assert res.velocities[1].y == pytest.approx(0.3)

    res = ros.call(client, QueryFlow.Request(time=1.0, points=[Point(x=math.nan)]))
    assert res.status == QueryFlow.Response.STATUS_INVALID_INPUT and res.velocities == []
    res = ros.call(client, QueryFlow.Request(time=1.0, points=[Point(x=500.0)]))
    assert res.status == QueryFlow.Response.STATUS_OUT_OF_DOMAIN and "outside" in res.message
    res = ros.call(client, QueryFlow.Request(time=-1.0, points=[Point()]))
    assert res.status == QueryFlow.Response.STATUS_INVALID_INPUT
    # a time-varying field is re-published as simulation time passes (/clock)
    clock = client_node.create_publisher(Clock, common.CLOCK, common.SENSOR)
    ros.wait_matched(clock, *ros.endpoints(server, common.CLOCK))
    clock.publish(Clock(clock=stamp_from_seconds(1.0)))
    ros.wait_for(lambda: len(grids) >= 2, what="re-published grid")
    assert seconds_from_stamp(grids[-1].header.stamp) == 1.0
    _, vel1 = flow_grid_arrays(grids[-1])
    np.testing.assert_allclose(vel1[0], [-0.2 - 0.2 * math.cos(1.0), 0.3], atol=1e-15)

    # still serving after the bad queries
    res = ros.call(client, QueryFlow.Request(time=0.0, points=[Point()]))
    assert res.status == QueryFlow.Response.STATUS_OK
    assert res.velocities[0].x == pytest.approx(-0.4)


AFFINE = """
name: affine
domain: {lower: [0, 0], upper: [25, 25]}
flow: {model: affine, A: [[0.2, 0.3], [-0.15, 0.1]], center: [15, 15]}
vehicles:
  - {id: p1, role: pursuer, position: [13, 13], max_speed: 1.5}
  - {id: e1, role: evader, position: [14, 15], max_speed: 1.0}
"""


def test_jacobian_of_an_affine_field(ros, tmp_path) -> None:
    sc = tmp_path / "affine.yaml"
    sc.write_text(AFFINE)
    start(ros, str(sc))
    node = ros.node("jac_client")
    client = node.create_client(QueryFlow, common.FLOW_QUERY)
    res = ros.call(client, QueryFlow.Request(time=0.0, points=[Point(x=20.0, y=3.0)],
                                             with_jacobian=True))
    assert res.status == QueryFlow.Response.STATUS_OK
    assert [res.velocities[0].x, res.velocities[0].y] == pytest.approx(
        [0.2 * 5 + 0.3 * -12, -0.15 * 5 + 0.1 * -12])
    assert list(res.jacobians) == pytest.approx([0.2, 0.3, -0.15, 0.1])


def test_malformed_fleet_states_are_refused_and_the_server_keeps_serving(ros, tmp_path) -> None:
    """An unknown role (KeyError in the conversion: it stopped the node), a wrong dimension
    and a NaN position get no /<id>/flow; the good state sent after them on the same topic
    (so handled after them) gets the field at its vehicles, equal to the core's."""
    from geometry_msgs.msg import TwistStamped
    from pe_ros_interfaces.msg import FleetState

    from pe_ros import scenario_file
    from pe_ros.conversions import fleet_state_msg, stamp_nanos
    from pe_ros.core.sim.fleet import Fleet

    path = tmp_path / "affine.yaml"
    path.write_text(AFFINE)
    server = start(ros, str(path))
    sc = scenario_file.load(str(path))
    snap = Fleet(sc).snapshot()
    node = ros.node("fleet_feeder")
    flows: list[TwistStamped] = []
    node.create_subscription(TwistStamped, common.flow_topic("e1"), flows.append,
                             common.SENSOR)
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(server, common.FLEET_STATE),
                     *ros.endpoints(node, common.flow_topic("e1")),
                     *ros.endpoints(server, common.flow_topic("e1")))
    bad = [fleet_state_msg(snap) for _ in range(3)]
    bad[0].vehicles[0].role = 5
    bad[1].dimension = 3
    bad[2].vehicles[1].position.x = math.nan
    for k, msg in enumerate(bad):
        msg.header.stamp = stamp_from_seconds(1.0 + k)
        pub.publish(msg)
    good = fleet_state_msg(snap)
    good.header.stamp = stamp_from_seconds(9.0)
    pub.publish(good)
    ros.wait_for(lambda: flows, what="the flow at the good state")
    assert [stamp_nanos(f.header.stamp) for f in flows] == [stamp_nanos(good.header.stamp)]
    w = sc.flow.velocity(snap.positions, 9.0)[1]
    assert [flows[0].twist.linear.x, flows[0].twist.linear.y] == pytest.approx(w, abs=1e-12)
