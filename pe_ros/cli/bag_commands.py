"""Bag commands: ``record`` (a rosbag2/MCAP bag of the live topics), ``replay`` (publish a
bag back, or convert it to ``.rrd``) and ``bag info`` / ``bag recover``."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..nodes.registry import ros_arguments
from ..time_units import seconds_from_nanos
from .skeleton import add_common_options, timestamped

#: the subcommands :func:`add_commands` adds
COMMANDS = ("record", "replay", "bag")


def add_commands(sub) -> None:  # type: ignore[no-untyped-def]
    """Add ``record``, ``replay`` and ``bag`` to the ``pe-ros`` subparsers ``sub``."""
    p = sub.add_parser("record", help="record pe_ros topics into a rosbag2/MCAP bag")
    p.add_argument("--topics", nargs="+", default=None, help="topics (default: all)")
    p.add_argument("--flush-period", type=float, default=1.0,
                   help="wall seconds between chunk flushes (bounds a SIGKILL's loss)")
    add_common_options(p)
    p.set_defaults(handler=record)
    p = sub.add_parser("replay", help="replay a bag live, or convert it to .rrd")
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0)
    p.add_argument("--loop", action="store_true")
    p.add_argument("--topics", nargs="+", default=None)
    p.add_argument("--start-offset", type=float, default=0.0, help="bag seconds to skip")
    p.add_argument("--start-paused", action="store_true",
                   help="start paused; type p + Enter to play/pause, Enter to step")
    p.add_argument("--to-rrd", type=Path, default=None,
                   help="convert to a Rerun recording instead of publishing")
    add_common_options(p)
    p.set_defaults(handler=replay)
    p = sub.add_parser("bag", help="inspect or recover a bag")
    p.add_argument("action", choices=["info", "recover"])
    p.add_argument("bag")
    p.add_argument("--output", type=Path, default=None, help="recovered bag folder")
    p.set_defaults(handler=bag)


def record(args: argparse.Namespace) -> int:
    """``pe-ros record``: run the recorder node into ``--output`` (default ``runs/bag-<time>``)
    until Ctrl-C; returns its exit status."""
    from ..nodes.recorder import main as recorder_main

    out = args.output or timestamped("bag")
    print(f"recording to {out} (Ctrl-C to stop)", file=sys.stderr)
    extra = {"topics": args.topics} if args.topics else {}
    return recorder_main(["recorder", *ros_arguments(dict(
        output=str(out), flush_period=args.flush_period, **extra))])


def replay(args: argparse.Namespace) -> int:
    """``pe-ros replay <bag>``: publish the bag live (on a terminal: p + Enter pauses or plays,
    Enter steps, q quits), or convert it offline with ``--to-rrd FILE``; returns 0."""
    if args.to_rrd is not None:
        return _to_rrd(args)
    import threading

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from ..nodes.common import init_ros, stop_on_signals
    from ..nodes.replayer import Replayer

    extra = {"topics": args.topics} if args.topics else {}
    with stop_on_signals() as stop:
        init_ros(ros_arguments(dict(bag=str(args.bag), rate=float(args.rate), loop=args.loop,
                                    start_offset=float(args.start_offset),
                                    start_paused=args.start_paused, **extra)))
        node = Replayer()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        if sys.stdin is not None and sys.stdin.isatty():
            def keys() -> None:
                for line in sys.stdin:
                    cmd = line.strip().lower()
                    if cmd == "p":
                        node.paused = not node.paused
                    elif cmd in ("", "s") and node.paused and node.pending is not None:
                        node._publish_pending()
                    elif cmd == "q":
                        node.finished = True
            threading.Thread(target=keys, daemon=True).start()
        try:
            while not stop and rclpy.ok() and not node.finished:
                executor.spin_once(timeout_sec=0.05)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            published = node.published
            node.close()
            node.destroy_node()
            executor.shutdown()        # before the context goes (see common.run_node)
            rclpy.try_shutdown()
    print(f"replayed {published} messages from {args.bag}")
    return 0


def _to_rrd(args: argparse.Namespace) -> int:
    import time

    from ..bags.to_rrd import bag_to_rrd

    _arrow_without_pandas()
    start = time.perf_counter()
    bar = None

    def progress(done: int, total: int) -> None:
        # tqdm (with importlib.metadata) costs ~0.2 s to import: a bar only for a conversion
        # that is still running after half a second
        nonlocal bar
        if bar is None:
            if args.quiet or time.perf_counter() - start < 0.5:
                return
            from tqdm import tqdm

            bar = tqdm(unit="msg", file=sys.stderr, desc="bag -> rrd")
        bar.total = total
        bar.update(done - bar.n)

    conv = bag_to_rrd(args.bag, args.to_rrd, progress=progress)
    if bar is not None:
        bar.close()
    speed = conv.sim_duration / conv.wall_time if conv.wall_time > 0 else float("inf")
    print(f"wrote {conv.output}: {conv.messages} messages, {conv.sim_duration:.2f} sim s "
          f"in {conv.wall_time:.2f} s ({speed:.0f}x real time)"
          + (" - the bag is truncated: converted up to its last complete record"
             if conv.truncated else ""))
    return 0


class _NoPandas:
    """An import finder that reports pandas as missing (see :func:`_arrow_without_pandas`)."""

    def find_spec(self, name: str, path: object = None, target: object = None) -> None:
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)


def _arrow_without_pandas() -> None:
    """Make pyarrow's one look for pandas in this process find none.

    pyarrow imports pandas at its first ``pa.array()`` call (to recognise pandas inputs), and
    Rerun's default blueprint makes that call: importing pandas was 1.9 s of a cold
    ``replay --to-rrd`` under load, more than the conversion. A conversion gives pyarrow numpy
    arrays and lists, never pandas objects, so the look is made here with pandas hidden;
    pyarrow remembers the answer, and ``import pandas`` works again afterwards. Only for this
    command: a process that wants ``Table.to_pandas()`` must not call it."""
    if "pandas" in sys.modules:
        return
    import pyarrow as pa

    finder = _NoPandas()
    sys.meta_path.insert(0, finder)
    try:
        pa.array([0])
    finally:
        sys.meta_path.remove(finder)


def bag(args: argparse.Namespace) -> int:
    """``pe-ros bag info <bag>`` (duration; per topic its type, count, latched, unknown or older
    definition) or ``pe-ros bag recover <bag>`` (:func:`pe_ros.bags.recover.recover`); returns
    0."""
    if args.action == "recover":
        from ..bags.recover import recover

        rec = recover(args.bag, args.output)
        state = "complete" if rec.complete else "truncated; kept every complete record"
        print(f"recovered {rec.messages} messages on {len(rec.topics)} topics into "
              f"{rec.output} (source {state})")
        return 0
    from ..bags.bag_reader import BagReader

    with BagReader(args.bag) as reader:
        dur = seconds_from_nanos(reader.end_nanos - reader.start_nanos)
        lines = [f"{args.bag}: {dur:.2f} s"]
        for t, i in sorted(reader.topics().items()):
            latched = any(q.durability.name == "TRANSIENT_LOCAL" for q in i.qos)
            lines.append(f"  {t:32s} {i.msgtype:40s} {i.count:7d}"
                         + ("  latched" if latched else "")
                         + ("" if i.decodable else "  (unknown)")
                         + ("" if i.same_definition else "  (older definition: not replayable)"))
        if reader.truncated:
            print(f"note: {reader.mcap_path.name} is truncated (no summary): counted up to its "
                  f"last complete record; 'pe-ros bag recover {args.bag}' writes a closed copy",
                  file=sys.stderr)
    return _print_lines(lines)


def _print_lines(lines: list[str]) -> int:
    """Print ``lines`` to stdout; a reader that stops early (``| head``) ends it quietly, exit
    0 (no BrokenPipeError traceback, none at interpreter exit either)."""
    try:
        for line in lines:
            print(line)
        sys.stdout.flush()
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())     # the exit-time flush must not fail again
    return 0
