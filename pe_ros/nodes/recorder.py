"""recorder: writes pe_ros topics into a rosbag2 bag (MCAP + metadata.yaml).

Discovers topics every ``discovery_period`` seconds and subscribes to each one (raw CDR, no
deserialisation) with a QoS compatible with its publishers, whose offers are stored in the
bag. ``topics`` restricts the set (default: every topic except /rosout and
/parameter_events). Every ``flush_period`` wall seconds the pending MCAP chunk is written
out, which bounds what a SIGKILL can lose; SIGINT/SIGTERM close the bag properly.
"""

from __future__ import annotations

import time

from rclpy.node import Node

from ..bags import BagError
from ..bags.bag_writer import BagWriter
from ..bags.typestore import known
from ..topics import strip_namespace
from . import common
from .bag_qos import for_recording, to_rosbags
from .parameters import greater_than, parameters_of
from .wall_timers import wall_timer

IGNORED = ("/rosout", "/parameter_events")


class Recorder(Node):
    """Node ``recorder``: writes the discovered topics (all but /rosout and /parameter_events, or
    ``topics``) as raw CDR with their publishers' QoS offers into the new MCAP bag ``output``,
    flushed every ``flush_period`` wall s. Raises BagError if ``output`` exists."""

    #: on SIGINT / SIGTERM, handle what has already arrived before closing (common.drain)
    drain_on_stop = True

    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("recorder", **kwargs)
        p = parameters_of(self).declare
        self.output = p("output", "pe_ros_bag", "bag folder to create")
        # relative names resolve in the recorder's namespace, as the nodes resolve theirs
        self.topics = [self.resolve_topic_name(t) for t in p(
            "topics", [""], "topics to record (relative: in the recorder's namespace); empty = "
            "all of its namespace") if t]
        discovery = p("discovery_period", 0.25, "wall seconds between topic discoveries",
                      check=greater_than(0))
        flush = p("flush_period", 1.0, "wall seconds between chunk flushes",
                  check=greater_than(0))
        self.writer = BagWriter(self.output)
        self.subs: dict[str, object] = {}
        self.skipped: set[str] = set()
        self.discover()
        wall_timer(self, discovery, self.discover)
        wall_timer(self, flush, self.writer.flush)
        self.get_logger().info(f"recording to {self.output}")

    def wanted(self, topic: str) -> bool:
        """``topics`` if given, else every topic but the ROS ones (:data:`IGNORED`) of the
        recorder's namespace: a recorder under /run2 keeps /run2/... only, so two runs in one
        domain record apart (in the default namespace it keeps everything)."""
        if self.topics:
            return topic in self.topics
        return topic not in IGNORED and \
            strip_namespace(topic, self.get_namespace()) not in (None, *IGNORED)

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or topic in self.skipped or not self.wanted(topic):
                continue
            msgtype = types[0]
            if not known(msgtype):
                self.skipped.add(topic)
                self.get_logger().warning(f"not recording {topic}: unknown type {msgtype}")
                continue
            offers = [e.qos_profile for e in self.get_publishers_info_by_topic(topic)]
            if not offers:
                continue                  # only subscribers so far: wait for a publisher
            try:
                self.writer.add_topic(topic, msgtype, [to_rosbags(q) for q in offers])
            except BagError as exc:
                self.skipped.add(topic)
                self.get_logger().warning(str(exc))
                continue
            cls = _message_class(msgtype)
            self.subs[topic] = self.create_subscription(
                cls, topic, lambda data, topic=topic: self._on_message(topic, data),
                for_recording(offers), raw=True)

    def _on_message(self, topic: str, data: bytes) -> None:
        if not self.writer.closed:
            self.writer.write(topic, time.time_ns(), data)

    def close(self) -> None:
        self.writer.close()
        self.get_logger().info(f"bag closed: {self.output} ({self.writer.count} messages)")


def _message_class(msgtype: str):  # type: ignore[no-untyped-def]
    import importlib

    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run pe_ros recorder`` / ``pe-ros run recorder``."""
    return common.run_node(Recorder, args)


if __name__ == "__main__":
    raise SystemExit(main())
