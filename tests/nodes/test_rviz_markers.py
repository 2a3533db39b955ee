"""rviz_markers started for real: pe_ros messages in over DDS, a MarkerArray out.

Also the pure scene (pe_ros/viz/marker_scene.py): bounded trails, the flow-arrow stride.
"""

import numpy as np
import pytest
from geometry_msgs.msg import Point
from pe_ros_interfaces.msg import (
    Assignment,
    AssignmentArray,
    FleetState,
    FlowGrid,
    VehicleState,
)
from rclpy.parameter import Parameter
from visualization_msgs.msg import Marker, MarkerArray

from pe_ros import conversions as cv
from pe_ros.nodes import common
from pe_ros.nodes.rviz_markers import MARKERS, RvizMarkers
from pe_ros.viz.marker_scene import MarkerScene

pytestmark = pytest.mark.ros


def _state(step: int, positions, *, dimension: int = 2) -> FleetState:  # type: ignore[no-untyped-def]
    msg = FleetState(dimension=dimension, step=step, capture_radius=0.1)
    msg.header.stamp = cv.stamp_from_seconds(0.1 * step)
    for vid, role, (x, y) in zip(("p1", "e1"), (VehicleState.ROLE_PURSUER,
                                               VehicleState.ROLE_EVADER), positions):
        msg.vehicles.append(VehicleState(id=vid, role=role, position=Point(x=x, y=y),
                                         max_speed=1.0))
    return msg


def _flow() -> FlowGrid:
    g = FlowGrid(model="uniform", dimension=2, origin=[0.0, 0.0, 0.0],
                 spacing=[1.0, 1.0, 1.0], shape=[3, 2, 1], speed_bound=0.5)
    g.u = [0.5] * 6
    g.v = [0.0] * 6
    return g


def test_trails_are_bounded_and_arrows_subsampled() -> None:
    """A trail that grew without bound (the Rerun bridge's old quadratic growth) or a flow
    grid drawn with every node of a fine grid would fail here."""
    scene = MarkerScene(trail_length=5, max_arrows=30, arrow_scale=2.0)
    for k in range(12):
        scene.set_fleet(("p1",), np.array([False]), np.array([[float(k), 0.0]]),
                        np.array([False]))
    trail = [la for la in scene.layers() if la.ns == "trails"][0]
    np.testing.assert_array_equal(trail.points[:, 0], [7, 8, 9, 10, 11])
    axes = np.arange(10.0)
    pts = np.stack(np.meshgrid(axes, axes, indexing="ij"), -1).reshape(-1, 2)
    scene.set_flow(pts, np.tile([0.5, -0.25], (100, 1)), (10, 10))
    flow = [la for la in scene.layers() if la.ns == "flow"][0]
    arrows = flow.points.reshape(-1, 2, 3)
    assert len(arrows) == 25             # every 2nd node of 10 per axis: 5 x 5 <= 30 < 10 x 10
    every_2nd = pts.reshape(10, 10, 2)[::2, ::2].reshape(-1, 2)
    np.testing.assert_array_equal(arrows[:, 0, :2], every_2nd)
    np.testing.assert_allclose(arrows[:, 1] - arrows[:, 0], np.tile([1.0, -0.5, 0.0], (25, 1)))


def test_node_publishes_vehicles_assignment_and_flow_and_survives_a_nan_state(ros) -> None:
    """The markers carry the published positions, the active pursuer's line and the flow
    arrows; a NaN state is refused (a node that drew it, or died on it, fails)."""
    node = ros.add(RvizMarkers(context=ros.context, parameter_overrides=[
        Parameter("flow_arrow_scale", value=2.0)]))
    test = ros.node("marker_test")
    got: list[MarkerArray] = []
    sub = test.create_subscription(MarkerArray, MARKERS, got.append, common.LATCHED)
    states = test.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    flow = test.create_publisher(FlowGrid, common.FLOW_GRID, common.LATCHED)
    assign = test.create_publisher(AssignmentArray, common.ASSIGNMENTS, common.LATCHED_LOG)
    ros.wait_matched(sub, states, flow, assign)
    ros.wait_for(lambda: node.count_publishers(common.FLOW_GRID) > 0 and
                 node.count_publishers(common.ASSIGNMENTS) > 0, what="node matched")
    flow.publish(_flow())
    a = AssignmentArray(mode="relay")
    a.assignments.append(Assignment(pursuer_id="p1", target_id="e1",
                                    role=Assignment.ROLE_ACTIVE))
    assign.publish(a)
    ros.wait_for(lambda: len(node.scene.flow_segments) > 0 and node.scene.active,
                 what="flow and assignment received")
    bad = _state(1, [(0.0, 0.0), (float("nan"), 1.0)])
    states.publish(bad)
    states.publish(_state(2, [(1.0, 2.0), (4.0, 1.0)]))
    ros.wait_for(lambda: len(got) >= 1, what="markers")
    by_ns = {m.ns: m for m in got[-1].markers if m.ns != "trails"}
    veh = by_ns["vehicles"]
    assert veh.type == Marker.POINTS and veh.header.frame_id == "world"
    assert [(p.x, p.y, p.z) for p in veh.points] == [(1.0, 2.0, 0.0), (4.0, 1.0, 0.0)]
    line = by_ns["assignments"]
    assert [(p.x, p.y) for p in line.points] == [(1.0, 2.0), (4.0, 1.0)]
    arrows = np.array([(p.x, p.y) for p in by_ns["flow"].points]).reshape(-1, 2, 2)
    assert len(arrows) == 6
    np.testing.assert_allclose(arrows[:, 1] - arrows[:, 0], np.tile([1.0, 0.0], (6, 1)))
    assert by_ns["fronts"].action == Marker.DELETE       # no plan: nothing to draw
    assert node.published == 1                           # the NaN state drew nothing


def test_the_shipped_rviz_config_shows_the_markers() -> None:
    """config/rviz/pe_ros.rviz (installed to share/ with config/) subscribes to the topic,
    namespaces, frame and QoS the node publishes with: a renamed topic or namespace, a fixed
    frame other than the markers' or a volatile subscription (which misses the latched scene
    of a viewer started late) fails."""
    from pathlib import Path

    import yaml

    cfg = yaml.safe_load((Path(__file__).parents[2] / "config/rviz/pe_ros.rviz").read_text())
    root = cfg["Visualization Manager"]
    assert root["Global Options"]["Fixed Frame"] == "world"
    display = next(d for d in root["Displays"]
                   if d["Class"] == "rviz_default_plugins/MarkerArray")
    assert display["Topic"]["Value"] == "/" + MARKERS     # resolved in /
    assert display["Topic"]["Durability Policy"] == "Transient Local"
    assert set(display["Namespaces"]) == {la.ns for la in MarkerScene().layers()} | {"trails"}
