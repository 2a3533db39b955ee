"""Shared fixtures. Every test run gets its own ROS_DOMAIN_ID and localhost-only discovery,
so that runs on the same machine (or CI next to a developer) never see each other."""

from __future__ import annotations

import os
import random
import threading
import time
from collections.abc import Callable, Iterator

import pytest

# Under pytest-xdist (scripts/test.sh runs two workers) the controller draws a base domain
# and worker gwN takes base + N, so the workers of one run never share a domain either.
_worker = os.environ.get("PYTEST_XDIST_WORKER", "")
if "PE_ROS_TEST_DOMAIN_ID" in os.environ:
    os.environ["ROS_DOMAIN_ID"] = os.environ["PE_ROS_TEST_DOMAIN_ID"]
elif _worker.startswith("gw") and "PE_ROS_TEST_DOMAIN_BASE" in os.environ:
    _base = int(os.environ["PE_ROS_TEST_DOMAIN_BASE"])
    os.environ["ROS_DOMAIN_ID"] = str(_base + int(_worker[2:]))
else:
    # 0..101 keeps the DDS ports of every participant well inside the valid range; the
    # base leaves room for up to 8 workers above it.
    _base = random.Random(os.getpid() ^ time.time_ns()).randint(1, 93)
    os.environ["PE_ROS_TEST_DOMAIN_BASE"] = str(_base)
    os.environ["ROS_DOMAIN_ID"] = str(_base)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# One BLAS thread (also for the nodes the tests start): the core's linear algebra is on
# 2x2..10x10 matrices, where OpenBLAS's worker threads only spin, and on a loaded 2-core
# machine they made such tests up to 80x slower (a Radau solve: 48 s instead of 0.6 s).
# Set before numpy is imported (scripts/test.sh exports the same for the whole run).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


class RosHarness:
    """An initialised rclpy context with an executor spinning in a background thread."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import MultiThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=2, context=self.context)
        self.nodes: list = []
        self._stop = False
        # held by the spin loop around each spin_once and by remove(): a node destroyed while
        # the executor adds its entities to the wait set raised InvalidHandle in the spin
        # thread (seen in CI: test_record_replay's stop-signal test)
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop:
            try:
                with self._lock:
                    self.executor.spin_once(timeout_sec=0.02)
            except Exception:  # noqa: BLE001 - context shut down under us
                if self._stop:
                    return
                raise

    def add(self, node):  # type: ignore[no-untyped-def]
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def remove(self, node, *, close: bool = False) -> None:  # type: ignore[no-untyped-def]
        """Take ``node`` off the executor and destroy it (``close``: call its ``close()``
        first) between two spins, never under one."""
        with self._lock:
            self.nodes.remove(node)
            self.executor.remove_node(node)
            self._settle()
            if close:
                node.close()
            node.destroy_node()

    def _settle(self, budget: float = 5.0) -> None:
        """Wait (at most ``budget`` s) for the callbacks the multi-threaded executor has
        already handed to its pool: the spin lock covers dispatch, not the pool's threads,
        so a timer callback of a node being removed could still run and publish on a
        destroyed handle (CI: fleet_sim's tick raised InvalidHandle in
        test_a_stop_signal_loses_nothing_sent_before_it). Called under the spin lock, so
        nothing new is dispatched meanwhile."""
        end = time.monotonic() + budget
        while time.monotonic() < end and any(
                not f.done() for f in getattr(self.executor, "_futures", ())):
            time.sleep(0.002)

    def node(self, name: str):  # type: ignore[no-untyped-def]
        from rclpy.node import Node

        return self.add(Node(name, context=self.context))

    @staticmethod
    def wait_for(cond: Callable[[], bool], timeout: float = 20.0, what: str = "") -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return
            time.sleep(0.02)
        raise AssertionError(f"timed out after {timeout} s waiting for {what or cond}")

    @staticmethod
    def endpoints(node, topic: str) -> list:  # type: ignore[type-arg,no-untyped-def]
        """``node``'s publishers and subscriptions on ``topic`` (relative names resolve in
        ``node``'s namespace, as the node resolved its own)."""
        name = node.resolve_topic_name(topic)
        return [e for e in (*node.publishers, *node.subscriptions) if e.topic_name == name]

    def wait_matched(self, *entities, timeout: float = 20.0) -> None:  # type: ignore[no-untyped-def]
        """Every publisher matched to a subscription and every subscription to a publisher
        at the DDS level. Pass both ends of a link before sending a single volatile message:
        a reader that matches the writer after the writer matched it skips what was sent in
        between (seen in CI-like runs under load: the one message lost, the test timing out).
        """
        def matched(e) -> bool:  # type: ignore[no-untyped-def]
            if hasattr(e, "get_subscription_count"):
                return e.get_subscription_count() > 0
            return e.get_publisher_count() > 0

        if not entities:
            raise ValueError("wait_matched: nothing to wait for")
        self.wait_for(lambda: all(matched(e) for e in entities), timeout,
                      f"DDS matching of {sorted({e.topic_name for e in entities})}")

    def call(self, client, request, timeout: float = 10.0):  # type: ignore[no-untyped-def]
        self.wait_for(lambda: client.service_is_ready(), timeout, "service")
        future = client.call_async(request)
        self.wait_for(future.done, timeout, "service response")
        return future.result()

    def close(self) -> None:
        import rclpy

        self._stop = True
        self._thread.join(timeout=5)
        self._settle()
        for n in self.nodes:
            close = getattr(n, "close", None)
            if close is not None:
                close()
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    h = RosHarness()
    try:
        yield h
    finally:
        h.close()
