"""replayer: publishes a recorded bag back into ROS with its original timing.

Options as ``ros2 bag play``: ``rate``, ``loop``, ``topics``, ``start_offset`` [s],
``start_paused``; the services of ``ros2 bag play``'s player under its names, with std_srvs
types (rosbag2_interfaces has no wheel): ``~/pause``, ``~/resume``, ``~/toggle_paused``,
``~/is_paused`` (``success`` = paused) and ``~/play_next`` (the next message, while paused),
all ``std_srvs/Trigger``; also ``~/set_paused`` (``std_srvs/SetBool``) and ``~/step`` (=
``~/play_next``). Topics keep their recorded QoS
(a latched flow grid reaches late subscribers). When the bag has no ``/clock`` the
replayer publishes one from the bag's log time, so nodes with ``use_sim_time`` follow.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Iterator

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from .. import conversions as cv
from ..bags import BagError
from ..bags.bag_reader import BagReader
from . import common
from .bag_qos import for_replay
from .parameters import at_least, greater_than, parameters_of


def _message_class(msgtype: str):  # type: ignore[no-untyped-def]
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class Replayer(Node):
    """Node ``replayer``: publishes the bag ``bag`` back with its recorded timing and QoS.

    ``rate``, ``loop``, ``topics``, ``start_offset`` [s], ``start_paused``; publishes ``/clock``
    from the log time when the bag has none; serves rosbag2's player services (module
    docstring).
    Raises BagError for a bag it cannot open or a topic it cannot replay.
    """

    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("replayer", **kwargs)
        p = parameters_of(self).declare
        self.bag_path = p("bag", "", "bag folder to replay")
        self.rate = p("rate", 1.0, "playback speed factor", check=greater_than(0))
        self.loop = p("loop", False, "start again at the end")
        topics = [t for t in p("topics", [""], "topics to replay; empty = all") if t]
        self.start_offset = p("start_offset", 0.0, "seconds of the bag to skip",
                              check=at_least(0))
        self.paused = p("start_paused", False, "start paused (~/resume, ~/play_next)")
        self.start_delay = p("start_delay", 0.3, "wall seconds to let discovery match the "
                             "replayed topics' subscribers")
        self.reader = BagReader(self.bag_path)
        self.topics = self.reader.select(topics or None, replay=True)
        info = self.reader.topics()
        left_out = sorted(t for t, i in info.items() if not i.same_definition
                          and t not in self.topics)
        if left_out:
            self.get_logger().warning(
                f"not replaying {', '.join(left_out)}: recorded with another message "
                "definition than this build's (pe-ros replay --to-rrd still converts them)")
        self.pubs = {t: self.create_publisher(_message_class(info[t].msgtype), t,
                                              for_replay(info[t].qos)) for t in self.topics}
        self.own_clock = common.CLOCK not in info
        self.clock_pub = self.create_publisher(Clock, common.CLOCK, common.SENSOR) \
            if self.own_clock else None
        # rosbag2's player service names (rosbag2_interfaces has no wheel: std_srvs types);
        # ~/set_paused (SetBool) and ~/step are this node's own, kept
        self.create_service(Trigger, "~/pause", lambda q, r: self._set_paused(True, r))
        self.create_service(Trigger, "~/resume", lambda q, r: self._set_paused(False, r))
        self.create_service(Trigger, "~/toggle_paused",
                            lambda q, r: self._set_paused(not self.paused, r))
        self.create_service(Trigger, "~/is_paused", self._on_is_paused)
        self.create_service(Trigger, "~/play_next", self._on_step)
        self.create_service(SetBool, "~/set_paused", self._on_pause)
        self.create_service(Trigger, "~/step", self._on_step)
        self.published = 0
        self.finished = False
        self.started_at = time.monotonic()
        self.ready = False
        self._restart()
        self.create_timer(0.002, self._tick)
        self.get_logger().info(f"replaying {len(self.topics)} topics of {self.bag_path} "
                               f"at {self.rate}x" + (" (paused)" if self.paused else ""))

    def _restart(self) -> None:
        self.t0 = self.reader.start_nanos + cv.nanos_from_seconds(self.start_offset)
        self.messages: Iterator[tuple[str, str, int, bytes]] = self.reader.raw(
            self.topics, start_nanos=self.t0)
        self.pending = self._next()
        self.wall0 = time.monotonic()
        self.bag_elapsed = 0.0          # bag seconds played so far (pause-aware)

    def _publish_pending(self) -> None:
        assert self.pending is not None
        topic, _, stamp, data = self.pending
        self.pubs[topic].publish(data)
        if self.clock_pub is not None:
            self.clock_pub.publish(cv.clock_msg(cv.stamp_from_nanos(stamp)))
        self.published += 1
        self.pending = self._next()

    def _next(self):  # type: ignore[no-untyped-def]
        """The next message, or None at the end - also where a truncated bag stops."""
        try:
            return next(self.messages, None)
        except BagError as exc:
            self.get_logger().error(f"{exc}; replay stops here")
            self.loop = False
            return None

    def _matched(self) -> bool:
        """Every subscriber the graph knows of is matched to our publisher."""
        return all(pub.get_subscription_count() >= self.count_subscribers(topic)
                   for topic, pub in self.pubs.items())

    def _tick(self) -> None:
        if self.finished:
            return
        now = time.monotonic()
        if not self.ready:
            waited = now - self.started_at
            if waited < self.start_delay or (not self._matched() and waited < 5.0):
                return
            self.ready = True
            self.wall0 = now
        if self.paused:
            self.wall0 = now - self.bag_elapsed / self.rate
            return
        self.bag_elapsed = (now - self.wall0) * self.rate
        while self.pending is not None and \
                cv.seconds_from_nanos(self.pending[2] - self.t0) <= self.bag_elapsed:
            self._publish_pending()
        if self.pending is None:
            if self.loop:
                self._restart()
            else:
                self.finished = True
                self.get_logger().info(f"replay done: {self.published} messages")

    def close(self) -> None:
        self.reader.close()

    def _on_pause(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        return self._set_paused(bool(req.data), res)

    def _set_paused(self, paused: bool, res):  # type: ignore[no-untyped-def]
        """Pause or resume; ``res`` (a Trigger or SetBool response) says which."""
        self.paused = paused
        res.success, res.message = True, "paused" if self.paused else "playing"
        return res

    def _on_is_paused(self, req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        res.success, res.message = self.paused, "paused" if self.paused else "playing"
        return res

    def _on_step(self, req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        if not self.paused:
            res.success, res.message = False, "step needs the replay paused"
        elif self.pending is None:
            res.success, res.message = False, "end of bag"
        else:
            topic = self.pending[0]
            self.bag_elapsed = cv.seconds_from_nanos(self.pending[2] - self.t0)
            self._publish_pending()
            res.success, res.message = True, f"published {topic}"
        return res


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run pe_ros replayer`` / ``pe-ros run replayer``."""
    return common.run_node(Replayer, args)


if __name__ == "__main__":
    raise SystemExit(main())
