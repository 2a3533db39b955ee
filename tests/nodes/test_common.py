"""run_node's signal handling: SIGINT / SIGTERM stop the spin loop, and the node closes while
its ROS context is still valid (rclpy's own handlers shut the context down inside the signal,
which raced the loop: CI saw "failed to create timer: the given context is not valid")."""

import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.ros

# a node that signals its own process from a timer callback, i.e. while the executor is
# spinning, and reports in close() whether the context is still usable
_SCRIPT = textwrap.dedent("""
    import os, signal, sys
    import rclpy
    from rclpy.node import Node
    from pe_ros.nodes import common

    SIG = int(sys.argv[1])
    REPEAT = int(sys.argv[2])

    class SelfSignalling(Node):
        def __init__(self):
            super().__init__("self_signalling")
            self.ticks = 0
            self.create_timer(0.01, self.tick)

        def tick(self):
            self.ticks += 1
            if self.ticks == 3:
                for _ in range(REPEAT):
                    os.kill(os.getpid(), SIG)

        def close(self):
            # a timer can still be made: the context was not torn down under us
            self.create_timer(1.0, lambda: None)
            print(f"closed ok={rclpy.ok()} ticks>=3={self.ticks >= 3}", flush=True)

    sys.exit(common.run_node(SelfSignalling, []))
""")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_the_loop_and_close_sees_a_valid_context(sig) -> None:
    proc = subprocess.run([sys.executable, "-c", _SCRIPT, str(int(sig)), "1"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "closed ok=True ticks>=3=True" in proc.stdout


def test_a_second_signal_still_ends_the_node_cleanly() -> None:
    # two SIGTERMs in a row: the second raises KeyboardInterrupt, which run_node absorbs;
    # close() still runs with a valid context
    proc = subprocess.run([sys.executable, "-c", _SCRIPT, str(int(signal.SIGTERM)), "2"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "closed ok=True" in proc.stdout


_SLOW_LISTENER = textwrap.dedent("""
    import os, signal, sys, time
    from std_msgs.msg import Int32
    from rclpy.node import Node
    from pe_ros.nodes import common

    class SlowListener(Node):
        drain_on_stop = (sys.argv[1] == "1")

        def __init__(self):
            super().__init__("slow_listener")
            self.got = []
            self.sub = self.create_subscription(Int32, "/pe_test/burst", self.on_msg,
                                                common.RELIABLE)
            self.said_matched = False
            self.create_timer(0.01, self.tick)        # a timer: drain must cancel it

        def tick(self):
            if not self.said_matched and self.sub.get_publisher_count() > 0:
                self.said_matched = True
                print("matched", flush=True)

        def on_msg(self, msg):
            if not self.got:
                # the stop request arrives while the burst is being handled
                os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.03)
            self.got.append(msg.data)

        def close(self):
            print(f"handled {len(self.got)}", flush=True)

    sys.exit(common.run_node(SlowListener, []))
""")


@pytest.mark.parametrize("drain", [True, False])
def test_a_draining_node_handles_what_had_arrived_before_it_stops(ros, drain, tmp_path) -> None:
    """20 messages reach a listener that needs 30 ms for each; SIGTERM comes while it handles
    the first. With ``drain_on_stop`` (recorder, rerun_bridge) it still handles all 20
    (the bug: a stop loses what had arrived); without, fewer (the control case, which shows
    the test can fail). No sleeps: the burst goes out once both ends of the link are
    matched (the listener says so), and the signal is sent by the listener itself on the
    first message, so it always lands with 19 messages queued or in flight."""
    import threading

    from std_msgs.msg import Int32

    from pe_ros.nodes import common

    err = (tmp_path / "stderr.txt").open("w+")
    proc = subprocess.Popen([sys.executable, "-c", _SLOW_LISTENER, "1" if drain else "0"],
                            stdout=subprocess.PIPE, stderr=err, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    try:
        pub = ros.node("burst").create_publisher(Int32, "/pe_test/burst", common.RELIABLE)
        ros.wait_for(lambda: pub.get_subscription_count() > 0 and "matched\n" in lines,
                     timeout=30, what="the listener matched from both ends")
        for k in range(20):
            pub.publish(Int32(data=k))
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=30)
        reader.join(timeout=10)
        proc.stdout.close()
    err.seek(0)
    stderr = err.read()
    err.close()
    assert proc.returncode == 0 and "Traceback" not in stderr, stderr
    (handled,) = [int(line.split()[1]) for line in lines if line.startswith("handled ")]
    if drain:
        assert handled == 20
    else:
        assert handled < 20


_LATCHED_LISTENER = textwrap.dedent("""
    import sys, time
    import rclpy
    from std_msgs.msg import Int32
    from rclpy.node import Node
    from pe_ros.nodes import common

    rclpy.init()
    node = Node("latched_listener")
    got = []
    node.create_subscription(Int32, "/pe_test/latched", got.append, common.LATCHED_LOG)
    print("up", flush=True)
    end, said = time.monotonic() + 60.0, 0
    while time.monotonic() < end:       # alive until killed: a reader that left is no test
        rclpy.spin_once(node, timeout_sec=0.05)
        if len(got) > said:
            said = len(got)
            print(f"got {said}", flush=True)
""")


@pytest.mark.slow
def test_flush_waits_for_the_acknowledgement_of_a_last_latched_sample(ros) -> None:
    """The bug: ``flush_publishers`` gave up after 2 s, but a Fast DDS reader acknowledges
    (and asks again for a sample the transport dropped) only when the writer's heartbeat
    comes, every 3 s by default. A node that had published one last latched sample (the
    capture event) stopped unacknowledged, and a recorder that had lost it never got it
    (test_record_replay's bag without its CaptureEvent, 2 launches in 40). With a 2 s budget
    this flush returned False in 2 of 2 trials here; it must wait for the acknowledgement."""
    from std_msgs.msg import Int32

    from pe_ros.nodes import common

    assert common.FLUSH_BUDGET > 3.0          # Fast DDS's default heartbeat period
    proc = subprocess.Popen([sys.executable, "-c", _LATCHED_LISTENER],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        node = ros.node("latched_talker")
        pub = node.create_publisher(Int32, "/pe_test/latched", common.LATCHED_LOG)
        ros.wait_for(lambda: pub.get_subscription_count() > 0, what="the listener matched")
        # past the heartbeats of the match, as in a run (the capture comes seconds later):
        # the writer's heartbeat timer starts again at this sample, 3 s before the ack
        time.sleep(3.5)
        pub.publish(Int32(data=7))
        assert common.flush_publishers(node)
        assert proc.stdout.readline() == "up\n"
        assert proc.stdout.readline() == "got 1\n"    # the listener still running has it
    finally:
        proc.kill()
        proc.communicate()
