"""Bag -> .rrd conversion speed, as a multiple of real time: warm, cold, demo bag and long bag.

Records the demo scenario live (``pe-ros demo --record``, as fast as possible), then
converts the bag with ``bag_to_rrd`` (columnar) and, as the baseline in the same run, with
the per-message path the live bridge uses (every message through ``MessageSink``). Reports
the simulated duration divided by the conversion time, median of ``--repeats`` warm runs,
and the speed-up over the baseline. Then:

* cold: the user command ``python -m pe_ros.cli replay BAG --to-rrd OUT --quiet`` in a fresh
  interpreter (imports included; goal >= 50x real time on the demo bag), median of
  ``--repeats``, next to ``python -c "import rerun"`` (the floor no conversion can beat);
* long bag (goal >= 200x warm): the demo run tiled to ``--minutes`` of simulated time in a
  temporary folder: every converted topic's messages re-stamped by ``k`` times the run's
  length (FleetState steps too) and written with :class:`BagWriter`. It is the demo's own
  messages repeated (vehicles come back to life at each tile), not a longer simulation: a
  600 s live run takes too long to record in a benchmark.

Usage: ``python benchmarks/bench_bag_to_rrd.py [--repeats 7] [--bag PATH] [--minutes 10]``
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import rerun as rr

from pe_ros.bags.bag_reader import BagReader
from pe_ros.bags.bag_writer import BagWriter
from pe_ros.bags.to_rrd import bag_to_rrd
from pe_ros.bags.typestore import typestore
from pe_ros.time_units import join_nanos, nanos_from_seconds, split_nanos
from pe_ros.viz.message_sink import TOPICS, MessageSink
from pe_ros.viz.rerun_logger import RerunLogger, default_blueprint


def record_demo(folder: Path) -> Path:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "57"))
    subprocess.run([sys.executable, "-m", "pe_ros.cli", "demo", "--rtf", "0", "--quiet",
                    "--no-rerun", "--output", str(folder), "--record"], check=True, env=env,
                   stdout=subprocess.DEVNULL)
    return folder / "bag"


def per_message(bag: Path, out: Path) -> float:
    """The baseline: decode and log every message one by one, like the live bridge."""
    start = time.perf_counter()
    rec = rr.RecordingStream("pe_ros", recording_id="baseline")
    rec.save(str(out), default_blueprint=default_blueprint())
    sink = MessageSink(RerunLogger(rec))
    with BagReader(bag) as reader:
        for topic, _, msg in reader.decoded([t for t in TOPICS if t in reader.topics()]):
            sink.handle(topic, msg)
    rec.flush()
    rec.disconnect()
    return time.perf_counter() - start


def tile_bag(bag: Path, out: Path, minutes: float) -> Path:
    """The converted topics of ``bag`` repeated, re-stamped, until ``minutes`` of sim time."""
    store = typestore()
    with BagReader(bag) as reader:
        info = reader.topics()
        topics = [t for t in TOPICS if t in info]
        msgs = list(reader.decoded(topics))
    states = [m for t, _, m in msgs if t == "/pe/fleet/state"]
    stamp = [join_nanos(s.header.stamp.sec, s.header.stamp.nanosec) for s in states]
    step_ns = stamp[1] - stamp[0]
    period_ns = stamp[-1] - stamp[0] + step_ns
    period_steps = states[-1].step - states[0].step + 1
    tiles = int(np.ceil(nanos_from_seconds(minutes * 60.0) / period_ns))
    writer = BagWriter(out)
    for t in topics:
        writer.add_topic(t, info[t].msgtype)
    for k in range(tiles):
        for topic, log_time, msg in msgs:
            ns = join_nanos(msg.header.stamp.sec, msg.header.stamp.nanosec) + k * period_ns
            sec, nanosec = split_nanos(ns)
            stamp_k = replace(msg.header.stamp, sec=sec, nanosec=nanosec)
            fields: dict = {"header": replace(msg.header, stamp=stamp_k)}
            if topic == "/pe/fleet/state":
                fields["step"] = msg.step + k * period_steps
            shifted = replace(msg, **fields)
            writer.write(topic, log_time + k * period_ns,
                         bytes(store.serialize_cdr(shifted, info[topic].msgtype)))
    writer.close()
    return out


def cold(bag: Path, out: Path) -> float:
    """Wall seconds of the user command in a fresh interpreter."""
    tic = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pe_ros.cli", "replay", str(bag), "--to-rrd",
                    str(out), "--quiet"], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - tic


def import_rerun() -> float:
    tic = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import rerun"], check=True)
    return time.perf_counter() - tic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--bag", type=Path, default=None, help="existing bag (default: record)")
    parser.add_argument("--minutes", type=float, default=10.0, help="sim time of the long bag")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-bag-"))
    bag = args.bag or record_demo(tmp / "demo")
    long_bag = tile_bag(bag, tmp / "long", args.minutes)
    bag_to_rrd(bag, tmp / "warm.rrd")             # warm-up: imports, blueprint machinery
    per_message(bag, tmp / "warm-baseline.rrd")
    fast, slow, cold_s, floor, long_fast, sim, long_sim = [], [], [], [], [], 0.0, 0.0
    for k in range(args.repeats):
        conv = bag_to_rrd(bag, tmp / f"fast{k}.rrd")
        fast.append(conv.wall_time)
        sim = conv.sim_duration
        slow.append(per_message(bag, tmp / f"slow{k}.rrd"))
        cold_s.append(cold(bag, tmp / f"cold{k}.rrd"))
        floor.append(import_rerun())
        conv = bag_to_rrd(long_bag, tmp / f"long{k}.rrd")
        long_fast.append(conv.wall_time)
        long_sim = conv.sim_duration
    f, s, c = float(np.median(fast)), float(np.median(slow)), float(np.median(cold_s))
    lf, fl = float(np.median(long_fast)), float(np.median(floor))
    print(f"bag: {bag} ({sim:.2f} s of simulation); long bag: {long_sim:.1f} s of simulation "
          f"(demo tiled); median of {args.repeats} interleaved rounds")
    print(f"warm bag_to_rrd (columnar):  {f * 1e3:8.1f} ms  = {sim / f:7.1f}x real time")
    print(f"warm per-message (baseline): {s * 1e3:8.1f} ms  = {sim / s:7.1f}x real time")
    print(f"speed-up over the baseline:  {s / f:.1f}x")
    print(f"cold 'pe-ros replay --to-rrd': {c * 1e3:8.1f} ms  = {sim / c:7.1f}x real time "
          f"(goal >= 50x); python -c 'import rerun' alone {fl * 1e3:.0f} ms "
          f"(= {sim / fl:.1f}x at best)")
    print(f"warm long bag:               {lf * 1e3:8.1f} ms  = {long_sim / lf:7.1f}x real time "
          "(goal >= 200x)")


if __name__ == "__main__":
    main()
