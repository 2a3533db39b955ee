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
import sys

from ..bags import BagError
from . import bag_commands, live, solve
from .skeleton import EXIT_BAD_INPUT


def build_parser(*, only_bags: bool = False) -> argparse.ArgumentParser:
    """The ``pe-ros`` argument parser; each subcommand sets ``handler(args) -> int``.
    ``only_bags``: just ``record``, ``replay`` and ``bag`` (the ``solve`` subcommands import
    every solver module to build their arguments, seconds a bag conversion does not need)."""
    parser = argparse.ArgumentParser(prog="pe-ros", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    if only_bags:
        bag_commands.add_commands(sub)
        return parser
    live.add_commands(sub)             # demo, launch, run
    bag_commands.add_commands(sub)     # record, replay, bag
    live.add_scenarios_command(sub)
    solve.add_commands(sub)            # solve <solver>
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``pe-ros`` and ``python -m pe_ros.cli``: run the subcommand of ``argv``
    (default ``sys.argv[1:]``) and return its exit status; bad input (ScenarioError, ValueError,
    BagError) prints one ``error:`` line and returns 2."""
    argv = sys.argv[1:] if argv is None else argv
    only_bags = bool(argv) and argv[0] in bag_commands.COMMANDS
    args = build_parser(only_bags=only_bags).parse_args(argv)
    try:
        return int(args.handler(args))
    except (ValueError, BagError) as exc:   # ScenarioError, bag and solver input errors
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


__all__ = ["EXIT_BAD_INPUT", "build_parser", "main"]
