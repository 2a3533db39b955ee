"""Shared plumbing of the nodes: topic names, QoS profiles, scenario parameter, graph
checks, signals and main(). Parameters: :mod:`pe_ros.nodes.parameters`."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import (
    ExternalShutdownException,
    MultiThreadedExecutor,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from .. import topics as _topics
from ..bags import BagError
from ..core.sim.scenario import Scenario
from ..scenario_file import ScenarioError, load, parse
from ..time_units import nanos_from_seconds
from .parameters import at_least, one_of, parameters_of

# The names the nodes use: relative (module pe_ros.topics), so that ``-r __ns:=/run2`` moves a
# run; resolved in the default namespace they are pe_ros.topics' constants.
ASSIGNMENTS = _topics.relative(_topics.ASSIGNMENTS)
CAPTURES = _topics.relative(_topics.CAPTURES)
CLOCK = _topics.CLOCK
ENCOUNTERS = _topics.relative(_topics.ENCOUNTERS)
FLEET_STATE = _topics.relative(_topics.FLEET_STATE)
FLOW_GRID = _topics.relative(_topics.FLOW_GRID)
FLOW_QUERY = _topics.relative(_topics.FLOW_QUERY)
REACHABILITY_PLAN = _topics.relative(_topics.REACHABILITY_PLAN)
RUN_STATUS = _topics.relative(_topics.RUN_STATUS)
ZVD_CELLS = _topics.relative(_topics.ZVD_CELLS)
TF = _topics.relative(_topics.TF)
#: fleet-wide velocity commands (pe_ros_interfaces/FleetCommand) beside the fleet state:
#: ``pe/fleet/command`` (``/pe/fleet/command`` in the default namespace)
FLEET_COMMAND = _topics.relative(_topics.FLEET_COMMAND)


def cmd_vel_topic(vehicle_id: str) -> str:
    """``<id>/cmd_vel`` (relative; :func:`pe_ros.topics.cmd_vel_topic`)."""
    return _topics.relative(_topics.cmd_vel_topic(vehicle_id))


def odom_topic(vehicle_id: str) -> str:
    """``<id>/odom`` (relative; :func:`pe_ros.topics.odom_topic`)."""
    return _topics.relative(_topics.odom_topic(vehicle_id))


def flow_topic(vehicle_id: str) -> str:
    """``<id>/flow`` (relative; :func:`pe_ros.topics.flow_topic`)."""
    return _topics.relative(_topics.flow_topic(vehicle_id))


def vehicle_publisher(node: Node, msg_type: type, topic: str, qos: QoSProfile):  # type: ignore[no-untyped-def]
    """A publisher for one of many per-vehicle topics, without rclpy's default QoS-event
    handlers (incompatible QoS / type warnings): each is a waitable that every executor spin
    rebuilds into its wait set, and 1000 vehicles' handlers were most of a spin (issue 17).
    The fleet-wide topics keep them."""
    from rclpy.event_handler import PublisherEventCallbacks

    return node.create_publisher(
        msg_type, topic, qos,
        event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


def vehicle_subscription(node: Node, msg_type: type, topic: str, callback: Callable,  # type: ignore[type-arg]
                         qos: QoSProfile):  # type: ignore[no-untyped-def]
    """A subscription to one of many per-vehicle topics, without the default QoS-event
    handlers (see :func:`vehicle_publisher`)."""
    from rclpy.event_handler import SubscriptionEventCallbacks

    return node.create_subscription(
        msg_type, topic, callback, qos,
        event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))


#: the executors :func:`run_node` can spin a node with (parameter ``executor``, see
#: :func:`declare_executor`): rclpy's C++ events executor, or rclpy's Python single- /
#: multi-threaded (2 threads) executor
EXECUTORS = ("events", "single", "multi")


def declare_executor(node: Node, default: str) -> str:
    """Declare the read-at-start parameter ``executor`` (one of :data:`EXECUTORS`, default
    ``default``) and set ``node.executor_kind``, which :func:`run_node` spins the node with.

    ``events`` is rclpy's ``rclpy.experimental.EventsExecutor``: the middleware's callbacks
    queue events in C++ and only ready entities are handled, where rclpy's Python executors
    rebuild the wait set of every subscription, timer, service and QoS-event handler at every
    spin (O(entities) per message: 65 % of fleet_sim at 1000 vehicles with their ``cmd_vel``
    subscriptions, issue 17). It runs every callback in one thread, supports no guard
    conditions (rclpy raises "Guard conditions not supported") and no subscription that takes
    a MessageInfo (SystemError "null argument to internal routine", rclpy 9.1), and its own
    threads take the GIL from a long callback: a 5 ms callback answered in 11.6 ms on it,
    6.0 ms on ``multi`` (docs/live_loop.md). ``multi`` is also for a node with a reentrant
    callback group that must run beside the others."""
    kind = parameters_of(node).declare(
        "executor", default, "events: rclpy's C++ events executor (one thread, no wait set "
        "rebuilt per spin); single / multi: rclpy's single- / two-threaded executor",
        check=one_of(*EXECUTORS))
    node.executor_kind = kind  # type: ignore[attr-defined]
    return kind


def make_executor(kind: str, threads: int = 2):  # type: ignore[no-untyped-def]
    """A new executor of ``kind`` (one of :data:`EXECUTORS`; ``multi`` with ``threads``)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == "single":
        return SingleThreadedExecutor()
    if kind == "multi":
        return MultiThreadedExecutor(num_threads=threads)
    raise ValueError(f"executor must be one of {' | '.join(EXECUTORS)}, got {kind!r}")


#: every step matters (lockstep, summaries): reliable, deep queue
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
#: state that late joiners need (flow grid, run status, captures so far)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED_LOG = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: high-rate per-vehicle streams
SENSOR = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)


def describe(text: str, *, read_only: bool = False) -> ParameterDescriptor:
    """A bare descriptor; prefer :func:`pe_ros.nodes.parameters.parameters_of`, which also
    checks values and answers live changes."""
    return ParameterDescriptor(description=text, read_only=read_only)


def declare_scenario(node: Node) -> Scenario:
    """Declare the ``scenario`` parameter (bundled name or path; read at start, ``~/reset``
    loads another) and load it."""
    name = parameters_of(node).declare(
        "scenario", "demo", "bundled scenario name or path of a scenario YAML file")
    return load(name)


def node_names(names: list[str] | None) -> tuple[str, ...]:
    """Node names as a string-array parameter gives them (``name`` or ``/namespace/name``)
    without the leading and trailing slashes; empty entries dropped."""
    return tuple(str(n).strip("/") for n in (names or ()) if str(n).strip("/"))


def listener_gate(node: Node, topic: str, *, count: str, default: int, text: str,
                  names: str) -> Callable[[], bool]:
    """Declare the parameters ``count`` (int, ``default``, described by ``text``) and
    ``names`` (string array) and return a check: :func:`subscribed` with their values."""
    params = parameters_of(node)
    n = params.declare(count, default, text, check=at_least(0))
    wanted = node_names(params.declare(
        names, Parameter.Type.STRING_ARRAY,
        f"start only when each of these nodes (name or /namespace/name) subscribes to {topic}"))
    return lambda: subscribed(node, topic, n, wanted)


def subscribed(node: Node, topic: str, count: int, names: tuple[str, ...] = ()) -> bool:
    """``topic`` has at least ``count`` subscribers, and each node of ``names`` (``name`` or
    ``namespace/name``, see :func:`node_names`) is one of them."""
    if node.count_subscribers(topic) < count:
        return False
    if not names:
        return True
    have = set()
    for info in node.get_subscriptions_info_by_topic(topic):
        ns = info.node_namespace.strip("/")
        have.add(info.node_name)
        have.add(f"{ns}/{info.node_name}" if ns else info.node_name)
    return all(n in have for n in names)


def scenario_from_request(request, current: Scenario) -> Scenario:  # type: ignore[no-untyped-def]
    """ResetScenario request -> Scenario (raises ScenarioError on bad input)."""
    if request.scenario_yaml:
        return parse(request.scenario_yaml, source="<reset request>")
    if request.scenario:
        return load(request.scenario)
    return current


def serve_reset(node: Node, load: Callable[[Scenario], str]) -> None:
    """``~/reset`` (ResetScenario): ``load(scenario)`` applies it and returns the reply;
    a bad scenario is refused with its one-line error and the node keeps its old one. A file
    that cannot be read as text is refused too (its UnicodeDecodeError escaped the service
    and stopped the node).

    Off unless the node's parameter ``allow_reset`` (read at start only, so that a
    ``ros2 param set`` from the domain cannot turn it on) is true: anyone on the ROS domain
    can call a service, and a reset from a stranger replaced the run's scenario (issue 15).
    A refused request gets success=false and a message saying how to enable it."""
    from pe_ros_interfaces.srv import ResetScenario

    rejected = Rejections(node)
    allowed = bool(parameters_of(node).declare(
        "allow_reset", False, "serve ~/reset (load another scenario and restart); off: "
        "any process on the ROS domain could replace the run's scenario"))
    disabled = (f"~/reset is disabled on {node.get_fully_qualified_name()}: start the node "
                "with the parameter allow_reset:=true (--ros-args -p allow_reset:=true) to "
                "enable it")

    def on_reset(req, res):  # type: ignore[no-untyped-def]
        if not allowed:
            res.success, res.message = False, disabled
            rejected("reset disabled", f"reset refused: {disabled}")
            return res
        try:
            res.message = load(scenario_from_request(req, node.scenario))  # type: ignore
            res.success = True
        except ScenarioError as exc:
            res.success, res.message = False, str(exc)
        except (OSError, UnicodeError) as exc:
            res.success = False
            res.message = f"{req.scenario or '<reset request>'}: cannot be read ({exc})"
        except Exception as exc:  # noqa: BLE001 - any loader failure is a refusal, not a crash
            # ZeroDivisionError, OverflowError, RecursionError of a hostile YAML escaped the
            # service: the node stopped and the caller got no reply (issue 15)
            res.success = False
            res.message = (f"{req.scenario or '<reset request>'}: refused "
                           f"({type(exc).__name__}: {short(str(exc), 300)})")
        if not res.success:
            rejected("reset", f"reset rejected: {res.message}")
        return res

    node.create_service(ResetScenario, "~/reset", on_reset)


def short(text: str, limit: int = 60) -> str:
    """``text`` cut to ``limit`` characters (``...`` marks a cut): what a log line quotes of
    an input, so that a 5000-character id does not become a 5000-character line."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


class Rejections:
    """Log lines for rejected input, limited per cause: the first rejection of a cause is
    logged at once, later ones of that cause at most once per ``period`` wall seconds, with
    the number suppressed since. A 20 kHz flood of NaN commands wrote 1814 WARN lines in 2 s;
    rclpy's ``throttle_duration_sec`` limits per call site, so a flood of one cause would
    also hide the first line of another. ``cause`` must come from a fixed set chosen by the
    node (never the input's own text); more than ``max_causes`` share one entry."""

    def __init__(self, node: Node, *, period: float = 5.0, max_causes: int = 64,
                 level: str = "warning", clock: Callable[[], float] | None = None) -> None:
        import time

        self._log, self._period, self._max = node.get_logger(), period, max_causes
        self._write = getattr(self._log, level)
        self._clock = clock or time.monotonic
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def __call__(self, cause: str, text: str) -> bool:
        """Report one rejected input of ``cause`` (``text``: the line); True if logged."""
        if cause not in self._last and len(self._last) >= self._max:
            cause = "<other>"
        now = self._clock()
        last = self._last.get(cause)
        if last is not None and now - last < self._period:
            self._held[cause] = self._held.get(cause, 0) + 1
            return False
        held = self._held.pop(cause, 0)
        self._last[cause] = now
        self._write(text + (f" ({held} more of this kind not logged)" if held else ""))
        return True


class StopRequest:
    """Set by SIGINT / SIGTERM; the spin loops poll it (see :func:`stop_on_signals`)."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __bool__(self) -> bool:
        return self.signal is not None


@contextmanager
def stop_on_signals() -> Iterator[StopRequest]:
    """SIGINT and SIGTERM set a flag instead of tearing ROS down under a running loop.

    rclpy's own handlers shut the context down from inside the signal, so a spin loop
    that checked ``rclpy.ok()`` a moment earlier then fails in C with "the given context is
    not valid" (seen in CI as a traceback at SIGTERM). Here the first signal only asks the
    loop to stop - the context stays valid until the owner shuts it down after closing its
    nodes - and a second one raises KeyboardInterrupt for a user who insists. Outside the
    main thread (signals cannot be handled there) this is a no-op flag.
    """
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum: int, _frame: object) -> None:
        if stop:
            raise KeyboardInterrupt
        stop.signal = signum

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def drain(executor, *nodes: Node, quiet: float = 0.5, budget: float = 5.0) -> int:  # type: ignore[no-untyped-def]
    """Handle what is still arriving until nothing has for ``quiet`` wall seconds (at most
    ``budget``); the timers of ``nodes`` (every node of ``executor``) are cancelled first,
    so nothing new is started. Nodes whose job is to keep what they receive (recorder,
    rerun_bridge: ``drain_on_stop = True``) do this on SIGINT / SIGTERM, so a stop loses
    no message that was delivered, or still in flight from a live publisher (``pe-ros
    launch`` stops these listeners before the publishers). Returns the callbacks run."""
    import time

    for node in nodes:
        for timer in list(node.timers):
            timer.cancel()
    end, ran = time.monotonic() + budget, 0
    while time.monotonic() < end:
        try:
            handler, _, _ = executor.wait_for_ready_callbacks(
                timeout_sec=min(quiet, max(0.0, end - time.monotonic())))
        except (TimeoutException, ShutdownException):
            break
        handler()
        ran += 1
        if handler.exception() is not None:
            raise handler.exception()
    return ran


#: wall seconds :func:`flush_publishers` waits in all. Longer than Fast DDS's default writer
#: heartbeat period (3 s): its readers acknowledge (and ask again for a sample the transport
#: dropped) only when a heartbeat comes, so a node that published its last sample on a topic
#: (a latched capture event) waits for the next heartbeat. With the former 2 s the capture
#: event a slow recorder had lost was never repaired: the bag lacked it (2 launches in 40;
#: each of the 17 of them with the warning stopped with /pe/captures unacknowledged).
FLUSH_BUDGET = 5.0


def flush_publishers(node: Node, budget: float = FLUSH_BUDGET) -> bool:
    """Wait (at most ``budget`` wall s in all) until every subscriber has acknowledged what
    ``node`` published, so that stopping it loses nothing still in flight to a listener
    that is slower than the run (the recorder, the bridge under load); a warning names the
    topics still unacknowledged then. True if all were."""
    import time

    from rclpy.duration import Duration

    start = time.monotonic()
    end, late = start + budget, []
    for pub in list(node.publishers):
        left = max(0.0, end - time.monotonic())
        if not pub.wait_for_all_acked(Duration(nanoseconds=nanos_from_seconds(left))):
            late.append(f"{pub.topic_name} ({pub.get_subscription_count()} subscribers)")
    if late:
        node.get_logger().warning(f"stopping after {time.monotonic() - start:.1f} s with "
                                  f"unacknowledged messages on {', '.join(late)}")
    return not late


class RosStartError(ValueError):
    """ROS could not start here (rcl or DDS refused): one line for the user, no traceback.
    A ValueError, so that ``pe-ros`` and :func:`run_node` print it as bad input (exit 2)."""


def ros_start_error(exc: Exception) -> RosStartError:
    """The one-line :class:`RosStartError` for rcl's ``exc``. The common case is SROS2: with
    ``ROS_SECURITY_ENABLE=true`` the pip wheels' Fast DDS, built without its security
    libraries, refuses every node, and a missing keystore or enclave is refused at init (both
    ended in an RCLError traceback; docs/threat_model.md)."""
    text = str(exc).strip()
    first = text.splitlines()[0] if text else type(exc).__name__
    if "security libraries" in text:
        return RosStartError(
            "ROS security is enabled (ROS_SECURITY_ENABLE=true) but this Fast DDS has no "
            "security libraries (the pip wheels cannot run SROS2; see docs/threat_model.md): "
            "unset ROS_SECURITY_ENABLE or run on a ROS 2 distribution")
    if "SECURITY ERROR" in text:
        where = first.split(", at ")[0]
        return RosStartError(f"ROS security (ROS_SECURITY_*): {short(where, 300)}")
    return RosStartError(f"cannot start ROS: {short(first, 300)}")


@contextmanager
def quiet_failed_node() -> Iterator[None]:
    """Silence rclpy's RuntimeWarning "Failed to fini rosout publisher", which a node whose
    creation rcl refused prints before the RCLError: the error is reported as one line."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Failed to fini rosout publisher",
                                category=RuntimeWarning)
        yield


def init_ros(args: list[str] | None) -> None:
    """``rclpy.init`` without rclpy's signal handlers (use :func:`stop_on_signals`); raises
    :class:`RosStartError` if rcl refuses (e.g. a missing SROS2 keystore)."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except _rclpy.RCLError as exc:
        raise ros_start_error(exc) from None


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Uniform main(): init, spin until Ctrl-C/SIGTERM or the node asks to stop, clean up.
    On a signal the node's ``on_stop()`` (if any) runs first, then ``drain_on_stop`` nodes
    drain; what every node published is flushed to its subscribers before it closes."""
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    with stop_on_signals() as stop:
        try:
            init_ros(args if args is not None else sys.argv)
        except RosStartError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        node = executor = None
        try:
            try:
                try:
                    with quiet_failed_node():
                        node = factory()
                except _rclpy.RCLError as exc:     # e.g. SROS2 without security libraries
                    raise ros_start_error(exc) from None
            except (ScenarioError, BagError, ValueError) as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 2
            # two threads by default: a node's own callbacks stay mutually exclusive (default
            # group); a reentrant group (an action server) can run beside them. A node that
            # needs no concurrency says executor_threads = 1 or chooses its executor_kind
            # (declare_executor): rclpy's multi-threaded executor rebuilds its wait set per
            # callback, twice the cost of a delivery (issue 17)
            threads = int(getattr(node, "executor_threads", 2))
            kind = getattr(node, "executor_kind", None) or (
                "single" if threads == 1 else "multi")
            if kind == "events" and getattr(node, "drain_on_stop", False):
                kind = "single"      # drain() needs wait_for_ready_callbacks, which it lacks
            executor = make_executor(kind, threads)
            executor.add_node(node)
            failed = Rejections(node, level="error")
            while not stop and rclpy.ok() and not getattr(node, "finished", False):
                try:
                    executor.spin_once(timeout_sec=0.1)
                except (ExternalShutdownException, ShutdownException):
                    raise
                except Exception as exc:  # noqa: BLE001 - the last line of defence
                    # a callback's exception ended the process and, under `pe-ros launch`,
                    # the run (issue 15); the callbacks check their input, this catches
                    # what a check missed, with its traceback once per kind
                    import traceback

                    failed(f"callback {type(exc).__name__}", "a callback failed, the node "
                           f"keeps running:\n{traceback.format_exc()}")
            on_stop = getattr(node, "on_stop", None)
            if stop and on_stop is not None:
                on_stop()                 # its last messages, flushed below like the rest
            if stop and getattr(node, "drain_on_stop", False):
                drain(executor, node)
            if rclpy.ok():
                flush_publishers(node)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            if node is not None:
                close = getattr(node, "close", None)
                if close is not None:
                    close()
                node.destroy_node()
            if executor is not None:
                # before the context goes: an executor that a KeyboardInterrupt left in a
                # reference cycle is otherwise collected later and fails in __del__
                executor.shutdown()
            rclpy.try_shutdown()
    return 0
