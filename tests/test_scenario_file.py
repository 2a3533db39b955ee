"""Scenario files: every bundled one loads; broken ones name the field."""

import pytest

from pe_ros import scenario_file
from pe_ros.resources import bundled_scenarios

GOOD = """
name: ok
dimension: 2
domain: {lower: [0, 0], upper: [10, 10]}
flow: {model: uniform, velocity: [0.1, 0.0]}
vehicles:
  - {id: p1, role: pursuer, position: [1, 1], max_speed: 1.0}
  - {id: e1, role: evader, position: [5, 5], max_speed: 0.5, behaviour: stationary}
"""


@pytest.mark.parametrize("name", sorted(bundled_scenarios()))
def test_bundled_scenarios_load(name: str) -> None:
    sc = scenario_file.load(name)
    assert sc.pursuers and sc.evaders
    assert sc.flow.dimension == sc.dimension == sc.domain.dimension


@pytest.mark.parametrize("old,new,field", [
    ("max_speed: 1.0", "max_speed: -1.0", "vehicles[0].max_speed"),
    ("max_speed: 1.0", "max_speed: .nan", "vehicles[0].max_speed"),
    ("position: [1, 1]", "position: [1, 1, 1]", "vehicles[0].position"),
    ("position: [1, 1]", "position: [11, 1]", "vehicles[0].position"),
    ("model: uniform,", "model: tornado,", "flow.model"),
    ("velocity: [0.1, 0.0]", "speed: 1", "flow.velocity"),
    ("role: pursuer", "role: referee", "vehicles[0].role"),
    ("behaviour: stationary", "behaviour: {type: dance}", "vehicles[1].behaviour.type"),
    ("id: e1", "id: p1", "vehicles[1].id"),
    ("dimension: 2", "dimension: 4", "dimension"),
    ("upper: [10, 10]", "upper: [-1, 10]", "domain"),
    ("name: ok", "name: ok\ncolour: red", "colour"),
])
def test_errors_name_the_field(old: str, new: str, field: str) -> None:
    text = GOOD.replace(old, new)
    assert text != GOOD
    with pytest.raises(scenario_file.ScenarioError) as info:
        scenario_file.parse(text, source="bad.yaml")
    assert info.value.field == field
    assert str(info.value).startswith(f"bad.yaml: {field}: ")


def test_unsafe_flow_expression_is_rejected_not_evaluated() -> None:
    text = GOOD.replace("{model: uniform, velocity: [0.1, 0.0]}",
                        "{model: uniform_time_varying, velocity: [\"__import__('os')\", '0']}")
    with pytest.raises(scenario_file.ScenarioError) as info:
        scenario_file.parse(text)
    assert info.value.field == "flow.velocity"


def test_invalid_yaml_names_the_line() -> None:
    with pytest.raises(scenario_file.ScenarioError, match="line"):
        scenario_file.parse("a: [1, 2\nb: 3\n")
