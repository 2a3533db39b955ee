"""fleet_sim: the simulated fleet and the owner of simulation time.

Steps :class:`pe_ros.core.sim.fleet.Fleet`, publishes ``/clock``, the fleet state, per-vehicle
``/<id>/odom`` (to the vehicles whose odometry somebody subscribes to), captures and the run
status, and takes the fleet-wide ``/pe/fleet/command`` (FleetCommand: ids and one array of
velocities relative to the flow, the planner's) and, with ``vehicle_commands`` (default
true), ``/<id>/cmd_vel`` (geometry_msgs/Twist) for pursuers and ``external`` evaders
(subscribed to once the topic has a publisher: nobody pays for 1000 idle ones). The
fleet state goes out as CDR bytes written by :class:`.fleet_arrays.FleetStateLayout` (the
same FleetState message, without 4000 message objects per step at 1000 vehicles). When to
step (start-up, ``real_time_factor``, ``lockstep``: a live run that follows the offline closed
loop step for step) is decided by :class:`pe_ros.core.sim.pacing.Pacer`.

Commands are taken only from the node the run assigned to each vehicle (the planner, the
GT-DDP controller; ``pursuer_commanders`` / ``evader_commanders`` name others), and a run
whose commanders fall silent for ``stall_timeout`` wall seconds ends ``stalled``
(:mod:`.command_guard`). ``~/reset`` is refused unless ``allow_reset`` is true.
"""

from __future__ import annotations

import threading
import time

import numpy as np
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from pe_ros_interfaces.msg import CaptureEvent, FleetCommand, FleetState, RunStatus
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from .. import conversions as cv
from ..core.sim.fleet import Fleet
from ..core.sim.pacing import FINISH, RESEND, START, STEP, Pacer, PacingSettings
from ..core.sim.scenario import Scenario
from ..time_units import nanos_from_seconds
from . import common
from .command_guard import CommandGuard, StallWatch, assigned_commanders, stall_reason
from .fleet_arrays import FleetStateLayout, TransformsLayout, command_arrays
from .parameters import at_least, parameters_of


class FleetSim(Node):
    """Node ``fleet_sim``: steps the fleet of the scenario and owns simulation time.

    Publishes ``/clock``, ``/pe/fleet/state`` (FleetState), ``/<id>/odom``, ``/tf``
    (``publish_tf``), ``/pe/captures`` and ``/pe/run/status`` (latched); subscribes to
    ``/pe/fleet/command`` (FleetCommand) and, with ``vehicle_commands``, ``/<id>/cmd_vel``
    (Twist, relative to the flow [m/s]) of pursuers and ``external`` evaders, from their
    assigned commanders only; serves ``~/reset`` (with ``allow_reset``). Step 0 waits for the
    listeners named in ``wait_for_nodes`` / ``wait_for_assignment_nodes``.
    """

    #: no callback needs another beside it (:func:`.common.run_node`). Not rclpy's events
    #: executor: its subscriptions cannot take a MessageInfo (rclpy 9.1: SystemError "null
    #: argument to internal routine"), and the command guard needs the sender's GID
    executor_threads = 1
    #: wall seconds between looking up which odometry topics have subscribers
    ODOM_LISTENERS_PERIOD = 0.5

    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("fleet_sim", **kwargs)
        # a step runs in an executor thread while a signal's on_stop runs in the main one:
        # the "interrupted" status must count the step being published (seen: state 20 in
        # the recording, "interrupted" with 19 steps)
        self._step_lock = threading.RLock()
        self._stopped = False
        self.rejected = common.Rejections(self)
        scenario = common.declare_scenario(self)
        p = parameters_of(self).declare
        self.rtf = p("real_time_factor", -1.0,
                     "sim s per wall s; 0 = as fast as possible; <0 = scenario value")
        lock = p("lockstep", "scenario", "true | false | scenario", check=lambda v: None
                 if v.lower() in ("true", "false", "scenario")
                 else f"must be true | false | scenario, got {v!r}")
        self.lockstep_override = None if lock == "scenario" else lock.lower() == "true"
        # by name: an extra listener (a test's watcher, `ros2 topic echo`) must not stand in
        # for a node that has not subscribed yet (the bridge subscribes late, on purpose)
        self.listeners_there = (
            common.listener_gate(self, common.FLEET_STATE, count="wait_for_subscribers",
                                 default=1, names="wait_for_nodes", text=(
                                     "start only when the fleet state has this many subscribers")),
            common.listener_gate(self, common.ASSIGNMENTS,
                                 count="wait_for_assignment_subscribers", default=0,
                                 names="wait_for_assignment_nodes",
                                 text="also wait for this many subscribers of /pe/assignments"))
        self.start_delay = p("start_delay", 0.5,
                             "wall seconds between 'everyone is there' and step 0",
                             check=at_least(0.0))
        self.frame_id = p("frame_id", "world", "frame of the published positions")
        self.base_frame = p("base_frame", cv.BASE_FRAME, "each vehicle's body frame, the "
                            "child_frame_id of its odometry ({id}: the vehicle id)")
        self.publish_tf = bool(p("publish_tf", True, "frame_id -> base_frame of every vehicle "
                                 "on /tf (tf2_msgs/TFMessage, one per step) while /tf has a "
                                 "subscriber"))
        self.commander_overrides = tuple(
            tuple(common.node_names(p(name, Parameter.Type.STRING_ARRAY, text)))
            for name, text in (
                ("pursuer_commanders", "nodes (name or namespace/name, '*' = anyone) whose "
                 "cmd_vel commands every pursuer; empty = the scenario's (planner and/or "
                 "gtddp_controller)"),
                ("evader_commanders", "nodes whose cmd_vel commands every external evader; "
                 "empty = gtddp_controller for controller.optimal_evaders, nobody else")))
        self.stall_timeout = p(
            "stall_timeout", 120.0, "wall seconds a commanded vehicle may leave the published "
            "states unanswered before the run ends 'stalled'; 0 = never", check=at_least(0.0))
        self.vehicle_commands = bool(p(
            "vehicle_commands", True, "also take /<id>/cmd_vel (Twist) per vehicle (subscribed "
            "once the topic has a publisher, looked up every 0.5 wall s); the fleet-wide "
            "/pe/fleet/command (FleetCommand) is always taken"))
        self.clock_pub = self.create_publisher(Clock, common.CLOCK, common.SENSOR)
        self.state_pub = self.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
        self.capture_pub = self.create_publisher(CaptureEvent, common.CAPTURES,
                                                 common.LATCHED_LOG)
        self.status_pub = self.create_publisher(RunStatus, common.RUN_STATUS, common.LATCHED)
        self.tf_pub = None
        if self.publish_tf:
            from tf2_msgs.msg import TFMessage

            self.tf_pub = self.create_publisher(TFMessage, common.TF, common.SENSOR)
        self._tf_listened = False
        common.serve_reset(self, self._reset)
        self.odom_pubs: dict[str, object] = {}
        # <id>/cmd_vel subscriptions, created when a publisher appears (see _find_commanders)
        self.cmd_subs: dict[str, object] = {}
        self._cmd_topics: dict[str, str] = {}
        self._cmd_lookup = -np.inf
        self.create_subscription(FleetCommand, common.FLEET_COMMAND, self._on_fleet_cmd,
                                 common.RELIABLE)
        self._odom_listened: list[tuple[int, str]] = []
        self._odom_lookup = -np.inf
        self.timer = None
        self._load(scenario)

    def _load(self, scenario: Scenario) -> None:
        fleet = Fleet(scenario)           # first: a scenario it refuses changes nothing
        self.scenario, self.fleet = scenario, fleet
        sim = scenario.simulation
        pursuers, evaders = self.commander_overrides
        commanders = assigned_commanders(scenario, pursuers=pursuers, evaders=evaders)
        self.guard = CommandGuard(self, commanders)
        for sub in self.cmd_subs.values():
            self.destroy_subscription(sub)  # type: ignore[arg-type]
        self.cmd_subs = {}
        for vid in self.fleet.ids:
            if vid not in self.odom_pubs:
                self.odom_pubs[vid] = common.vehicle_publisher(
                    self, Odometry, common.odom_topic(vid), common.SENSOR)
        # resolved <id>/cmd_vel -> id of the vehicles that take per-vehicle commands
        self._cmd_topics = {
            self.resolve_topic_name(common.cmd_vel_topic(vid)): vid
            for vid, ext in zip(self.fleet.ids, self.fleet.external)
            if ext and self.vehicle_commands}
        self._cmd_lookup = -np.inf
        # a vehicle nobody may command moves with u = 0 (as offline): lockstep does not wait
        commanded = [v for v, names in commanders.items() if names]
        for vid in sorted(set(commanders) - set(commanded)):
            self.get_logger().warning(
                f"{vid} is external but no node is assigned to command it: it moves with "
                "u = 0 (set evader_commanders to the node that steers it)")
        self.layout = FleetStateLayout(fleet.ids, fleet.roles, self.frame_id,
                                       scenario.dimension)
        self.tf_layout = TransformsLayout(
            self.frame_id, [self.base_frame.replace("{id}", vid) for vid in fleet.ids])
        self._odom_lookup = -np.inf
        pacing = PacingSettings.of(sim, real_time_factor=self.rtf,
                                   lockstep=self.lockstep_override, start_delay=self.start_delay)
        self.pacer = Pacer(pacing, commanded)
        # lockstep with commanders steps on their commands: the timer only starts, re-sends
        # and times out (100 ms is well inside the pacer's starved_after, 0.25 s), and every
        # tick walks the executor's wait set (and rclpy inspects the callback's signature);
        # else it paces the steps (lockstep in real time: every 20 ms)
        period = 0.005
        if pacing.lockstep and commanded:
            period = 0.1 if pacing.real_time_factor == 0 else 0.02
        if self.timer is None or self.timer.timer_period_ns != nanos_from_seconds(period):
            if self.timer is not None:
                self.destroy_timer(self.timer)
            self.timer = self.create_timer(period, self._tick)
        self.stall = StallWatch(self.stall_timeout, commanded)
        self.ended = False
        self.get_logger().info(
            f"scenario '{scenario.name}': {len(scenario.pursuers)} pursuers, "
            f"{len(scenario.evaders)} evaders, dt={sim.dt}, rtf={pacing.real_time_factor}, "
            f"lockstep={pacing.lockstep}"
            + (f", stochastic flow: Euler-Maruyama, seed {sim.seed}"
               if self.fleet.stochastic else ""))

    def _on_cmd(self, vid: str, msg: Twist, info) -> None:  # type: ignore[no-untyped-def]
        topic = common.cmd_vel_topic(vid)
        refused = self.guard.check(vid, topic, info)
        if refused is not None:     # another node's command: ignored, reported per cause
            self.rejected("cmd_vel not from the assigned commander", refused)
            return
        u = cv.xyz(msg.linear)
        try:
            applied = self.fleet.set_command(vid, u)
        except ValueError as exc:     # one line per vehicle, then throttled (a NaN flood)
            self.rejected(f"cmd_vel of {vid}", f"rejected command: {exc}")
            return
        if np.linalg.norm(u[:self.scenario.dimension]) > np.linalg.norm(applied) + 1e-9:
            self.get_logger().debug(f"{vid}: command clamped to max speed")
        self.stall.command(vid)
        if self.pacer.command(vid):
            self._tick()

    def _on_fleet_cmd(self, msg: FleetCommand, info) -> None:  # type: ignore[no-untyped-def]
        """A fleet-wide command: the rows of the vehicles its sender commands are taken (as
        many ``cmd_vel``), the others refused and counted like a stranger's ``cmd_vel``."""
        try:
            ids, u = command_arrays(msg, self.scenario.dimension)
            rows = self.fleet.index_of(ids)
        except cv.MalformedMessage as exc:
            self.rejected(f"fleet command {exc.cause}", f"fleet command rejected: {exc}")
            return
        except KeyError as exc:
            self.rejected("fleet command id", "fleet command rejected: unknown vehicle "
                          f"{common.short(str(exc.args[0]) if exc.args else '?')}")
            return
        if self.pacer.settings.lockstep and int(msg.step) != self.fleet.step_index:
            # an answer to an older state (state 0's answer sent again, or one delayed past a
            # lockstep timeout): counting it would step the fleet with stale commands and every
            # later answer one step late
            self.get_logger().debug(f"fleet command for step {msg.step} ignored at step "
                                    f"{self.fleet.step_index}")
            return
        sender = self.guard.sender(common.FLEET_COMMAND, info)
        may = np.array(self.guard.may_command(sender, ids), dtype=bool)
        for k in np.flatnonzero(~may):
            why = self.guard.refuse(ids[k], sender)
            self.rejected("cmd_vel not from the assigned commander", why)
        rows_ok, u_ok = rows[may], u[may]
        took = self.fleet.set_commands(rows_ok, u_ok)
        if not took.all():
            k = int(np.flatnonzero(~took)[0])
            vid = self.fleet.ids[rows_ok[k]]
            self.rejected(f"cmd_vel of {vid}", f"rejected command: command for {vid} is not "
                          f"finite: {u_ok[k].tolist()}")
        taken = [self.fleet.ids[r] for r in rows_ok[took]]
        for vid in taken:
            self.stall.command(vid)
        if taken and self.pacer.commands(taken):
            self._tick()

    def _find_commanders(self, now: float, period: float | None = None) -> None:
        """Subscribe to the ``<id>/cmd_vel`` topics that have a publisher, looked up at most
        every ``period`` (default ``ODOM_LISTENERS_PERIOD``) wall seconds: a subscription is
        an entry of the executor's wait set, rebuilt in Python at every spin, and 1000 of them
        nobody published to were 65 % of fleet_sim at 1000 vehicles (issue 17); the planner
        commands by FleetCommand. A teleoperation or controller node that starts publishing
        is subscribed to from the next lookup on (and before step 0: :meth:`_everyone_there`
        waits until each such subscription has matched its publisher); a subscription stays
        once made."""
        if not self._cmd_topics or len(self.cmd_subs) == len(self._cmd_topics) or \
                now - self._cmd_lookup < (self.ODOM_LISTENERS_PERIOD if period is None
                                          else period):
            return
        self._cmd_lookup = now
        for topic, _types in self.get_topic_names_and_types():
            vid = self._cmd_topics.get(topic)
            if vid is not None and vid not in self.cmd_subs and self.count_publishers(topic):
                self.cmd_subs[vid] = common.vehicle_subscription(
                    self, Twist, common.cmd_vel_topic(vid),
                    lambda msg, info, vid=vid: self._on_cmd(vid, msg, info), common.RELIABLE)

    def _tick(self) -> None:
        self._find_commanders(time.monotonic())
        with self._step_lock:
            if not self._stopped and not self.ended:   # a tick handed over before the signal
                self._tick_locked()

    def _tick_locked(self) -> None:
        silent = self.stall.silent(time.monotonic()) if self.pacer.started else ()
        if silent and not self.fleet.done:
            self._end(stall_reason(silent, self.guard, self.stall_timeout))
            return
        tick = self.pacer.tick(time.monotonic(), ready=self._everyone_there,
                               done=self.fleet.done, first_step=self.fleet.step_index == 0)
        if tick.action == START:
            self._publish_status(False, "running")
            self._publish(self.fleet.captures)
        elif tick.action == RESEND:
            self._publish([])             # nobody answered state 0 yet: send it again
        elif tick.action == STEP:
            if tick.missing:
                self.get_logger().warning(f"lockstep timeout at t={self.fleet.time:.3f}: "
                                          f"no command from {list(tick.missing)}")
            self._publish(self.fleet.step())
        elif tick.action == FINISH:
            self._end("all_captured" if self.fleet.evaders_left == 0 else "time_limit")

    def _end(self, reason: str) -> None:
        """The terminal status ``reason``; nothing is stepped after it (until a reset)."""
        self.ended = True
        self._publish_status(True, reason)
        log = self.get_logger()
        (log.error if reason.startswith("stalled") else log.info)(
            f"run finished at t={self.fleet.time:.3f} s: {reason}")
        if self.guard.ignored:
            log.warning(self.guard.report())

    def _everyone_there(self) -> bool:
        """Subscribers (so many, and the named nodes) and, in lockstep, a publisher of an
        assigned commander on every commanded cmd_vel topic (a stranger's does not count)."""
        if not all(there() for there in self.listeners_there):
            return False
        # a commander already publishing on <id>/cmd_vel: subscribed to, and matched, first
        self._find_commanders(time.monotonic(), period=0.05)
        if not all(sub.get_publisher_count() > 0  # type: ignore[attr-defined]
                   or not self.guard.present(vid, common.cmd_vel_topic(vid))
                   for vid, sub in self.cmd_subs.items()):
            return False
        if not self.pacer.settings.lockstep:
            return True
        fleet_pubs = self.guard.publishers(common.FLEET_COMMAND)
        return all(self.guard.present_among(v, fleet_pubs) or (
            v in self.cmd_subs and self.guard.present(v, common.cmd_vel_topic(v)))
            for v in self.pacer.commanded)

    def _publish(self, captures) -> None:  # type: ignore[no-untyped-def]
        snap = self.fleet.snapshot()
        now = time.monotonic()
        self.pacer.published(now)
        self.stall.published(now)
        self.clock_pub.publish(cv.clock_msg(cv.stamp_from_seconds(snap.time)))
        for c in captures:
            self.capture_pub.publish(cv.capture_msg(c, self.frame_id))
            self.get_logger().info(
                f"capture: {c.pursuer_id} caught {c.evader_id} at t={c.time:.3f} s")
        for i, vid in self._odom_listeners(now):
            odom = cv.odometry_msg(snap, i, self.frame_id, self.base_frame)
            self.odom_pubs[vid].publish(odom)  # type: ignore[attr-defined]
        if self._tf_listened:          # (looked up with the odometry listeners)
            self.tf_pub.publish(self.tf_layout.encode(snap))  # type: ignore[union-attr]
        self.state_pub.publish(self.layout.encode(snap))

    def _odom_listeners(self, now: float) -> list[tuple[int, str]]:
        """(row, id) of the vehicles whose ``/<id>/odom`` has a subscriber, looked up at most
        every ``ODOM_LISTENERS_PERIOD`` wall seconds: odometry nobody reads is not built (it
        was 450 ms per step at 1000 vehicles); RViz, a recorder or a test that subscribes
        gets it from the next lookup on."""
        if now - self._odom_lookup >= self.ODOM_LISTENERS_PERIOD:
            self._odom_lookup = now
            self._tf_listened = self.tf_pub is not None and \
                self.tf_pub.get_subscription_count() > 0
            self._odom_listened = [
                (i, vid) for i, vid in enumerate(self.fleet.ids)
                if self.odom_pubs[vid].get_subscription_count() > 0]  # type: ignore[attr-defined]
        return self._odom_listened

    def _publish_status(self, finished: bool, reason: str) -> None:
        self.status_pub.publish(cv.run_status_msg(
            self.fleet.time, finished, reason, self.fleet.evaders_left, self.fleet.step_index,
            self.frame_id))

    def on_stop(self) -> None:
        """SIGINT / SIGTERM (``common.run_node``) in the middle of a run: the latched status
        says "interrupted" with the steps taken, instead of "running" for ever, so a late
        listener or a monitor knows the run ended and how many states it had."""
        with self._step_lock:
            self._stopped = True
            if self.pacer.started and not self.pacer.finished and not self.ended:
                self._publish_status(True, "interrupted")
                if self.guard.ignored:
                    self.get_logger().warning(self.guard.report())

    def _reset(self, scenario: Scenario) -> str:
        self._publish_status(True, "reset")
        self._load(scenario)
        return f"restarted {scenario.name} at t = 0"


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run pe_ros fleet_sim`` / ``pe-ros run fleet_sim``."""
    return common.run_node(FleetSim, args)


if __name__ == "__main__":
    raise SystemExit(main())
