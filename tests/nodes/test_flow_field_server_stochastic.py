"""flow_field_server on a stochastic scenario (eq. 126): the grid and the query carry the
drift F as velocities and the diffusion G; deterministic scenarios carry none."""

import numpy as np
import pytest
from geometry_msgs.msg import Point
from pe_ros_interfaces.msg import FlowGrid
from pe_ros_interfaces.srv import QueryFlow
from rclpy.parameter import Parameter

from pe_ros.conversions import flow_grid_arrays
from pe_ros.nodes import common
from pe_ros.nodes.flow_field_server import FlowFieldServer

pytestmark = pytest.mark.ros

A138 = np.array([[0.2, 0.3], [-0.15, 0.1]])


def _start(ros, scenario: str) -> FlowFieldServer:  # type: ignore[no-untyped-def]
    """The server on ``scenario``, with ``~/reset`` enabled (the test loads another)."""
    return ros.add(FlowFieldServer(context=ros.context, parameter_overrides=[
        Parameter("scenario", value=scenario), Parameter("allow_reset", value=True)]))


def test_grid_and_query_serve_the_mean_field_and_g(ros, tmp_path) -> None:
    """Section 6.4's scenario: velocities are F = A (X - X_s) and G = 0.25 I at every node and
    every queried point; an expression G (state dependent) is served at the queried points,
    row-major d x m. Catches G sent transposed or per grid instead of per node, the noise
    mixed into the velocities, and a deterministic scenario advertising a diffusion."""
    _start(ros, "chapter6_stochastic")
    node = ros.node("flow_client")
    grids: list[FlowGrid] = []
    node.create_subscription(FlowGrid, common.FLOW_GRID, grids.append, common.LATCHED)
    ros.wait_for(lambda: grids, what="latched flow grid")
    g = grids[0]
    pts, vel = flow_grid_arrays(g)
    np.testing.assert_allclose(vel, (pts - 15.0) @ A138.T, atol=1e-12)
    assert g.noise_dimension == 2
    G = np.asarray(g.diffusion).reshape(len(pts), 2, 2)
    np.testing.assert_array_equal(G, np.broadcast_to(0.25 * np.eye(2), G.shape))

    client = node.create_client(QueryFlow, common.FLOW_QUERY)
    res = ros.call(client, QueryFlow.Request(time=0.0, points=[Point(x=12.0, y=12.0)]))
    assert res.status == QueryFlow.Response.STATUS_OK and res.noise_dimension == 2
    np.testing.assert_array_equal(res.diffusion, [0.25, 0.0, 0.0, 0.25])
    assert res.velocities[0].x == pytest.approx(-3 * 0.2 - 3 * 0.3)

    # a state-dependent, non-square G (d = 2, m = 1) and a deterministic scenario
    path = tmp_path / "expr.yaml"
    path.write_text("""
name: expr_noise
domain: {lower: [0, 0], upper: [10, 10]}
flow:
  model: uniform
  velocity: [0.1, 0.0]
  diffusion: {model: expression, G: [["0.1*x"], ["0.2*y"]]}
vehicles:
  - {id: p1, role: pursuer, position: [1, 1], max_speed: 1.0}
  - {id: e1, role: evader, position: [5, 5], max_speed: 0.5, behaviour: stationary}
""")
    from pe_ros_interfaces.srv import ResetScenario

    reset = node.create_client(ResetScenario, "/flow_field_server/reset")
    assert ros.call(reset, ResetScenario.Request(scenario=str(path))).success
    ros.wait_for(lambda: any(m.noise_dimension == 1 for m in grids), what="expression grid")
    res = ros.call(client, QueryFlow.Request(
        time=0.0, points=[Point(x=2.0, y=3.0), Point(x=4.0, y=5.0)]))
    assert res.noise_dimension == 1
    np.testing.assert_allclose(res.diffusion, [0.2, 0.6, 0.4, 1.0])


def test_deterministic_scenario_has_no_diffusion(ros) -> None:
    """Catches a server that sends a zero G (or a noise dimension) for a deterministic flow,
    which a consumer would take for a stochastic one."""
    _start(ros, "chapter2_one_target")
    node = ros.node("flow_client_det")
    grids: list[FlowGrid] = []
    node.create_subscription(FlowGrid, common.FLOW_GRID, grids.append, common.LATCHED)
    ros.wait_for(lambda: grids, what="latched flow grid")
    assert grids[0].noise_dimension == 0 and len(grids[0].diffusion) == 0
    client = node.create_client(QueryFlow, common.FLOW_QUERY)
    res = ros.call(client, QueryFlow.Request(time=0.0, points=[Point()]))
    assert res.status == QueryFlow.Response.STATUS_OK
    assert res.noise_dimension == 0 and len(res.diffusion) == 0
