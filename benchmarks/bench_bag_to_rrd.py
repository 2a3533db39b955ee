"""Bag -> .rrd conversion speed, as a multiple of real time: warm, cold, demo bag and long bag.

Records the demo scenario live (``pe-ros demo --record``, as fast as possible), then
converts the bag with ``bag_to_rrd`` (columns decoded from the CDR bytes) and, as baselines
in the same run, with ``columnar=False`` (every fleet state and assignment decoded by the
rosbags typestore: the path before the column decoders) and with the per-message path the
live bridge uses (every message through ``MessageSink``). Reports the simulated duration
divided by the conversion time, medians of ``--repeats`` interleaved rounds, and the
speed-ups over the baselines. Then:

* cold: the user command ``python -m pe_ros.cli replay BAG --to-rrd OUT --quiet`` in a fresh
  interpreter (imports included; goal >= 50x real time on the demo bag), split into the
  time to its ``wrote ...`` line (start, imports, conversion: the conversion's own time is
  the one it prints) and the interpreter's exit after it, next to the floors no conversion
  through the Rerun SDK can beat: ``python -c pass`` (this venv's interpreter start, which the
  ROS wheels' bootstrapper makes two), ``python -c "import numpy"`` and ``python -c "import
  rerun"`` (which imports numpy), and ``import numpy, pyarrow, rerun_bindings`` (the compiled
  core under the SDK's Python layer, what a writer without ``import rerun`` would still
  import); also cold on the long bag;
* long bag (goal >= 200x warm): a recorded run of ``--minutes`` of simulated time
  (:func:`long_scenario`: the demo with pursuers slower than the evaders), recorded once into
  ``--long-bag`` (default ``/tmp/pe_long_bag``, outside the repository) and reused; the
  first run records it (``--record-long`` only records it and prints the run's summary).

Usage: ``python benchmarks/bench_bag_to_rrd.py [--repeats 7] [--bag PATH] [--minutes 10]
[--long-bag DIR] [--record-long]``
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rerun as rr
import yaml

from pe_ros.bags.bag_reader import BagReader
from pe_ros.bags.to_rrd import bag_to_rrd
from pe_ros.scenario_file import resolve
from pe_ros.viz.message_sink import TOPICS, MessageSink
from pe_ros.viz.rerun_logger import RerunLogger, default_blueprint


def record_demo(folder: Path, scenario: str = "demo", timeout: float = 600.0) -> Path:
    """Record ``scenario`` live as fast as possible (``--rtf 0``) into ``folder``/bag."""
    # a domain above the tests' 0..101: another run on the machine in the same domain puts its
    # topics (and its run status, which ends ours) into the bag
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "187"))
    cmd = ["launch", scenario] if scenario != "demo" else ["demo"]
    subprocess.run([sys.executable, "-m", "pe_ros.cli", *cmd, "--rtf", "0", "--quiet",
                    "--no-rerun", "--no-markers", "--timeout", str(timeout),
                    "--output", str(folder), "--record"], check=True, env=env,
                   stdout=subprocess.DEVNULL)
    return folder / "bag"


def long_scenario(path: Path, minutes: float) -> Path:
    """The demo scenario for ``minutes`` of simulated time: the same 12 pursuers, wind and
    evaders, but pursuers slower than the evaders (0.5 m/s against 0.64 and 0.6), so the run
    lasts to ``t_max`` (e1, which starts next to p9, is still caught after ~8 s; e2 never is);
    every topic keeps flowing as in the demo."""
    sc = yaml.safe_load(resolve("demo").read_text())
    sc["name"] = "demo_long"
    sc["description"] = f"the demo for {minutes:g} min, pursuers slower than the evaders"
    sc["simulation"]["t_max"] = minutes * 60.0
    for v in sc["vehicles"]:
        if v["role"] == "pursuer":
            v["max_speed"] = 0.5
    path.write_text(yaml.safe_dump(sc, sort_keys=False))
    return path


def long_bag(folder: Path, minutes: float) -> Path:
    """``folder``/bag: a recorded ``minutes``-long run (:func:`long_scenario`), recorded once
    (several minutes of wall time) and reused by later runs."""
    bag = folder / "bag"
    if not (bag / "metadata.yaml").exists():
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        scenario = long_scenario(folder / "demo_long.yaml", minutes)
        print(f"recording the {minutes:g}-minute bag into {bag} (once; minutes of wall time)",
              file=sys.stderr)
        record_demo(folder / "run", str(scenario), timeout=7200.0)
        summary = json.loads((folder / "run" / "summary.json").read_text())
        if summary["end_time"] < minutes * 60.0 - 1.0 or summary["evaders_left"] == 0:
            raise SystemExit(f"the long run ended early ({summary['status']} at "
                             f"{summary['end_time']} s): not a {minutes:g}-minute bag")
        (folder / "run" / "bag").rename(bag)
    return bag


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


def cold(bag: Path, out: Path) -> tuple[float, float, float]:
    """Wall seconds of the user command in a fresh interpreter: in all, up to its ``wrote``
    line, and the conversion's own time as it prints it."""
    tic = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "pe_ros.cli", "replay", str(bag),
                             "--to-rrd", str(out), "--quiet"], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    wrote = time.perf_counter() - tic
    proc.stdout.read()
    if proc.wait() != 0 or not line.startswith("wrote "):
        raise SystemExit(f"the cold command failed ({proc.returncode}): {line}")
    conversion = float(line.rsplit(" in ", 1)[1].split()[0])
    return time.perf_counter() - tic, wrote, conversion


def python_c(code: str) -> float:
    """Wall seconds of ``python -c code`` in a fresh interpreter."""
    tic = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return time.perf_counter() - tic


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--bag", type=Path, default=None, help="existing bag (default: record)")
    parser.add_argument("--minutes", type=float, default=10.0, help="sim time of the long bag")
    parser.add_argument("--long-bag", type=Path, default=Path("/tmp/pe_long_bag"),
                        help="folder of the long bag (recorded there when missing)")
    parser.add_argument("--record-long", action="store_true",
                        help="only record the long bag (when missing) and print its summary")
    args = parser.parse_args()
    long = long_bag(args.long_bag, args.minutes)
    if args.record_long:
        summary = json.loads((long.parent / "run" / "summary.json").read_text())
        with BagReader(long) as reader:
            counts = {t: i.count for t, i in reader.topics().items() if t in TOPICS}
        print(f"{long}: {summary['status']} at {summary['end_time']} s of simulation, "
              f"{summary['steps']} steps, evaders left {summary['evaders_left']}; "
              f"viewer topics {counts}")
        return
    tmp = Path(tempfile.mkdtemp(prefix="bench-bag-"))
    bag = args.bag or record_demo(tmp / "demo")
    bag_to_rrd(bag, tmp / "warm.rrd")             # warm-up: imports, blueprint machinery
    bag_to_rrd(bag, tmp / "warm-ref.rrd", columnar=False)
    per_message(bag, tmp / "warm-baseline.rrd")
    bag_to_rrd(long, tmp / "warm-long.rrd")
    names = ("fast", "ref", "slow", "cold", "cold_wrote", "cold_conv", "pass", "numpy",
             "bindings", "rerun", "long", "long_ref", "long_cold", "long_cold_wrote",
             "long_cold_conv")
    t: dict[str, list[float]] = {k: [] for k in names}
    sim = long_sim = 0.0
    for k in range(args.repeats):
        conv = bag_to_rrd(bag, tmp / f"fast{k}.rrd")
        t["fast"].append(conv.wall_time)
        sim = conv.sim_duration
        t["ref"].append(bag_to_rrd(bag, tmp / f"ref{k}.rrd", columnar=False).wall_time)
        t["slow"].append(per_message(bag, tmp / f"slow{k}.rrd"))
        for key, value in zip(("cold", "cold_wrote", "cold_conv"),
                              cold(bag, tmp / f"cold{k}.rrd")):
            t[key].append(value)
        t["pass"].append(python_c("pass"))
        t["numpy"].append(python_c("import numpy"))
        t["bindings"].append(python_c("import numpy, pyarrow, rerun_bindings"))
        t["rerun"].append(python_c("import rerun"))
        conv = bag_to_rrd(long, tmp / f"long{k}.rrd")
        t["long"].append(conv.wall_time)
        long_sim = conv.sim_duration
        t["long_ref"].append(bag_to_rrd(long, tmp / f"longref{k}.rrd", columnar=False).wall_time)
        for key, value in zip(("long_cold", "long_cold_wrote", "long_cold_conv"),
                              cold(long, tmp / f"longcold{k}.rrd")):
            t[key].append(value)
        for f in tmp.glob("*[0-9].rrd"):
            f.unlink()
    m = {k: float(np.median(v)) for k, v in t.items()}
    print(f"bag: {bag} ({sim:.2f} s of simulation); long bag: {long} ({long_sim:.1f} s of "
          f"simulation, recorded); median of {args.repeats} interleaved rounds; load "
          f"{os.getloadavg()[0]:.1f}")
    print(f"warm bag_to_rrd (columns):      {m['fast'] * 1e3:8.1f} ms = "
          f"{sim / m['fast']:7.1f}x real time")
    print(f"warm columnar=False (typestore): {m['ref'] * 1e3:7.1f} ms = "
          f"{sim / m['ref']:7.1f}x ({m['ref'] / m['fast']:.2f}x slower)")
    print(f"warm per-message (baseline):    {m['slow'] * 1e3:8.1f} ms = "
          f"{sim / m['slow']:7.1f}x ({m['slow'] / m['fast']:.1f}x slower)")
    for label, key, s in (("demo", "cold", sim), ("long", "long_cold", long_sim)):
        print(f"cold 'pe-ros replay --to-rrd' ({label}): {m[key] * 1e3:8.1f} ms = "
              f"{s / m[key]:7.1f}x real time; to its 'wrote' line {m[key + '_wrote'] * 1e3:.0f}"
              f" ms (of it the conversion {m[key + '_conv'] * 1e3:.0f} ms), exit "
              f"{(m[key] - m[key + '_wrote']) * 1e3:.0f} ms")
    print(f"floors: 'python -c pass' {m['pass'] * 1e3:.0f} ms, 'python -c \"import numpy\"' "
          f"{m['numpy'] * 1e3:.0f} ms, 'python -c \"import rerun\"' {m['rerun'] * 1e3:.0f} ms "
          f"(= {sim / m['rerun']:.1f}x at best on the demo bag, goal >= 50x); without the SDK's "
          f"Python layer, 'import numpy, pyarrow, rerun_bindings' {m['bindings'] * 1e3:.0f} ms "
          f"(= {sim / m['bindings']:.1f}x)")
    print(f"warm long bag (columns):        {m['long'] * 1e3:8.1f} ms = "
          f"{long_sim / m['long']:7.1f}x real time (goal >= 200x)")
    print(f"warm long bag, columnar=False:  {m['long_ref'] * 1e3:8.1f} ms = "
          f"{long_sim / m['long_ref']:7.1f}x ({m['long_ref'] / m['long']:.2f}x slower)")


if __name__ == "__main__":
    main()
