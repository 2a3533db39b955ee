"""``pe-ros``: the command line of pe_ros.

    pe-ros demo                       the default live scenario, headless, outputs in runs/
    pe-ros launch <scenario>          all nodes as processes (--in-process: one process)
    pe-ros run <node> [ROS args]      one node, like `ros2 run pe_ros <node>`
    pe-ros scenarios                  list bundled scenarios
    pe-ros solve <solver> ...         offline solvers without ROS (relay, linear-game, ...)

Every subcommand shares one argument skeleton (--output, --quiet, --log-level). Bad
input prints one line "error: <file>: <field>: <problem>" and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .bags import BagError

EXIT_BAD_INPUT = 2


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--output", type=Path, default=None,
                   help="output folder (default: runs/<scenario>-<time>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--log-level", default="warn", choices=["debug", "info", "warn", "error"],
                   help="ROS log level of the nodes (default: warn)")


def _live(p: argparse.ArgumentParser) -> None:
    p.add_argument("--in-process", action="store_true", help="all nodes in this process")
    p.add_argument("--no-rerun", action="store_true", help="do not start the Rerun bridge")
    p.add_argument("--spawn-viewer", action="store_true", help="open the native Rerun viewer")
    p.add_argument("--serve-viewer", action="store_true", help="serve a headless web viewer")
    p.add_argument("--bind", default="127.0.0.1", help="address of the served viewer")
    p.add_argument("--web-port", type=int, default=9090)
    p.add_argument("--grpc-port", type=int, default=9876)
    p.add_argument("--rtf", type=float, default=None,
                   help="real-time factor (0 = as fast as possible; default: the scenario's)")
    p.add_argument("--timeout", type=float, default=600.0, help="wall-clock limit [s]")
    p.add_argument("--record", nargs="?", const="", default=None, metavar="BAG",
                   help="also record every topic (default BAG: <output>/bag)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pe-ros", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="run the default live scenario headless")
    _common(p)
    _live(p)
    p = sub.add_parser("launch", help="run a scenario live, all nodes")
    p.add_argument("scenario", help="bundled scenario name or YAML file")
    _common(p)
    _live(p)
    p = sub.add_parser("run", help="run one node", add_help=False)
    p.add_argument("node")
    p.add_argument("ros_args", nargs=argparse.REMAINDER)
    p = sub.add_parser("record", help="record pe_ros topics into a rosbag2/MCAP bag")
    p.add_argument("--topics", nargs="+", default=None, help="topics (default: all)")
    p.add_argument("--flush-period", type=float, default=1.0,
                   help="wall seconds between chunk flushes (bounds a SIGKILL's loss)")
    _common(p)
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
    _common(p)
    p = sub.add_parser("bag", help="inspect or recover a bag")
    p.add_argument("action", choices=["info", "recover"])
    p.add_argument("bag")
    p.add_argument("--output", type=Path, default=None, help="recovered bag folder")
    p = sub.add_parser("scenarios", help="list bundled scenarios")
    p = sub.add_parser("solve", help="offline solvers (no ROS)")
    solvers = p.add_subparsers(dest="solver", required=True)
    for name, module in _available_solvers().items():
        sp = solvers.add_parser(name, help=(module.__doc__ or "").strip().splitlines()[0])
        module.add_arguments(sp)
        sp.add_argument("--json", action="store_true", help="print the result as JSON")
        sp.add_argument("--plot", type=Path, default=None, help="draw figures into FILE")
        _common(sp)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "scenarios":
            return _scenarios()
        if args.command == "run":
            return _run_node(args.node, args.ros_args)
        if args.command == "solve":
            return _solve(args)
        if args.command == "record":
            return _record(args)
        if args.command == "replay":
            return _replay(args)
        if args.command == "bag":
            return _bag(args)
        return _launch(args, "demo" if args.command == "demo" else args.scenario)
    except (ValueError, BagError) as exc:   # ScenarioError, bag and solver input errors
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _scenarios() -> int:
    from .resources import bundled_scenarios
    from .scenario_file import load

    for name, path in bundled_scenarios().items():
        sc = load(str(path))
        print(f"{name:28s} {sc.description}")
    return 0


def _run_node(node: str, ros_args: list[str]) -> int:
    import importlib

    from .nodes import NODE_MODULES

    if node not in NODE_MODULES:
        print(f"error: unknown node {node!r}; nodes: {', '.join(NODE_MODULES)}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    module = importlib.import_module(NODE_MODULES[node])
    return int(module.main([node, *ros_args]) or 0)


def _default_output(name: str) -> Path:
    return Path("runs") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"


def _launch(args: argparse.Namespace, scenario: str) -> int:
    from .launch import LaunchOptions, launch
    from .scenario_file import load, resolve

    sc = load(str(resolve(scenario)))
    out = args.output or _default_output(sc.name)
    opts = LaunchOptions(
        output_dir=out, in_process=args.in_process, rerun=not args.no_rerun,
        spawn_viewer=args.spawn_viewer, serve_viewer=args.serve_viewer,
        bind_address=args.bind, web_port=args.web_port, grpc_port=args.grpc_port,
        real_time_factor=args.rtf, wall_timeout=args.timeout, progress=not args.quiet,
        log_level=args.log_level,
        record=None if args.record is None else Path(args.record or out / "bag"),
    )
    result = launch(scenario, opts)
    print(result.message)
    if result.summary_path is not None:
        summary = json.loads(result.summary_path.read_text())
        for c in summary["captures"]:
            print(f"  t = {c['time']:7.3f} s  {c['pursuer']} captured {c['evader']}")
        print(f"  status: {summary['status']}, end time {summary['end_time']:.3f} s")
    if result.rrd_path is not None:
        print(f"  rerun recording: {result.rrd_path}  (view: rerun {result.rrd_path})")
    return result.returncode


def _ros_params(**params: object) -> list[str]:
    args = ["--ros-args"]
    for k, v in params.items():
        if isinstance(v, (list, tuple)):
            v = "[" + ",".join(f"'{x}'" for x in v) + "]"
        elif isinstance(v, bool):
            v = str(v).lower()
        args += ["-p", f"{k}:={v}"]
    return args


def _record(args: argparse.Namespace) -> int:
    from .nodes.recorder import main as recorder_main

    out = args.output or Path("runs") / f"bag-{time.strftime('%Y%m%d-%H%M%S')}"
    print(f"recording to {out} (Ctrl-C to stop)", file=sys.stderr)
    extra = {"topics": args.topics} if args.topics else {}
    return recorder_main(["recorder", *_ros_params(output=str(out),
                                                   flush_period=args.flush_period, **extra)])


def _replay(args: argparse.Namespace) -> int:
    if args.to_rrd is not None:
        from tqdm import tqdm

        from .bags.to_rrd import bag_to_rrd

        bar = tqdm(unit="msg", disable=args.quiet, file=sys.stderr, desc="bag -> rrd")

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        conv = bag_to_rrd(args.bag, args.to_rrd, progress=progress)
        bar.close()
        speed = conv.sim_duration / conv.wall_time if conv.wall_time > 0 else float("inf")
        print(f"wrote {conv.output}: {conv.messages} messages, {conv.sim_duration:.2f} sim s "
              f"in {conv.wall_time:.2f} s ({speed:.0f}x real time)")
        return 0
    import threading

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from .nodes.common import init_ros, stop_on_signals
    from .nodes.replayer import Replayer

    extra = {"topics": args.topics} if args.topics else {}
    with stop_on_signals() as stop:
        init_ros(_ros_params(bag=str(args.bag), rate=float(args.rate), loop=args.loop,
                             start_offset=float(args.start_offset),
                             start_paused=args.start_paused, **extra))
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
            rclpy.try_shutdown()
    print(f"replayed {published} messages from {args.bag}")
    return 0


def _bag(args: argparse.Namespace) -> int:
    if args.action == "recover":
        from .bags.recover import recover

        rec = recover(args.bag, args.output)
        state = "complete" if rec.complete else "truncated; kept every complete record"
        print(f"recovered {rec.messages} messages on {len(rec.topics)} topics into "
              f"{rec.output} (source {state})")
        return 0
    from .bags.bag_reader import BagReader

    with BagReader(args.bag) as reader:
        dur = (reader.end_nanos - reader.start_nanos) * 1e-9
        print(f"{args.bag}: {dur:.2f} s")
        for t, i in sorted(reader.topics().items()):
            latched = any(q.durability.name == "TRANSIENT_LOCAL" for q in i.qos)
            print(f"  {t:32s} {i.msgtype:40s} {i.count:7d}"
                  + ("  latched" if latched else "") + ("" if i.decodable else "  (unknown)")
                  + ("" if i.same_definition else "  (older definition: not replayable)"))
    return 0


def _available_solvers() -> dict:
    """Solver modules that import; a broken one is reported when it is used, so that it
    cannot take the rest of the command line down."""
    import importlib
    import types

    from .solvers import SOLVERS

    found = {}
    for name, module in SOLVERS.items():
        try:
            found[name] = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name == module:          # not written yet: no subcommand
                continue
            found[name] = _broken_solver(name, exc, types)
        except Exception as exc:  # noqa: BLE001 - reported when the solver is used
            found[name] = _broken_solver(name, exc, types)
    return found


def _broken_solver(name: str, exc: Exception, types):  # type: ignore[no-untyped-def]
    mod = types.ModuleType(name, f"{name} solver (unavailable: {exc})")

    def add_arguments(p: argparse.ArgumentParser) -> None:
        p.add_argument("rest", nargs=argparse.REMAINDER)

    def run(args: argparse.Namespace) -> int:
        print(f"error: solver {name} is unavailable: {type(exc).__name__}: {exc}",
              file=sys.stderr)
        return 1

    mod.add_arguments, mod.run = add_arguments, run
    return mod


def _solve(args: argparse.Namespace) -> int:
    return int(_available_solvers()[args.solver].run(args))


if __name__ == "__main__":
    sys.exit(main())
