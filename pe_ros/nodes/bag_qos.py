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
    """The profile a replayer offers: like the recorded publisher (latched stays latched)."""
    if not offers:
        return QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    q = offers[0]
    latched = q.durability == QosDurability.TRANSIENT_LOCAL
    return QoSProfile(
        depth=max(q.depth, 1000),
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy(q.reliability.value)
        if q.reliability in (QosReliability.RELIABLE, QosReliability.BEST_EFFORT)
        else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        liveliness=LivelinessPolicy.AUTOMATIC,
    )


def for_recording(offers: list[QoSProfile]) -> QoSProfile:
    """A subscription compatible with every publisher, that also gets latched history."""
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                   for o in offers)
    return QoSProfile(
        depth=1000, history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
