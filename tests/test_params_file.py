"""The shipped parameter file (config/params/pe_ros.yaml): every key is a parameter its node
declares, and ``--params-file`` sets it (issue 16)."""

from pathlib import Path

import pytest
import yaml
from rclpy.parameter import Parameter

from pe_ros.nodes.parameters import parameters_of
from pe_ros.nodes.registry import node_class

pytestmark = pytest.mark.ros

FILE = Path(__file__).parents[1] / "config" / "params" / "pe_ros.yaml"


def _sections() -> dict[str, dict]:
    data = yaml.safe_load(FILE.read_text())
    return {key.rsplit("/", 1)[-1]: body["ros__parameters"] for key, body in data.items()
            if key != "/**"}


@pytest.mark.parametrize("node", sorted(_sections()))
def test_every_key_is_declared_and_taken_from_the_file(ros, node: str, tmp_path: Path) -> None:
    """Catches a stale or misspelt key (ROS ignores a parameter a node does not declare, so
    the file would silently do nothing) and a value of the wrong type. Each value is changed
    from its default (bools flipped, numbers doubled, strings suffixed), so the node must
    really have read the file."""
    wanted = {}
    for k, v in _sections()[node].items():
        wanted[k] = (not v) if isinstance(v, bool) else v * 2 if isinstance(v, (int, float)) \
            else f"{v}_x"
    if "frame_id" in wanted:
        wanted["frame_id"] = "map"
    if "base_frame" in wanted:
        wanted["base_frame"] = "{id}/base_footprint"
    if "lockstep" in wanted:
        wanted["lockstep"] = "true"
    edited = tmp_path / "params.yaml"
    edited.write_text(yaml.safe_dump({f"/**/{node}": {"ros__parameters": wanted}}))
    needs = {"fleet_sim": "scenario", "flow_field_server": "scenario", "planner": "scenario"}
    overrides = [Parameter("scenario", value="chapter2_one_target")] if node in needs else []
    overrides += {"recorder": [Parameter("output", value=str(tmp_path / "bag"))],
                  "rerun_bridge": [Parameter("rrd_path", value="")],
                  "run_monitor": [Parameter("output_dir", value=str(tmp_path))]}.get(node, [])
    n = ros.add(node_class(node)(context=ros.context, parameter_overrides=overrides,
                                 cli_args=["--ros-args", "--params-file", str(edited)]))
    declared = parameters_of(n).checks
    assert set(wanted) <= set(declared), set(wanted) - set(declared)
    assert {k: n.get_parameter(k).value for k in wanted} == wanted


def test_the_file_holds_the_defaults(tmp_path: Path) -> None:
    """Catches a shipped file whose values drifted from the nodes' defaults (the file says it
    lists them): the defaults are read from a node in this process."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=None)
    try:
        for node, values in _sections().items():
            overrides = {"fleet_sim": [Parameter("scenario", value="chapter2_one_target")],
                         "flow_field_server": [Parameter("scenario",
                                                         value="chapter2_one_target")],
                         "planner": [Parameter("scenario", value="chapter2_one_target")],
                         "recorder": [Parameter("output", value=str(tmp_path / "bag"))],
                         "rerun_bridge": [Parameter("rrd_path", value="")],
                         "run_monitor": [Parameter("output_dir", value="/tmp")]}.get(node, [])
            n = node_class(node)(context=ctx, parameter_overrides=overrides)
            try:
                assert {k: n.get_parameter(k).value for k in values} == values, node
            finally:
                close = getattr(n, "close", None)
                if close is not None:
                    close()
                n.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
