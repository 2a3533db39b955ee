"""Seconds <-> nanoseconds: the one place where time changes unit. No ROS imports, so the
bag tools use it offline; :mod:`pe_ros.conversions` builds message stamps from it."""

from __future__ import annotations

NANOS_PER_SEC = 1_000_000_000


def nanos_from_seconds(seconds: float) -> int:
    """``seconds`` [s] -> integer nanoseconds (rounded to the nearest)."""
    return int(round(seconds * NANOS_PER_SEC))


def seconds_from_nanos(nanos: int) -> float:
    """Nanoseconds -> seconds [s]."""
    return nanos / NANOS_PER_SEC


def split_nanos(nanos: int) -> tuple[int, int]:
    """Nanoseconds -> ``(sec, nanosec)`` with ``0 <= nanosec < 1e9`` (a ROS stamp or
    duration, a rosbag2 QoS time)."""
    sec, nanosec = divmod(int(nanos), NANOS_PER_SEC)
    return sec, nanosec


def join_nanos(sec: int, nanosec: int) -> int:
    """``(sec, nanosec)`` -> nanoseconds."""
    return sec * NANOS_PER_SEC + nanosec
