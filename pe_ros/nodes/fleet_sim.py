"""fleet_sim: the simulated fleet and the owner of simulation time.

Steps :class:`pe_ros.core.sim.fleet.Fleet` with a fixed dt, publishes ``/clock``, the fleet
state (``/pe/fleet/state``), per-vehicle ``/<id>/odom`` and capture events, and takes
``/<id>/cmd_vel`` (geometry_msgs/Twist, velocity relative to the flow) for pursuers and
``external`` evaders.

Pacing: ``real_time_factor`` sim seconds per wall second (0 = as fast as possible). With
``lockstep`` the next step waits until every commanded vehicle has sent a command since the
last state was published (or ``lockstep_timeout`` wall seconds passed), which makes a live
run follow the offline closed loop step for step.
"""

from __future__ import annotations

import math
import time

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from pe_ros_interfaces.msg import CaptureEvent, FleetState, RunStatus

from .. import conversions as cv
from ..core.sim.fleet import Fleet
from ..core.sim.scenario import Scenario
from ..scenario_file import flow_of
from . import common


class FleetSim(Node):
    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("fleet_sim", **kwargs)
        scenario = common.declare_scenario(self)
        sim = scenario.simulation
        self.rtf = float(self.declare_parameter(
            "real_time_factor", -1.0,
            common.describe("sim s per wall s; 0 = as fast as possible; <0 = scenario value"),
        ).value)
        lock = str(self.declare_parameter(
            "lockstep", "scenario", common.describe("true | false | scenario")).value)
        self.lockstep_override = None if lock == "scenario" else lock.lower() == "true"
        self.wait_for_subscribers = int(self.declare_parameter(
            "wait_for_subscribers", 1,
            common.describe("start only when the fleet state has this many subscribers"),
        ).value)
        self.wait_for_assignment_subscribers = int(self.declare_parameter(
            "wait_for_assignment_subscribers", 0,
            common.describe("also wait for this many subscribers of /pe/assignments"),
        ).value)
        # by name: an extra listener (a test's watcher, `ros2 topic echo`) must not stand in
        # for a node that has not subscribed yet (the bridge subscribes late, on purpose)
        self.wait_for_nodes = self._names("wait_for_nodes", common.FLEET_STATE)
        self.wait_for_assignment_nodes = self._names("wait_for_assignment_nodes",
                                                     common.ASSIGNMENTS)
        self.start_delay = float(self.declare_parameter(
            "start_delay", 0.5,
            common.describe("wall seconds between 'everyone is there' and step 0"),
        ).value)
        self.frame_id = str(self.declare_parameter("frame_id", "world").value)
        del sim
        self.clock_pub = self.create_publisher(Clock, common.CLOCK, common.SENSOR)
        self.state_pub = self.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
        self.capture_pub = self.create_publisher(CaptureEvent, common.CAPTURES,
                                                 common.LATCHED_LOG)
        self.status_pub = self.create_publisher(RunStatus, common.RUN_STATUS, common.LATCHED)
        common.serve_reset(self, self._reset)
        self.odom_pubs: dict[str, object] = {}
        self.cmd_subs: list[object] = []
        self._load(scenario)
        self.timer = self.create_timer(0.005, self._tick)

    # -- scenario ----------------------------------------------------------------------
    def _load(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.fleet = Fleet(scenario, flow_of(scenario))
        sim = scenario.simulation
        self.real_time_factor = sim.real_time_factor if self.rtf < 0 else self.rtf
        self.lockstep = sim.lockstep if self.lockstep_override is None else self.lockstep_override
        for sub in self.cmd_subs:
            self.destroy_subscription(sub)  # type: ignore[arg-type]
        self.cmd_subs = []
        for vid, ext in zip(self.fleet.ids, self.fleet.external):
            if vid not in self.odom_pubs:
                self.odom_pubs[vid] = self.create_publisher(
                    Odometry, common.odom_topic(vid), common.SENSOR)
            if ext:
                self.cmd_subs.append(self.create_subscription(
                    Twist, common.cmd_vel_topic(vid),
                    lambda msg, vid=vid: self._on_cmd(vid, msg), common.RELIABLE))
        self.commanded = {vid for vid, ext in zip(self.fleet.ids, self.fleet.external) if ext}
        self.fresh: set[str] = set()
        self.started = False
        self.ready_since: float | None = None
        self.finished_published = False
        self.last_publish_wall = 0.0
        self.next_step_wall = 0.0
        self.get_logger().info(
            f"scenario '{scenario.name}': {len(scenario.pursuers)} pursuers, "
            f"{len(scenario.evaders)} evaders, dt={sim.dt}, rtf={self.real_time_factor}, "
            f"lockstep={self.lockstep}")

    # -- commands ----------------------------------------------------------------------
    def _on_cmd(self, vid: str, msg: Twist) -> None:
        u = np.array([msg.linear.x, msg.linear.y, msg.linear.z])
        try:
            applied = self.fleet.set_command(vid, u)
        except ValueError as exc:
            self.get_logger().warning(f"rejected command: {exc}")
            return
        d = self.scenario.dimension
        if np.linalg.norm(u[:d]) > np.linalg.norm(applied) + 1e-9:
            self.get_logger().debug(f"{vid}: command clamped to max speed")
        self.fresh.add(vid)
        if self.started and self.real_time_factor == 0.0:
            self._tick()

    # -- stepping ----------------------------------------------------------------------
    def _tick(self) -> None:
        now = time.monotonic()
        if not self.started:
            if self._everyone_there():
                if self.ready_since is None:
                    self.ready_since = now
                if now - self.ready_since >= self.start_delay:
                    self.started = True
                    self._publish_status(False, "running")
                    self._publish(self.fleet.captures)
            return
        if self.fleet.done:
            if not self.finished_published:
                reason = "all_captured" if self.fleet.evaders_left == 0 else "time_limit"
                self._publish_status(True, reason)
                self.finished_published = True
                self.get_logger().info(
                    f"run finished at t={self.fleet.time:.3f} s: {reason}")
            return
        if self.real_time_factor > 0 and now < self.next_step_wall:
            return
        if self.lockstep and not self.commanded <= self.fresh:
            waited = now - self.last_publish_wall
            if waited < self.scenario.simulation.lockstep_timeout:
                if not self.fresh and waited > 0.5 and self.fleet.step_index == 0:
                    self._publish([])     # nobody answered state 0 yet: send it again
                return
            missing = sorted(self.commanded - self.fresh)
            self.get_logger().warning(
                f"lockstep timeout at t={self.fleet.time:.3f}: no command from {missing}")
        captures = self.fleet.step()
        if self.real_time_factor > 0:
            self.next_step_wall = max(now, self.next_step_wall) + \
                self.scenario.simulation.dt / self.real_time_factor
        self._publish(captures)

    def _names(self, name: str, topic: str) -> tuple[str, ...]:
        value = self.declare_parameter(name, Parameter.Type.STRING_ARRAY, common.describe(
            f"start only when each of these nodes (name or /namespace/name) subscribes to "
            f"{topic}")).value
        return tuple(str(v).strip("/") for v in (value or ()) if str(v).strip("/"))

    def _subscribed(self, topic: str, nodes: tuple[str, ...]) -> bool:
        have = set()
        for info in self.get_subscriptions_info_by_topic(topic):
            ns = info.node_namespace.strip("/")
            have.add(info.node_name)
            have.add(f"{ns}/{info.node_name}" if ns else info.node_name)
        return all(n in have for n in nodes)

    def _everyone_there(self) -> bool:
        """Subscribers (so many, and the named nodes) and, in lockstep, a publisher on every
        commanded cmd_vel topic."""
        if self.count_subscribers(common.FLEET_STATE) < self.wait_for_subscribers:
            return False
        if self.count_subscribers(common.ASSIGNMENTS) < self.wait_for_assignment_subscribers:
            return False
        if not (self._subscribed(common.FLEET_STATE, self.wait_for_nodes)
                and self._subscribed(common.ASSIGNMENTS, self.wait_for_assignment_nodes)):
            return False
        return not self.lockstep or all(
            self.count_publishers(common.cmd_vel_topic(v)) > 0 for v in self.commanded)

    def _publish(self, captures) -> None:  # type: ignore[no-untyped-def]
        snap = self.fleet.snapshot()
        stamp = cv.stamp_from_seconds(snap.time)
        self.fresh = set()
        self.last_publish_wall = time.monotonic()
        self.clock_pub.publish(Clock(clock=stamp))
        for c in captures:
            self.capture_pub.publish(cv.capture_msg(c, self.frame_id))
            self.get_logger().info(
                f"capture: {c.pursuer_id} caught {c.evader_id} at t={c.time:.3f} s")
        for i, vid in enumerate(snap.ids):
            odom = Odometry()
            odom.header.stamp = stamp
            odom.header.frame_id = self.frame_id
            odom.child_frame_id = vid
            odom.pose.pose.position = cv.point(snap.positions[i])
            vel = snap.velocities[i]
            yaw = math.atan2(vel[1], vel[0]) if np.linalg.norm(vel[:2]) > 0 else 0.0
            odom.pose.pose.orientation.z = math.sin(yaw / 2)
            odom.pose.pose.orientation.w = math.cos(yaw / 2)
            odom.twist.twist.linear = cv.vector3(vel)
            self.odom_pubs[vid].publish(odom)  # type: ignore[attr-defined]
        self.state_pub.publish(cv.fleet_state_msg(snap, self.frame_id))

    def _publish_status(self, finished: bool, reason: str) -> None:
        msg = RunStatus(finished=finished, reason=reason,
                        evaders_left=self.fleet.evaders_left, steps=self.fleet.step_index)
        msg.header.stamp = cv.stamp_from_seconds(self.fleet.time)
        msg.header.frame_id = self.frame_id
        self.status_pub.publish(msg)

    def _reset(self, scenario: Scenario) -> str:
        self._publish_status(True, "reset")
        self._load(scenario)
        return f"restarted {scenario.name} at t = 0"


def main(args: list[str] | None = None) -> int:
    return common.run_node(FleetSim, args)


if __name__ == "__main__":
    raise SystemExit(main())
