"""Soak of the Rerun bridge's logging path: .rrd size and process memory over a long run.

Feeds ``--pursuers`` + ``--evaders`` vehicles (default 100 + 20, every one moving on its own
circle, a new position each step) as FleetState messages through :class:`MessageSink` and
:class:`RerunLogger` into an .rrd, as ``rerun_bridge`` does (without DDS), for ``--steps``
steps (default 1800 at dt = 0.1 s, 3 simulated minutes). Prints, every ``--every`` steps,
the simulated and wall time, the .rrd size (after a flush) and the resident memory (VmRSS),
and at the end both per minute: the slopes of a least-squares line through the reports after
the first (warm-up), per simulated minute and per wall minute.
Baseline in the same run: the same feed for ``--baseline-steps`` and twice that through a
logger that re-logs every trail in full at each step (what the bridge did before issue 15),
and the new logger over the same two lengths; growth ratios 2N / N (linear ~2, quadratic ~4).

``--live HZ``: instead, start the real ``rerun_bridge`` node as a process (its own DDS
domain, localhost) and publish the fleet states to it at HZ; prints the bridge process's
VmRSS and its .rrd size every ``--every`` states, the same per-minute slopes, and the states
the .rrd holds at the end.

Usage: ``python benchmarks/bench_rerun_soak.py [--steps 1800] [--every 300] [--live 30]``
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import rerun as rr

from pe_ros import conversions as cv
from pe_ros.core.sim.fleet import FleetSnapshot
from pe_ros.core.sim.scenario import EVADER, PURSUER
from pe_ros.topics import FLEET_STATE
from pe_ros.viz.message_sink import MessageSink
from pe_ros.viz.rerun_logger import PURSUER_COLOR, RerunLogger, default_blueprint

DT = 0.1


class WholeTrailsLogger(RerunLogger):
    """Baseline: the logger before issue 15, every trail re-logged in full at each step."""

    def __init__(self, rec: rr.RecordingStream) -> None:
        super().__init__(rec)
        self.whole: dict[str, list] = defaultdict(list)  # type: ignore[type-arg]

    def _log_new_segments(self, ids, roles) -> None:  # type: ignore[no-untyped-def]
        for vid in ids:
            self.whole[vid].append(self.positions[vid].copy())
        self._strips("/world/trails", [np.array(self.whole[v]) for v in ids],
                     colors=[PURSUER_COLOR], labels=list(ids), radii=0.03)



def snapshot(k: int, n_p: int, n_e: int) -> FleetSnapshot:
    n = n_p + n_e
    phase = np.arange(n) * 0.3 + 0.05 * k
    radius = 5.0 + np.arange(n) * 0.5
    pos = np.column_stack([np.cos(phase) * radius, np.sin(phase) * radius])
    ids = tuple(f"p{i}" for i in range(n_p)) + tuple(f"e{i}" for i in range(n_e))
    roles = (PURSUER,) * n_p + (EVADER,) * n_e
    z = np.zeros((n, 2))
    return FleetSnapshot(k * DT, k, ids, roles, pos, z, z, np.ones(n), np.zeros(n, bool), 0.1)


def rss_mb(pid: int | str = "self") -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def per_minute(samples: list[tuple[float, float, float, float]], what: str) -> None:
    """Print the growth of the .rrd and of the RSS per simulated and per wall minute:
    ``samples`` are (sim s, wall s, .rrd MB, RSS MB) at each report; the first is left out
    (warm-up: the viewer blueprint, the first chunks, the allocator's first arenas)."""
    if len(samples) < 3:
        print(f"{what}: too few reports for a per-minute slope (use a smaller --every)")
        return
    a = np.array(samples[1:])
    for col, name in ((2, ".rrd"), (3, "RSS")):
        sim = np.polyfit(a[:, 0] / 60.0, a[:, col], 1)[0]
        wall = np.polyfit(a[:, 1] / 60.0, a[:, col], 1)[0]
        print(f"{what}: {name} grows {sim:7.2f} MB per simulated minute, "
              f"{wall:7.2f} MB per wall minute")


def run(path: Path, steps: int, n_p: int, n_e: int, *, baseline: bool = False,
        every: int = 0) -> int:
    rec = rr.RecordingStream("pe_ros_soak", recording_id=path.stem)
    rec.save(str(path), default_blueprint=default_blueprint())
    logger = WholeTrailsLogger(rec) if baseline else RerunLogger(rec)
    sink = MessageSink(logger)
    start = time.perf_counter()
    samples = []
    for k in range(steps):
        sink.handle(FLEET_STATE, cv.fleet_state_msg(snapshot(k, n_p, n_e)))
        if every and (k + 1) % every == 0:
            rec.flush()
            wall, size, rss = time.perf_counter() - start, path.stat().st_size / 1e6, rss_mb()
            samples.append(((k + 1) * DT, wall, size, rss))
            print(f"  step {k + 1:5d}  sim {(k + 1) * DT / 60:5.2f} min  wall {wall:6.1f} s  "
                  f".rrd {size:8.2f} MB  RSS {rss:7.1f} MB", flush=True)
    rec.flush()
    rec.disconnect()
    if every:
        per_minute(samples, "logger")
    return path.stat().st_size


def live(d: Path, args: argparse.Namespace) -> None:
    """The real bridge process fed over DDS at ``args.live`` Hz."""
    import rclpy
    from pe_ros_interfaces.msg import FleetState

    from pe_ros.nodes import common
    from pe_ros.viz.rrd_reader import read_column

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "61"))
    os.environ.update(env)
    rrd = d / "live.rrd"
    bridge = subprocess.Popen([sys.executable, "-m", "pe_ros.nodes.rerun_bridge", "--ros-args",
                               "-p", f"rrd_path:={rrd}", "-p", "flow_wait:=0.0"], env=env)
    rclpy.init()
    node = rclpy.create_node("soak_feeder")
    pub = node.create_publisher(FleetState, common.FLEET_STATE, common.RELIABLE)
    while pub.get_subscription_count() == 0:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(f"live bridge pid {bridge.pid}, RSS {rss_mb(bridge.pid):.1f} MB at start; "
          f"{args.steps} states at {args.live:g} Hz")
    start = time.perf_counter()
    samples = []
    for k in range(args.steps):
        pub.publish(cv.fleet_state_msg(snapshot(k, args.pursuers, args.evaders)))
        rclpy.spin_once(node, timeout_sec=0.0)
        time.sleep(max(0.0, start + (k + 1) / args.live - time.perf_counter()))
        if (k + 1) % args.every == 0:
            size = (rrd.stat().st_size if rrd.exists() else 0) / 1e6
            wall, rss = time.perf_counter() - start, rss_mb(bridge.pid)
            samples.append(((k + 1) * DT, wall, size, rss))
            print(f"  state {k + 1:5d}  wall {wall:6.1f} s  .rrd {size:8.2f} MB  "
                  f"bridge RSS {rss:7.1f} MB", flush=True)
    per_minute(samples, "bridge (live)")
    time.sleep(2.0)
    bridge.send_signal(signal.SIGINT)
    bridge.wait(timeout=60)
    node.destroy_node()
    rclpy.shutdown()
    times = [t for t in read_column(rrd, "/world/pursuers", "sim_time") if t is not None]
    print(f"closed: .rrd {rrd.stat().st_size / 1e6:.2f} MB holding {len(times)} of "
          f"{args.steps} states")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pursuers", type=int, default=100)
    ap.add_argument("--evaders", type=int, default=20)
    ap.add_argument("--steps", type=int, default=1800)
    ap.add_argument("--every", type=int, default=300)
    ap.add_argument("--baseline-steps", type=int, default=150)
    ap.add_argument("--live", type=float, default=0.0, help="feed the real bridge at this Hz")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        if args.live > 0:
            live(d, args)
            return
        print(f"soak: {args.pursuers} pursuers, {args.evaders} evaders, {args.steps} steps "
              f"(dt {DT} s); RSS at start {rss_mb():.1f} MB")
        run(d / "soak.rrd", args.steps, args.pursuers, args.evaders, every=args.every)
        n = args.baseline_steps
        for name, base in (("new (segments)", False), ("baseline (whole trails)", True)):
            a = run(d / f"a{base}.rrd", n, args.pursuers, args.evaders, baseline=base)
            b = run(d / f"b{base}.rrd", 2 * n, args.pursuers, args.evaders, baseline=base)
            print(f"{name:24s}: {n} steps {a / 1e6:7.2f} MB, {2 * n} steps {b / 1e6:7.2f} MB,"
                  f" ratio {b / a:.2f}")


if __name__ == "__main__":
    main()
