"""Timers on the wall clock, whatever ``use_sim_time`` says.

A node's own timers follow its clock, which is ``/clock`` under ``use_sim_time``: a timer that
keeps house on wall time (bag discovery and flushes, summary writes, start-up waits) would then
stop when the simulation does, or never start before step 0. These use a steady clock.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.timer import Timer


def wall_timer(node: Node, period: float, callback: Callable[[], None]) -> Timer:
    """``node.create_timer(period, callback)`` on the steady (wall) clock."""
    return node.create_timer(period, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))
