"""The bag QoS mapping (pe_ros/nodes/bag_qos.py) against rmw's own compatibility rules
(``rclpy.qos.qos_check_compatible``, an independent oracle), for single and mixed publishers
on one topic; then once through a real recorder and replayer."""

import itertools

import pytest
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSCompatibility,
    QoSProfile,
    ReliabilityPolicy,
    qos_check_compatible,
)

from pe_ros.nodes.bag_qos import for_recording, for_replay, to_rosbags

R, BE = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
V, TL = DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL
#: publishers: reliable / best-effort x volatile / transient-local x a shallow / deep history
OFFERS = [QoSProfile(depth=d, reliability=r, durability=u, history=HistoryPolicy.KEEP_LAST)
          for r, u, d in itertools.product((R, BE), (V, TL), (1, 10))]
#: every kind of subscriber
READERS = [QoSProfile(depth=10, reliability=r, durability=u)
           for r, u in itertools.product((R, BE), (V, TL))]
#: one publisher, or two different ones on the same topic (in both orders)
TOPICS = [[o] for o in OFFERS] + [list(p) for p in itertools.permutations(OFFERS, 2)]


def _matches(publisher: QoSProfile, reader: QoSProfile) -> bool:
    return qos_check_compatible(publisher, reader)[0] != QoSCompatibility.ERROR


def _name(offers: list[QoSProfile]) -> str:
    return "+".join(f"{o.reliability.name}/{o.durability.name}/{o.depth}" for o in offers)


@pytest.mark.parametrize("offers", TOPICS, ids=_name)
def test_the_recorder_matches_every_publisher_as_strongly_as_they_allow(offers) -> None:
    """The bugs: a recording subscription that one of the publishers cannot serve (that
    publisher's messages are not recorded: a reliable or a transient-local request to a
    best-effort or a volatile one), or one weaker than needed (best-effort although every
    publisher is reliable: messages lost under load; volatile although every one is latched:
    the latched history before the recorder joined is not recorded)."""
    sub = for_recording(offers)
    assert all(_matches(o, sub) for o in offers)
    assert (sub.reliability == R) == all(o.reliability == R for o in offers)
    assert (sub.durability == TL) == all(o.durability == TL for o in offers)


@pytest.mark.parametrize("offers", TOPICS, ids=_name)
def test_the_replayer_serves_every_reader_the_recorded_publishers_served(offers) -> None:
    """The bugs: a replayed topic that a subscriber of the live run can no longer match (the
    old mapping took the first recorded offer only: with a best-effort publisher first, the
    reliable readers of a mixed topic got nothing; with a volatile one first, the latched
    readers); latched history a live publisher never had (a volatile topic replayed as
    transient-local), or more of it than it had (a depth-1 latched topic replayed with
    depth 1000: a late joiner got every old message, not the last)."""
    pub = for_replay([to_rosbags(o) for o in offers])
    for reader in READERS:
        if any(_matches(o, reader) for o in offers):
            assert _matches(pub, reader), reader
    latched = any(o.durability == TL for o in offers)
    assert (pub.durability == TL) == latched
    if latched:                                    # the history a late joiner gets
        assert pub.depth == max(o.depth for o in offers)
    else:
        assert pub.depth >= 1000                   # a deep queue for replayed bursts
    assert (pub.reliability == BE) == all(o.reliability == BE for o in offers)


def test_rosbags_round_trip_of_an_offer() -> None:
    """What the recorder stores is what the replayer reads: the policies of an offer survive
    to_rosbags (the same enum values in rclpy and rosbags), durations included."""
    from rclpy.duration import Duration
    from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

    q = QoSProfile(depth=7, reliability=BE, durability=TL, deadline=Duration(seconds=2))
    (back,) = parse_qos(dump_qos_v9([to_rosbags(q)]))
    assert (back.depth, back.reliability.name, back.durability.name) == (
        7, "BEST_EFFORT", "TRANSIENT_LOCAL")
    assert (back.deadline.sec, back.deadline.nsec) == (2, 0)
    assert back.lifespan.sec == 2147483647          # unset: rosbag2's "infinite"


@pytest.mark.ros
def test_mixed_publishers_through_a_real_recorder_and_replayer(ros, tmp_path) -> None:
    """One topic with a reliable and a best-effort publisher, one with a latched and a
    volatile one, and a latched depth-1 topic: the recorder takes every publisher's
    messages and stores both offers; the replayer's publishers are matched by a reliable
    reader of the first topic and a latched reader of the second (the old first-offer
    mapping left one of them unmatched, depending on discovery order), and a reader that
    joins the finished replay of the depth-1 latched topic gets its last message first, as
    from the live publisher (with the old depth 1000 the first it got was the oldest)."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from pe_ros.bags.bag_reader import BagReader
    from pe_ros.nodes.recorder import Recorder
    from pe_ros.nodes.replayer import Replayer

    mixed, halves, latched = "/pe_test/mixed", "/pe_test/halves", "/pe_test/latched"
    live = ros.node("live_publishers")
    pubs = {
        "rel": live.create_publisher(String, mixed, QoSProfile(depth=10, reliability=R)),
        "be": live.create_publisher(String, mixed, QoSProfile(depth=10, reliability=BE)),
        "tl": live.create_publisher(String, halves, QoSProfile(depth=1, durability=TL)),
        "vol": live.create_publisher(String, halves, QoSProfile(depth=10, durability=V)),
        "last": live.create_publisher(String, latched, QoSProfile(depth=1, durability=TL)),
    }
    bag = tmp_path / "bag"
    recorder = ros.add(Recorder(context=ros.context, parameter_overrides=[
        Parameter("output", value=str(bag)), Parameter("discovery_period", value=0.05),
        Parameter("topics", value=[mixed, halves, latched])]))
    ros.wait_for(lambda: len(recorder.subs) == 3 and all(
        s.get_publisher_count() == (1 if t == latched else 2)
        for t, s in recorder.subs.items()), what="the recorder matched to all five publishers")
    ros.wait_matched(*pubs.values())
    got: list[str] = []
    orig = recorder._on_message

    def counted(topic: str, data: bytes) -> None:
        orig(topic, data)
        got.append(topic)

    recorder._on_message = counted            # type: ignore[method-assign]
    for k in range(3):
        pubs["last"].publish(String(data=f"last-{k}"))
        pubs["tl"].publish(String(data=f"tl-{k}"))
        pubs["vol"].publish(String(data=f"vol-{k}"))
        pubs["rel"].publish(String(data=f"rel-{k}"))

    def best_effort_recorded() -> bool:
        if got.count(mixed) > 3:
            return True
        pubs["be"].publish(String(data="be"))   # best-effort may drop one: send again
        return False

    ros.wait_for(best_effort_recorded, what="a best-effort message recorded")
    ros.wait_for(lambda: got.count(halves) == 6 and got.count(latched) == 3,
                 what="every reliable message recorded")
    ros.remove(recorder, close=True)

    with BagReader(bag) as reader:
        info = reader.topics()
        kinds = {t: sorted((q.reliability.name, q.durability.name) for q in info[t].qos)
                 for t in (mixed, halves)}
    assert kinds == {mixed: [("BEST_EFFORT", "VOLATILE"), ("RELIABLE", "VOLATILE")],
                     halves: [("RELIABLE", "TRANSIENT_LOCAL"), ("RELIABLE", "VOLATILE")]}

    # the live publishers go (a best-effort or volatile one would not match these readers)
    ros.remove(live)
    readers = ros.node("replay_readers")
    ros.wait_for(lambda: readers.count_publishers(mixed) == readers.count_publishers(halves)
                 == 0, what="the live publishers gone from the graph")
    heard: dict[str, list[str]] = {mixed: [], halves: []}
    incompatible: list[object] = []
    events = SubscriptionEventCallbacks(incompatible_qos=incompatible.append)
    readers.create_subscription(String, mixed, lambda m: heard[mixed].append(m.data),
                                QoSProfile(depth=100, reliability=R), event_callbacks=events)
    readers.create_subscription(String, halves, lambda m: heard[halves].append(m.data),
                                QoSProfile(depth=100, reliability=R, durability=TL),
                                event_callbacks=events)
    replayer = ros.add(Replayer(context=ros.context, parameter_overrides=[
        Parameter("bag", value=str(bag)), Parameter("rate", value=10.0),
        Parameter("topics", value=[mixed, halves, latched])]))
    ros.wait_for(lambda: incompatible or (replayer.finished and len(heard[halves]) == 6
                                          and len(heard[mixed]) == got.count(mixed)),
                 what="the replay heard")
    assert [e.last_policy_kind for e in incompatible] == []
    assert sorted(heard[halves]) == sorted([f"tl-{k}" for k in range(3)]
                                           + [f"vol-{k}" for k in range(3)])
    assert {m for m in heard[mixed] if m.startswith("rel")} == {"rel-0", "rel-1", "rel-2"}
    assert "be" in heard[mixed]
    late: list[str] = []
    readers.create_subscription(String, latched, lambda m: late.append(m.data),
                                QoSProfile(depth=100, reliability=R, durability=TL))
    ros.wait_for(lambda: late, what="the latched message for a late joiner")
    assert late[0] == "last-2"
