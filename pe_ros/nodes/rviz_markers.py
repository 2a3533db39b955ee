"""rviz_markers: the live run as a ``visualization_msgs/MarkerArray`` for RViz and Foxglove.

Subscribes to the fleet state, the flow grid, the assignments, the Zermelo-Voronoi cells and
the reachability plan, keeps them in a :class:`pe_ros.viz.marker_scene.MarkerScene` and
publishes ``/pe/markers`` (latched, so a viewer started late gets the last scene) every
``every``-th fleet state: vehicles (points, pursuers blue, evaders red, captured grey),
their trails (the last ``trail_length`` positions), assignment lines (active pursuer ->
target), flow arrows (line segments of ``flow_arrow_scale`` m per m/s, at most
``max_arrows``), ZV cells and the last plan's fronts and usable-set boundary. Frame
``frame_id`` (default ``world``, the frame of every pe_ros position).

A malformed message is refused with a throttled log line and the node keeps running
(:class:`~pe_ros.nodes.common.Rejections`); the markers never read values that are not
finite.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from pe_ros_interfaces.msg import (
    AssignmentArray,
    FleetState,
    FlowGrid,
    ReachabilityPlan,
    ZermeloVoronoiCells,
)
from rclpy.node import Node
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .. import conversions as cv
from ..core.sim.scenario import EVADER
from ..viz.marker_scene import Layer, MarkerScene
from . import common
from .parameters import at_least, greater_than, parameters_of

MARKERS = "pe/markers"

_KIND = {"points": Marker.POINTS, "line_list": Marker.LINE_LIST,
         "line_strip": Marker.LINE_STRIP}


class RvizMarkers(Node):
    """Node ``rviz_markers``: ``/pe/markers`` (MarkerArray) from pe_ros's topics (module
    docstring)."""

    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("rviz_markers", **kwargs)
        p = parameters_of(self).declare
        self.frame_id = p("frame_id", "world", "frame of the markers (pe_ros's world frame)")
        self.every = p("every", 1, "publish every this many fleet states", check=at_least(1))
        self.width = p("line_width", 0.05, "line and point size [m]", check=greater_than(0))
        self.scene = MarkerScene(
            trail_length=p("trail_length", 200, "trail points kept per vehicle",
                           check=at_least(0)),
            max_arrows=p("max_arrows", 400, "flow arrows at most", check=at_least(0)),
            arrow_scale=p("flow_arrow_scale", 1.0, "arrow length per m/s of flow [m]",
                          check=greater_than(0)))
        self.rejected = common.Rejections(self)
        self.count = 0
        self.published = 0
        self.dim = 2                 # from the fleet state (a plan does not say)
        self.pub = self.create_publisher(MarkerArray, MARKERS, common.LATCHED)
        for topic, msgtype, qos, handler in (
            (common.FLEET_STATE, FleetState, common.RELIABLE, self._fleet),
            (common.FLOW_GRID, FlowGrid, common.LATCHED, self._flow),
            (common.ASSIGNMENTS, AssignmentArray, common.LATCHED_LOG, self._assignments),
            (common.ZVD_CELLS, ZermeloVoronoiCells, common.RELIABLE, self._zvd),
            (common.REACHABILITY_PLAN, ReachabilityPlan, common.LATCHED, self._plan),
        ):
            self.create_subscription(msgtype, topic,
                                     lambda msg, t=topic, h=handler: self._guard(t, h, msg),
                                     qos)

    def _guard(self, topic: str, handler, msg) -> None:  # type: ignore[no-untyped-def]
        try:
            handler(msg)
        except (ValueError, KeyError, IndexError, TypeError) as exc:
            self.rejected(topic, f"rejected a message on {topic}: {exc}")

    def _fleet(self, msg: FleetState) -> None:
        snap = cv.snapshot_from_msg(msg)
        if not (np.isfinite(snap.positions).all() and msg.dimension in (2, 3)):
            raise ValueError("a position that is not finite, or a dimension other than 2, 3")
        self.dim = int(msg.dimension)
        evader = np.array([r == EVADER for r in snap.roles], bool)
        self.scene.set_fleet(snap.ids, evader, snap.positions, snap.captured)
        self.count += 1
        if self.count % self.every == 0:
            self.publish(msg.header.stamp)

    def _flow(self, msg: FlowGrid) -> None:
        pts, vel = cv.flow_grid_arrays(msg)
        self.scene.set_flow(pts, vel, tuple(int(s) for s in msg.shape)[:int(msg.dimension)])

    def _assignments(self, msg: AssignmentArray) -> None:
        self.scene.set_assignments(cv.active_pursuers(msg))

    def _zvd(self, msg: ZermeloVoronoiCells) -> None:
        _, cells, _ = cv.zvd_cells_arrays(msg)
        self.scene.set_zvd(cells)

    def _plan(self, msg: ReachabilityPlan) -> None:
        snapshots, _ = cv.reachability_plan_arrays(msg, self.dim)
        if snapshots:
            last = snapshots[-1]
            self.scene.set_plan(list(last.fronts.values()), last.usable)

    def marker(self, layer: Layer, stamp) -> Marker:  # type: ignore[no-untyped-def]
        """One layer as a Marker (ADD; an empty layer DELETEs its marker)."""
        m = Marker()
        m.header.frame_id = self.frame_id
        m.header.stamp = stamp
        m.ns, m.id, m.type = layer.ns, layer.key, _KIND[layer.kind]
        m.action = Marker.ADD if len(layer.points) else Marker.DELETE
        m.pose.orientation.w = 1.0
        size = 3.0 * self.width if layer.kind == "points" else self.width
        m.scale.x = m.scale.y = m.scale.z = float(size)
        m.color = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
        m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in layer.points]
        m.colors = [ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))
                    for r, g, b, a in layer.colors]
        return m

    def publish(self, stamp) -> None:  # type: ignore[no-untyped-def]
        """Publish the whole scene now."""
        self.pub.publish(MarkerArray(markers=[self.marker(layer, stamp)
                                              for layer in self.scene.layers()]))
        self.published += 1


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run pe_ros rviz_markers`` / ``pe-ros run rviz_markers``."""
    return common.run_node(RvizMarkers, args)


if __name__ == "__main__":
    raise SystemExit(main())
