"""Live commands: ``demo``, ``launch`` (every node of a scenario), ``run`` (one node) and
``scenarios`` (the bundled ones)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..nodes.registry import NODES, module_of
from .skeleton import EXIT_BAD_INPUT, add_common_options, add_live_options, timestamped


def add_commands(sub) -> None:  # type: ignore[no-untyped-def]
    """Add ``demo``, ``launch`` and ``run`` to the ``pe-ros`` subparsers ``sub``."""
    p = sub.add_parser("demo", help="run the default live scenario headless")
    add_common_options(p)
    add_live_options(p)
    p.set_defaults(handler=lambda args: launch_scenario(args, "demo"))
    p = sub.add_parser("launch", help="run a scenario live, all nodes")
    p.add_argument("scenario", help="bundled scenario name or YAML file")
    add_common_options(p)
    add_live_options(p)
    p.set_defaults(handler=lambda args: launch_scenario(args, args.scenario))
    p = sub.add_parser("run", help="run one node", add_help=False)
    p.add_argument("node")
    p.add_argument("ros_args", nargs=argparse.REMAINDER)
    p.set_defaults(handler=lambda args: run_node(args.node, args.ros_args))


def add_scenarios_command(sub) -> None:  # type: ignore[no-untyped-def]
    """Add ``scenarios`` to the ``pe-ros`` subparsers ``sub``."""
    sub.add_parser("scenarios", help="list bundled scenarios").set_defaults(
        handler=lambda args: scenarios())


def scenarios() -> int:
    """``pe-ros scenarios``: print the name and description of each bundled scenario; returns 0."""
    from ..resources import bundled_scenarios
    from ..scenario_file import load

    for name, path in bundled_scenarios().items():
        sc = load(str(path))
        print(f"{name:28s} {sc.description}")
    return 0


def run_node(node: str, ros_args: list[str]) -> int:
    """``pe-ros run <node> [ROS args]``: the node's ``main`` as ``ros2 run pe_ros <node>`` calls
    it; returns its exit status, 2 for an unknown node."""
    import importlib

    if node not in NODES:
        print(f"error: unknown node {node!r}; nodes: {', '.join(NODES)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    module = importlib.import_module(module_of(node))
    return int(module.main([node, *ros_args]) or 0)


def launch_scenario(args: argparse.Namespace, scenario: str) -> int:
    """``pe-ros demo`` / ``pe-ros launch <scenario>``: :func:`pe_ros.launch.launch` with the
    command-line options, then print the captures, the final status and where the .rrd is; returns
    the launch's exit status (0: the run finished)."""
    from ..launch import launch
    from ..scenario_file import load, resolve

    sc = load(str(resolve(scenario)))
    out = args.output or timestamped(sc.name)
    try:
        opts = _options(args, out)
    except ValueError as exc:
        print(f"error: --namespace: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if opts.params_file is not None and not opts.params_file.is_file():
        print(f"error: --params-file: {opts.params_file}: no such file", file=sys.stderr)
        return EXIT_BAD_INPUT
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


def _options(args: argparse.Namespace, out: Path):  # type: ignore[no-untyped-def]
    """The :class:`~pe_ros.launch.LaunchOptions` of the live options ``args`` (ValueError for a
    bad ``--namespace``)."""
    from ..launch import LaunchOptions

    return LaunchOptions(
        output_dir=out, in_process=args.in_process, rerun=not args.no_rerun,
        markers=not args.no_markers,
        spawn_viewer=args.spawn_viewer, serve_viewer=args.serve_viewer,
        bind_address=args.bind, web_port=args.web_port, grpc_port=args.grpc_port,
        real_time_factor=args.rtf, wall_timeout=args.timeout, progress=not args.quiet,
        log_level=args.log_level,
        record=None if args.record is None else Path(args.record or out / "bag"),
        namespace=args.namespace, use_sim_time=args.use_sim_time,
        params_file=None if args.params_file is None else args.params_file.absolute(),
    )
