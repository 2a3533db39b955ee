"""ROS 2 nodes of pe_ros: thin wrappers that turn parameters into core objects, messages
into core types, call the core, and publish the results. One node per module, each with a
uniform ``main()``; :mod:`pe_ros.nodes.registry` lists them (``NODES``: name ->
``"module:Class"``), :mod:`pe_ros.nodes.parameters` declares and guards their parameters."""

from .registry import NODES

__all__ = ["NODES"]
