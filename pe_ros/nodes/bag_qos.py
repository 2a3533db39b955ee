"""QoS profiles between rclpy and the rosbags metadata format (same enum values)."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from ..time_units import split_nanos

_INFINITE = QosTime(2147483647, 4294967295)


def _time(d: Duration) -> QosTime:
    ns = d.nanoseconds
    if ns <= 0 or ns >= 2**63 - 1:
        return _INFINITE
    return QosTime(*split_nanos(ns))


def to_rosbags(q: QoSProfile) -> Qos:
    """An rclpy QoS profile as rosbags ``Qos`` (the offer stored in a bag); zero or unbounded
    durations become rosbags' infinite time."""
    return Qos(
        history=QosHistory(int(q.history)), depth=int(q.depth),
        reliability=QosReliability(int(q.reliability)),
        durability=QosDurability(int(q.durability)),
        deadline=_time(q.deadline), lifespan=_time(q.lifespan),
        liveliness=QosLiveliness(int(q.liveliness)),
        liveliness_lease_duration=_time(q.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions),
    )


def for_replay(offers: tuple[Qos, ...] | list[Qos]) -> QoSProfile:
    """The profile a replayer offers for a topic recorded with ``offers`` (one per publisher):
    every subscriber that matched one of those publishers matches it, and a late joiner gets
    what it got live.

    Reliable if any offer was (a reliable writer also serves best-effort readers; the first
    offer alone left the reliable readers of a mixed topic unmatched); transient-local if any
    offer was (it also serves volatile readers) with the deepest recorded history, which is
    what a late joiner gets (one message of a depth-1 latched topic, not up to 1000 of the
    replay) and no less than any recorded publisher queued; a volatile topic gets a deep
    queue for bursts. No offers (an old bag): reliable, volatile.
    """
    if not offers:
        return QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    reliable = any(q.reliability != QosReliability.BEST_EFFORT for q in offers)
    latched = any(q.durability == QosDurability.TRANSIENT_LOCAL for q in offers)
    depth = max(1000 if q.history == QosHistory.KEEP_ALL else max(q.depth, 1) for q in offers)
    if not latched:
        depth = max(depth, 1000)
    return QoSProfile(
        depth=depth, history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        liveliness=LivelinessPolicy.AUTOMATIC,
    )


def for_recording(offers: list[QoSProfile]) -> QoSProfile:
    """A subscription compatible with every publisher (``offers``, one per publisher), as
    strong as they allow: reliable if all are, transient-local (it gets their latched
    history) if all are; best-effort / volatile as soon as one publisher is."""
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                   for o in offers)
    return QoSProfile(
        depth=1000, history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
