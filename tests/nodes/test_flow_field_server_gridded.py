"""flow_field_server started for real on the gridded 3D wind of chapter5_wind (section 5.5)."""

import numpy as np
import pytest
from geometry_msgs.msg import Point
from pe_ros_interfaces.msg import FlowGrid
from pe_ros_interfaces.srv import QueryFlow
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from pe_ros import scenario_file
from pe_ros.conversions import flow_grid_arrays, seconds_from_stamp, stamp_from_seconds
from pe_ros.nodes import common
from pe_ros.nodes.flow_field_server import FlowFieldServer

pytestmark = pytest.mark.ros


def test_serves_the_gridded_wind_in_3d(ros) -> None:
    """The latched grid holds the wind at its own points in 3D (all three components, in
    the order of the points), point queries and Jacobians are the field's, a point outside
    the domain is refused, and /clock brings a re-published grid of the later field.
    Catches a server with 2D assumptions (w or z dropped), values out of step with the
    points, or a grid never refreshed for an unsteady gridded field."""
    flow = scenario_file.load("chapter5_wind").flow
    server = ros.add(FlowFieldServer(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter5_wind")]))
    node = ros.node("wind_client")
    grids: list[FlowGrid] = []
    node.create_subscription(FlowGrid, common.FLOW_GRID, grids.append, common.LATCHED)
    ros.wait_for(lambda: grids, what="latched wind grid")
    pts, vel = flow_grid_arrays(grids[0])
    assert grids[0].dimension == 3 and grids[0].shape.tolist() == [17, 17, 17]
    assert pts.min() == 0.0 and pts.max() == 128.0
    np.testing.assert_allclose(vel, flow.velocity(pts, 0.0), rtol=0, atol=1e-12)
    assert np.abs(vel[:, 2]).max() > 0.5              # the roll vortex's vertical wind
    assert grids[0].speed_bound == pytest.approx(flow.speed_bound(server.scenario.domain))

    client = node.create_client(QueryFlow, common.FLOW_QUERY)
    q = np.array([[45.0, 20.0, 30.0], [60.0, 90.0, 30.0]])
    res = ros.call(client, QueryFlow.Request(
        time=1.5, with_jacobian=True, points=[Point(x=a, y=b, z=c) for a, b, c in q]))
    assert res.status == QueryFlow.Response.STATUS_OK
    got = np.array([[v.x, v.y, v.z] for v in res.velocities])
    np.testing.assert_allclose(got, flow.velocity(q, 1.5), rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.reshape(res.jacobians, (2, 3, 3)), flow.jacobian(q, 1.5),
                               rtol=0, atol=1e-12)
    res = ros.call(client, QueryFlow.Request(time=1.5, points=[Point(x=50.0, y=50.0, z=130.0)]))
    assert res.status == QueryFlow.Response.STATUS_OUT_OF_DOMAIN

    clock = node.create_publisher(Clock, common.CLOCK, common.SENSOR)
    ros.wait_matched(clock, *ros.endpoints(server, common.CLOCK))
    clock.publish(Clock(clock=stamp_from_seconds(1.0)))
    ros.wait_for(lambda: len(grids) >= 2, what="re-published wind grid")
    assert seconds_from_stamp(grids[-1].header.stamp) == 1.0
    _, vel1 = flow_grid_arrays(grids[-1])
    np.testing.assert_allclose(vel1, flow.velocity(pts, 1.0), rtol=0, atol=1e-12)
    assert np.abs(vel1 - vel).max() > 0.5             # the field did change in time
