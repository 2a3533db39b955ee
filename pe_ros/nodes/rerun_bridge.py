"""rerun_bridge: streams everything pe_ros publishes to Rerun, timeline ``sim_time``.

Subscribes to the fleet state, the flow grid, assignments, captures and encounters and
hands them to :class:`pe_ros.viz.message_sink.MessageSink` (the same code converts bags
offline). Writes an ``.rrd`` by default (``rrd_path``); ``spawn`` opens the native viewer,
``serve`` a headless web viewer on ``bind_address``:``web_port`` (gRPC on ``grpc_port``).

The fleet-state subscription is made only once the (latched) flow grid has arrived, or
after ``flow_wait`` wall seconds without one: fleet_sim does not step before its
subscribers are there, so a short run cannot end before the bridge has matched the flow
server (each topic is discovered on its own; under load the grid could come too late).
"""

from __future__ import annotations

import time

from pe_ros_interfaces.msg import (
    AssignmentArray,
    CaptureEvent,
    EncounterArray,
    FleetState,
    FlowGrid,
    ReachabilityPlan,
    ZermeloVoronoiCells,
)
from rclpy.node import Node

from ..viz.message_sink import MessageSink
from ..viz.rerun_logger import RerunLogger, default_blueprint
from ..viz.rerun_sinks import SinkSettings, open_recording, stop_server
from . import common
from .parameters import at_least, greater_than, parameters_of
from .wall_timers import wall_timer


class RerunBridge(Node):
    """Node ``rerun_bridge``: the live run in Rerun, timeline ``sim_time``.

    Logs the fleet state, flow grid, assignments, captures, encounters, Zermelo-Voronoi cells and
    reachability plans through :class:`MessageSink`; writes ``rrd_path``; ``spawn`` / ``serve``
    open a native / web viewer. Takes fleet states once the flow grid has come, or after
    ``flow_wait`` wall s.
    """

    #: on SIGINT / SIGTERM, handle what has already arrived before closing (common.drain)
    drain_on_stop = True

    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("rerun_bridge", **kwargs)
        p = parameters_of(self).declare
        d = SinkSettings()
        self.settings = SinkSettings(
            rrd_path=p("rrd_path", d.rrd_path, ".rrd file to write ('' for none)"),
            spawn=p("spawn", d.spawn, "spawn the native viewer"),
            serve=p("serve", d.serve, "serve a headless web viewer"),
            bind_address=p("bind_address", d.bind_address,
                           "address the served viewer binds (default loopback)"),
            grpc_port=p("grpc_port", d.grpc_port, "gRPC port of the served viewer",
                        check=at_least(1)),
            web_port=p("web_port", d.web_port, "HTTP port of the served web viewer",
                       check=at_least(1)),
        )
        app_id = p("application_id", "pe_ros", "Rerun application id")
        rec_id = p("recording_id", "live", "Rerun recording id")
        scale = p("flow_arrow_scale", 1.0, "arrow length per m/s of flow [m]",
                  check=greater_than(0))
        self.rec, self.server = open_recording(app_id, rec_id, self.settings,
                                               default_blueprint())
        self.logger = RerunLogger(self.rec, trail_every=p(
            "trail_every", 1, "log a trail point every this many fleet states",
            check=at_least(1)))
        self.sink = MessageSink(self.logger, flow_arrow_scale=scale)
        self.flow_wait = p("flow_wait", 5.0, "wall seconds to wait for the flow grid before "
                           "taking fleet states (0: do not wait)", check=at_least(0))
        self.state_sub = None
        self.has_flow = False
        self._started = time.monotonic()     # wall time: /clock may not tick yet
        for topic, msgtype, qos in (
            (common.FLOW_GRID, FlowGrid, common.LATCHED),
            (common.ASSIGNMENTS, AssignmentArray, common.LATCHED_LOG),
            (common.CAPTURES, CaptureEvent, common.LATCHED_LOG),
            (common.ENCOUNTERS, EncounterArray, common.RELIABLE),
            (common.ZVD_CELLS, ZermeloVoronoiCells, common.RELIABLE),
            (common.REACHABILITY_PLAN, ReachabilityPlan, common.LATCHED),
        ):
            self.create_subscription(msgtype, topic,
                                     lambda msg, topic=topic: self._handle(topic, msg), qos)
        self._wait_timer = wall_timer(self, 0.05, self._maybe_take_states)
        self._maybe_take_states()
        self.get_logger().info(f"logging to {self.settings}")

    def _handle(self, topic: str, msg: object) -> None:
        self.has_flow |= topic == common.FLOW_GRID
        self.sink.handle("/" + topic, msg)     # the sink knows the default-namespace names
        if self.has_flow:
            self._maybe_take_states()

    def _maybe_take_states(self) -> None:
        if self.state_sub is not None:
            return
        waited = time.monotonic() - self._started
        if not (self.has_flow or waited >= self.flow_wait):
            return
        if not self.has_flow:
            self.get_logger().warning(f"no flow grid after {self.flow_wait:g} s: taking "
                                      "fleet states without it")
        self.state_sub = self.create_subscription(
            FleetState, common.FLEET_STATE,
            lambda msg: self.sink.handle("/" + common.FLEET_STATE, msg), common.RELIABLE)
        self._wait_timer.cancel()

    def close(self) -> None:
        """Flush and close every sink (the .rrd gets its footer)."""
        self.rec.flush()
        self.rec.disconnect()
        stop_server(self.server)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run pe_ros rerun_bridge`` / ``pe-ros run rerun_bridge``."""
    return common.run_node(RerunBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())
