"""flow_field_server: builds the scenario's flow model and serves it.

Publishes the field sampled on the scenario grid on ``/pe/flow/grid`` (latched), again
every ``publish_period`` of simulation time when the field varies in time (time from
``/clock``); publishes the flow felt by each vehicle on ``/<id>/flow`` (TwistStamped) for the
vehicles whose topic has a subscriber (nobody reads 1000 of them per step: the fleet state
was read and 1000 messages sent for nothing);
answers ``/pe/flow/query`` (points + time -> velocities, optional Jacobians, status).
For a stochastic flow (eq. 126) the velocities are the drift F (the mean field) and the
grid and the query also carry the diffusion G (``noise_dimension``, ``diffusion``).
"""

from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import TwistStamped
from pe_ros_interfaces.msg import FleetState, FlowGrid
from pe_ros_interfaces.srv import QueryFlow
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from .. import conversions as cv
from ..core.flow.flow_field import FlowField
from ..core.flow.flow_grid import grid_axes, sample_on_grid
from ..core.sim.scenario import Scenario
from . import common
from .fleet_arrays import FleetStateLayout, header_and_step, snapshot_from_cdr

#: the most points one ``/pe/flow/query`` may ask for (10^6 points took 29 s of the server)
MAX_QUERY_POINTS = 100_000


class FlowFieldServer(Node):
    """Node ``flow_field_server``: the scenario's flow field.

    Publishes ``/pe/flow/grid`` (FlowGrid, latched; again every ``grid.publish_period`` sim s if
    the flow is unsteady) and, per fleet state, ``/<id>/flow`` (TwistStamped [m/s]); serves
    ``/pe/flow/query`` (QueryFlow) and ``~/reset``.
    """

    #: no callback needs another beside it: single-threaded (parameter ``executor``,
    #: :func:`.common.declare_executor`; the events executor made no measurable difference
    #: to the loop, docs/live_loop.md)
    executor_threads = 1
    #: wall seconds between looking up which ``/<id>/flow`` topics have subscribers
    LISTENERS_PERIOD = 0.5

    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("flow_field_server", **kwargs)
        self.layout: FleetStateLayout | None = None
        self._listened: frozenset[str] = frozenset()
        self._lookup = -np.inf
        self.scenario = common.declare_scenario(self)
        common.declare_executor(self, "single")
        self.grid_pub = self.create_publisher(FlowGrid, common.FLOW_GRID, common.LATCHED)
        self.vehicle_pubs: dict[str, object] = {}
        self.rejected = common.Rejections(self)
        self.create_subscription(Clock, common.CLOCK, self._on_clock, common.SENSOR)
        self.create_subscription(FleetState, common.FLEET_STATE, self._on_fleet, common.RELIABLE,
                                 raw=True)
        self.create_service(QueryFlow, common.FLOW_QUERY, self._on_query)
        common.serve_reset(self, self._reset)
        self._load(self.scenario)

    def _load(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.flow: FlowField = scenario.flow
        self.roles = {v.id: v.role for v in scenario.vehicles}
        for v in scenario.vehicles:     # created up front so recorders see them at once
            self._vehicle_pub(v.id)
        self.next_publish = 0.0
        self.layout, self._lookup = None, -np.inf
        self._publish_grid(0.0)
        self.get_logger().info(
            f"serving {self.flow.name} flow of scenario '{scenario.name}' "
            f"({scenario.dimension}D, grid {scenario.grid.shape})")

    def _publish_grid(self, t: float) -> None:
        origin, spacing, values = sample_on_grid(self.flow, self.scenario.domain,
                                                 self.scenario.grid.shape, t)
        msg = cv.flow_grid_msg(t, self.flow.name, origin, spacing, values,
                               self.flow.speed_bound(self.scenario.domain))
        if self.flow.is_stochastic:
            axes = grid_axes(self.scenario.domain, self.scenario.grid.shape)
            nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
            msg.noise_dimension, msg.diffusion = self._diffusion(nodes, t)
        self.grid_pub.publish(msg)
        self.next_publish = t + self.scenario.grid.publish_period

    def _diffusion(self, pts: np.ndarray, t: float) -> tuple[int, list[float]]:
        """(m, G at ``pts`` row-major (n, d, m)) of a stochastic flow."""
        g = self.flow.diffusion  # type: ignore[attr-defined]
        return int(g.noise_dimension), g.matrix(pts, t).ravel().tolist()

    def _steady(self) -> bool:
        return self.flow.is_steady and (not self.flow.is_stochastic
                                        or self.flow.diffusion.is_steady)  # type: ignore[attr-defined]

    def _on_clock(self, msg: Clock) -> None:
        t = cv.seconds_from_stamp(msg.clock)
        if not self._steady() and t >= self.next_publish - 1e-9:
            try:
                self._publish_grid(t)
            except Exception as exc:  # noqa: BLE001 - anyone may publish /clock
                # a gridded record with time_outside: error raised past its last time and
                # stopped the node; next_publish stays, so a later good time gets its grid
                self.rejected("clock", f"no flow grid at /clock t = {t}: "
                              f"{type(exc).__name__}: {common.short(str(exc), 300)}")

    def _listeners(self) -> frozenset[str]:
        """Ids whose ``/<id>/flow`` has a subscriber, looked up at most every
        ``LISTENERS_PERIOD`` wall seconds."""
        now = time.monotonic()
        if now - self._lookup >= self.LISTENERS_PERIOD:
            self._lookup = now
            self._listened = frozenset(vid for vid, pub in self.vehicle_pubs.items()
                                       if pub.get_subscription_count() > 0)  # type: ignore[attr-defined]
        return self._listened

    def _on_fleet(self, data: bytes) -> None:
        listened = self._listeners()
        if not listened:
            return
        header, step = header_and_step(data)
        try:
            # an unknown role raised here and stopped the node; an id outside the scenario
            # got a publisher of its own (``bad id!``: InvalidTopicNameException, the end)
            snap = snapshot_from_cdr(data, self.scenario.dimension, self.roles, self.layout)
        except cv.MalformedMessage as exc:
            self.rejected(exc.cause, f"rejected fleet state {step}: {exc}")
            return
        if self.layout is None:
            self.layout = FleetStateLayout(snap.ids, snap.roles, header.frame_id,
                                           self.scenario.dimension)
        if not len(snap.ids):
            return
        try:
            w = self.flow.velocity(snap.positions, snap.time)
        except Exception as exc:  # noqa: BLE001 - a bad state must never stop the server
            self.rejected("flow", f"no flow at fleet state {step}: "
                          f"{type(exc).__name__}: {common.short(str(exc), 300)}")
            return
        for vid, wi in zip(snap.ids, w):
            if vid in listened:
                self._vehicle_pub(vid).publish(cv.flow_twist_msg(header, wi))  # type: ignore[attr-defined]

    def _vehicle_pub(self, vid: str):  # type: ignore[no-untyped-def]
        if vid not in self.vehicle_pubs:
            self.vehicle_pubs[vid] = common.vehicle_publisher(
                self, TwistStamped, common.flow_topic(vid), common.SENSOR)
        return self.vehicle_pubs[vid]

    def _on_query(self, req: QueryFlow.Request, res: QueryFlow.Response) -> QueryFlow.Response:
        d = self.flow.dimension
        if len(req.points) > MAX_QUERY_POINTS:
            res.status = QueryFlow.Response.STATUS_INVALID_INPUT
            res.message = (f"{len(req.points)} points, at most {MAX_QUERY_POINTS} per query "
                           "(split the query)")
            self.rejected("query size", f"flow query rejected: {res.message}")
            return res
        pts = cv.points_array(req.points, d)
        if not np.isfinite(req.time) or not np.all(np.isfinite(pts)):
            res.status = QueryFlow.Response.STATUS_INVALID_INPUT
            res.message = "time and every point coordinate must be finite"
        elif req.time < 0:
            res.status = QueryFlow.Response.STATUS_INVALID_INPUT
            res.message = f"time must be >= 0, got {req.time}"
        elif len(pts) and not np.all(self.scenario.domain.contains(pts)):
            bad = int(np.flatnonzero(~self.scenario.domain.contains(pts))[0])
            res.status = QueryFlow.Response.STATUS_OUT_OF_DOMAIN
            res.message = (f"point {bad} {pts[bad].tolist()} is outside the domain "
                           f"{list(self.scenario.domain.lower)}..{list(self.scenario.domain.upper)}")
        else:
            try:
                vel = self.flow.velocity(pts, req.time)
                res.velocities = [cv.vector3(v) for v in vel]
                if req.with_jacobian:
                    res.jacobians = self.flow.jacobian(pts, req.time).ravel().tolist()
                if self.flow.is_stochastic:
                    res.noise_dimension, res.diffusion = self._diffusion(pts, req.time)
                res.status = QueryFlow.Response.STATUS_OK
                res.message = f"{len(pts)} point(s)"
            except Exception as exc:  # noqa: BLE001 - a bad query must never stop the server
                res.status = QueryFlow.Response.STATUS_ERROR
                res.message = f"{type(exc).__name__}: {exc}"
        if res.status != QueryFlow.Response.STATUS_OK:
            self.rejected(f"query status {res.status}", f"flow query rejected: {res.message}")
        return res

    def _reset(self, scenario: Scenario) -> str:
        self._load(scenario)
        return f"loaded {scenario.name}"


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run pe_ros flow_field_server`` / ``pe-ros run flow_field_server``."""
    return common.run_node(FlowFieldServer, args)


if __name__ == "__main__":
    raise SystemExit(main())
