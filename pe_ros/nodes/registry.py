"""The one list of pe_ros's ROS nodes, and how to start them.

``NODES`` maps each node name (console script, ``ros2 run pe_ros <name>``, ``pe-ros run
<name>``, the key of ``pe-ros launch``'s parameters) to ``"module:Class"``; every node module
has a uniform ``main(args)``. setup.py, :mod:`pe_ros.launch` and the command line read it.

This file imports nothing but the standard library and nothing relative: setup.py runs it
with :func:`runpy.run_path` at build time (colcon or pip), without rclpy or pe_ros.
"""

from __future__ import annotations

import importlib
import numbers
from collections.abc import Mapping

#: node name -> "module:Class" (order: as ``pe-ros run`` lists them)
NODES: dict[str, str] = {
    "flow_field_server": "pe_ros.nodes.flow_field_server:FlowFieldServer",
    "fleet_sim": "pe_ros.nodes.fleet_sim:FleetSim",
    "planner": "pe_ros.nodes.planner:Planner",
    "rerun_bridge": "pe_ros.nodes.rerun_bridge:RerunBridge",
    "rviz_markers": "pe_ros.nodes.rviz_markers:RvizMarkers",
    "run_monitor": "pe_ros.nodes.run_monitor:RunMonitor",
    "gtddp_controller": "pe_ros.nodes.gtddp_controller:GtddpController",
    "recorder": "pe_ros.nodes.recorder:Recorder",
    "replayer": "pe_ros.nodes.replayer:Replayer",
}

#: the order ``pe-ros launch`` starts the nodes it needs in: the recorder first (it sees
#: every topic from its start), fleet_sim last (it waits for the others by name)
LAUNCH_ORDER = ("recorder", "flow_field_server", "planner", "rerun_bridge", "rviz_markers",
                "gtddp_controller", "fleet_sim")

#: nodes that keep what they receive (their class has ``drain_on_stop = True``): a launch
#: stops them last, after the publishers
DRAINING_NODES = ("recorder", "rerun_bridge")


def module_of(name: str) -> str:
    """``"pe_ros.nodes.<name>"``; KeyError for an unknown node."""
    return NODES[name].partition(":")[0]


def node_class(name: str) -> type:
    """Import the node's module (rclpy and all) and return its class."""
    module, _, cls = NODES[name].partition(":")
    return getattr(importlib.import_module(module), cls)  # type: ignore[no-any-return]


def console_scripts() -> list[str]:
    """setup.py entry points: ``"<name> = <module>:main"`` for every node."""
    return [f"{name} = {module_of(name)}:main" for name in NODES]


def ros_value(value: object) -> str:
    """A parameter value as ``-p name:=<value>`` takes it (a YAML scalar or flow list):
    bools ``true``/``false``, numbers as Python prints them, strings single-quoted so that
    ``'1'``, ``'true'`` or ``'[a]'`` stay strings, lists and tuples as ``[v, ...]`` (an
    empty list has no element type for ROS to infer: leave such a parameter out)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(ros_value(v) for v in value) + "]"
    return "'" + str(value).replace("'", "''") + "'"


def ros_arguments(params: Mapping[str, object], *, log_level: str | None = None) -> list[str]:
    """``["--ros-args", ("--log-level", level,) "-p", "name:=value", ...]`` for a node's
    command line (``python -m pe_ros.nodes.<name>``) or ``rclpy.init(args=...)``."""
    args = ["--ros-args"]
    if log_level is not None:
        args += ["--log-level", log_level]
    for name, value in params.items():
        args += ["-p", f"{name}:={ros_value(value)}"]
    return args
