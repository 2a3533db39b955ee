"""The argument skeleton every ``pe-ros`` subcommand shares, and the exit status of bad
input."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

EXIT_BAD_INPUT = 2


def add_common_options(p: argparse.ArgumentParser) -> None:
    """Add the options every subcommand shares: ``--output``, ``--quiet`` and ``--log-level``."""
    p.add_argument("--output", type=Path, default=None,
                   help="output folder (default: runs/<scenario>-<time>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--log-level", default="warn", choices=["debug", "info", "warn", "error"],
                   help="ROS log level of the nodes (default: warn)")


def add_live_options(p: argparse.ArgumentParser) -> None:
    """Add the options of live runs (``demo``, ``launch``): in-process, Rerun bridge and viewers,
    real-time factor, wall-clock timeout [s] and recording."""
    p.add_argument("--in-process", action="store_true", help="all nodes in this process")
    p.add_argument("--no-rerun", action="store_true", help="do not start the Rerun bridge")
    p.add_argument("--no-markers", action="store_true",
                   help="do not start rviz_markers (/pe/markers for RViz / Foxglove)")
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
    p.add_argument("--namespace", default="", metavar="NS",
                   help="run every node under /NS (topics /NS/pe/..., /NS/<id>/cmd_vel, "
                        "/NS/clock): two runs in one ROS domain stay apart")
    p.add_argument("--params-file", type=Path, default=None, metavar="YAML",
                   help="ROS parameter file for every node (e.g. a copy of "
                        "config/params/pe_ros.yaml)")
    p.add_argument("--use-sim-time", action="store_true",
                   help="every node but fleet_sim (the clock's source) takes its time from "
                        "/clock")


def timestamped(name: str) -> Path:
    """``runs/<name>-<local time>``: the default output folder."""
    return Path("runs") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
