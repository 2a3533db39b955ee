"""The parameter helper over the real ``set_parameters`` service: read-at-start parameters
are read_only (refused live, the restart hint in the descriptor), live ones are checked
(bounds also as descriptor ranges), applied in batches, and refused by the node's hook
without a change; a bad start value is one ValueError."""

import math

import pytest
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter

from pe_ros.nodes.fleet_sim import FleetSim
from pe_ros.nodes.parameters import at_least, greater_than, one_of, parameters_of

pytestmark = pytest.mark.ros


class Tunable(Node):
    def __init__(self, **kwargs) -> None:  # type: ignore[no-untyped-def]
        super().__init__("tunable", **kwargs)
        self.applied: list[dict] = []
        params = parameters_of(self, apply=self._apply, restart_hint="restart tunable")
        self.fixed = params.declare("fixed", 3, "read at start")
        self.rate = params.declare("rate", 1.0, "a live rate", check=greater_than(0),
                                   live=True)
        self.mode = params.declare("mode", "a", "a live mode", check=one_of("a", "b", "c"),
                                   live=True)
        self.veto = params.declare("veto", False, "makes the hook refuse", live=True)

    def _apply(self, changes: dict) -> str | None:
        if changes.get("veto"):
            return "vetoed by the node"
        self.applied.append(changes)
        self.rate = changes.get("rate", self.rate)
        return None


def _set(ros, client, **values):  # type: ignore[no-untyped-def]
    req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                            for k, v in values.items()])
    return ros.call(client, req).results


def test_live_changes_are_checked_applied_or_refused_with_the_reason(ros) -> None:
    node = ros.add(Tunable(context=ros.context))
    setter = ros.node("setter").create_client(SetParameters, "/tunable/set_parameters")

    (r,) = _set(ros, setter, fixed=4)
    assert not r.successful and r.reason == "Trying to set a read-only parameter: fixed."
    (r,) = _set(ros, setter, rate=-1.0)                # below the descriptor's range
    assert not r.successful and "rate" in r.reason
    (r,) = _set(ros, setter, rate=0.0)                 # in the closed range, > 0 refuses
    assert not r.successful and r.reason == "rate must be > 0, got 0.0"
    (r,) = _set(ros, setter, mode="z")
    assert not r.successful and r.reason == "mode must be one of a | b | c, got 'z'"
    (r,) = _set(ros, setter, veto=True)
    assert not r.successful and r.reason == "vetoed by the node"
    assert node.applied == [] and node.get_parameter("fixed").value == 3
    assert node.get_parameter("rate").value == 1.0 and node.get_parameter("veto").value is False

    (r,) = _set(ros, setter, rate=2.5)
    assert r.successful
    assert node.applied == [{"rate": 2.5}] and node.rate == 2.5
    assert node.get_parameter("rate").value == 2.5
    (r,) = _set(ros, setter, use_sim_time=False)        # not the helper's: left to rclpy
    assert r.successful and node.applied == [{"rate": 2.5}]

    parameters_of(node).report({"rate": 7.0, "mode": "a"})   # no check, no hook
    assert node.get_parameter("rate").value == 7.0 and node.applied == [{"rate": 2.5}]


def test_descriptors_carry_the_description_range_and_the_start_only_note(ros) -> None:
    """Catches descriptors without read_only / ranges (what ``ros2 param describe`` and
    rqt_reconfigure show) and a restart hint that got lost."""
    ros.add(Tunable(context=ros.context))
    client = ros.node("describer").create_client(DescribeParameters,
                                                 "/tunable/describe_parameters")
    (fixed, rate, mode) = ros.call(client, DescribeParameters.Request(
        names=["fixed", "rate", "mode"])).descriptors
    assert fixed.description == "read at start" and fixed.type == ParameterType.PARAMETER_INTEGER
    assert fixed.read_only and fixed.additional_constraints == \
        "read at start only (restart tunable)"
    assert rate.description == "a live rate" and not rate.read_only
    assert rate.additional_constraints == "> 0"
    (rng,) = rate.floating_point_range
    assert rng.from_value == 0.0 and rng.to_value == math.inf and not rate.integer_range
    assert mode.additional_constraints == "one of a | b | c" and not mode.read_only


def test_a_bad_start_value_is_one_value_error(ros) -> None:
    with pytest.raises(ValueError, match=r"^rate must be > 0, got -1.0$"):
        Tunable(context=ros.context, parameter_overrides=[Parameter("rate", value=-1.0)])
    assert at_least(1)(0) == "must be >= 1, got 0" and at_least(1)(1) is None


def test_a_node_refuses_live_changes_of_what_it_reads_at_start(ros, tmp_path) -> None:
    ros.add(FleetSim(context=ros.context, parameter_overrides=[
        Parameter("scenario", value="chapter2_one_target")]))
    setter = ros.node("setter").create_client(SetParameters, "/fleet_sim/set_parameters")
    for name, value in (("real_time_factor", 3.0), ("scenario", "demo")):
        (r,) = _set(ros, setter, **{name: value})
        assert not r.successful and "read-only" in r.reason
