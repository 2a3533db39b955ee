"""The one node registry: it names real node classes, setup.py and the launcher read it
without ROS, and the ROS arguments it builds reach a real node with their types."""

import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.parameter import Parameter

from pe_ros.nodes.registry import (
    DRAINING_NODES,
    LAUNCH_ORDER,
    NODES,
    console_scripts,
    module_of,
    node_class,
    ros_arguments,
)

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", sorted(NODES))
def test_every_entry_is_a_node_class_with_a_uniform_main(name: str) -> None:
    import importlib

    from rclpy.node import Node

    assert module_of(name) == f"pe_ros.nodes.{name}"
    assert issubclass(node_class(name), Node)
    assert callable(importlib.import_module(module_of(name)).main)


def test_launch_lists_are_registered_names() -> None:
    assert set(LAUNCH_ORDER) <= set(NODES) and LAUNCH_ORDER[-1] == "fleet_sim"
    drains = {n for n in NODES if getattr(node_class(n), "drain_on_stop", False)}
    assert set(DRAINING_NODES) == drains


def test_setup_py_takes_the_console_scripts_from_the_registry_without_ros() -> None:
    # what colcon (colcon-python-setup-py) and pip do: run setup.py up to its configuration
    code = ("import sys\n"
            "from distutils.core import run_setup\n"
            "d = run_setup('setup.py', script_args=('--dry-run',), stop_after='config')\n"
            "print(repr(d.entry_points['console_scripts']))\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'pe_ros')))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    scripts, imported = out.stdout.strip().splitlines()[-2:]
    assert eval(scripts) == [*console_scripts(), "pe-ros = pe_ros.cli:main"]
    assert imported == "[]"


@pytest.mark.ros
def test_ros_arguments_reach_a_node_with_their_types() -> None:
    import rclpy
    from rclpy.node import Node

    values = {"name": "1", "flag": True, "rate": 1.5, "count": 3, "ids": ["a", "b'c"],
              "path": "/tmp/a b.yaml", "word": "true", "small": 1e-5}
    args = ros_arguments(values, log_level="warn")
    assert args[:3] == ["--ros-args", "--log-level", "warn"]
    context = rclpy.Context()
    rclpy.init(args=args, context=context)
    try:
        node = Node("typed", context=context)
        defaults = {"name": "", "flag": False, "rate": 0.0, "count": 0,
                    "ids": Parameter.Type.STRING_ARRAY, "path": "", "word": "", "small": 0.0}
        got = {k: node.declare_parameter(k, d).value for k, d in defaults.items()}
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    assert got == values
