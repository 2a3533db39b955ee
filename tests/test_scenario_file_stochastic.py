"""Scenario files with a stochastic flow (``flow.diffusion``, eq. 126) and ``simulation.seed``:
the three diffusion models parse into the G they describe; broken ones name the field, and
the command line prints that one line and exits 2."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pe_ros import scenario_file
from pe_ros.core.flow.stochastic_flow import (
    AffineDiffusion,
    ConstantDiffusion,
    ExpressionDiffusion,
    StochasticFlow,
)

BASE = """
name: noisy
dimension: 2
domain: {lower: [0, 0], upper: [30, 30]}
flow:
  model: affine
  A: [[0.2, 0.3], [-0.15, 0.1]]
  center: [15.0, 15.0]
  diffusion: DIFFUSION
simulation: {seed: 7}
vehicles:
  - {id: p1, role: pursuer, position: [12, 12], max_speed: 3.0}
  - {id: e1, role: evader, position: [14, 14], max_speed: 1.0, behaviour: stationary}
"""


def _parse(diffusion: str, **replace: str):
    text = BASE.replace("DIFFUSION", diffusion)
    for old, new in replace.items():
        text = text.replace(old, new)
    return scenario_file.parse(text, source="noisy.yaml")


def test_the_three_diffusion_models_give_the_g_they_describe() -> None:
    """Catches a parser that drops the diffusion (a deterministic flow), swaps G0 and G1,
    or reads the expression matrix transposed."""
    x = np.array([[2.0, 3.0]])
    sc = _parse("{model: constant, B: [[0.25, 0.0], [0.0, 0.1]]}")
    assert isinstance(sc.flow, StochasticFlow) and sc.flow.is_stochastic
    assert isinstance(sc.flow.diffusion, ConstantDiffusion)
    np.testing.assert_array_equal(sc.flow.diffusion.matrix(x, 0.0)[0], [[0.25, 0.0], [0.0, 0.1]])
    assert sc.simulation.seed == 7
    # the mean field is the drift: deterministic consumers see eq. (130)'s F
    np.testing.assert_allclose(sc.flow.velocity(x, 0.0),
                               (x - 15.0) @ np.array([[0.2, 0.3], [-0.15, 0.1]]).T)
    sc = _parse("{model: affine, G0: [[0.1, 0.0], [0.0, 0.1]], "
                "G1: [[[0.01, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 0.02]]]}")
    assert isinstance(sc.flow.diffusion, AffineDiffusion)
    np.testing.assert_allclose(sc.flow.diffusion.matrix(x, 0.0)[0],
                               [[0.1 + 0.01 * 2.0, 0.0], [0.0, 0.1 + 0.02 * 3.0]])
    sc = _parse('{model: expression, G: [["0.25", "0"], ["0.05", "0.1*x"]]}')
    assert isinstance(sc.flow.diffusion, ExpressionDiffusion)
    np.testing.assert_allclose(sc.flow.diffusion.matrix(x, 0.0)[0], [[0.25, 0.0], [0.05, 0.2]])
    # a non-square G (d = 2, m = 1) is allowed
    sc = _parse("{model: constant, B: [[0.25], [0.1]]}")
    assert sc.flow.noise_dimension == 1


def test_without_diffusion_the_flow_stays_deterministic_and_the_seed_defaults_to_0() -> None:
    """Catches a parser that wraps every flow (changing deterministic runs) or requires a
    seed."""
    text = BASE.replace("  diffusion: DIFFUSION\n", "").replace("simulation: {seed: 7}\n", "")
    sc = scenario_file.parse(text)
    assert not sc.flow.is_stochastic and sc.simulation.seed == 0


def test_bundled_chapter6_scenario_is_section_6_4() -> None:
    """The bundled scenario holds the text's data (section 6.4): catches a typo in A, X_s,
    B, the starts or the speeds."""
    sc = scenario_file.load("chapter6_stochastic")
    assert isinstance(sc.flow, StochasticFlow)
    np.testing.assert_array_equal(sc.flow.drift.A, [[0.2, 0.3], [-0.15, 0.1]])
    np.testing.assert_allclose(sc.flow.velocity(np.array([15.0, 15.0]), 0.0), [0.0, 0.0])
    np.testing.assert_array_equal(sc.flow.diffusion.matrix(np.zeros(2), 0.0), 0.25 * np.eye(2))
    (p,), (e,) = sc.pursuers, sc.evaders
    assert (p.position, p.max_speed, e.position, e.max_speed) == ((12.0, 12.0), 3.0,
                                                                  (14.0, 14.0), 1.0)
    assert sc.simulation.seed == 0 and sc.planner.mode == "reachability"


@pytest.mark.parametrize(("diffusion", "field"), [
    ("{model: constant, B: [[0.25, 0.0, 0.0], [0.0, 0.25]]}", "flow.diffusion.B"),
    ("{model: constant, B: [0.25, 0.25]}", "flow.diffusion.B"),
    ("{model: constant, B: [[0.25, 0.0], [0.0, 0.25], [0.0, 0.0]]}", "flow.diffusion.B"),
    ("{model: constant, B: [[0.25, .nan], [0.0, 0.25]]}", "flow.diffusion.B[0][1]"),
    ("{model: constant, B: [[0.25, .inf], [0.0, 0.25]]}", "flow.diffusion.B[0][1]"),
    ("{model: constant, B: [[0.25, '0'], [0.0, 0.25]]}", "flow.diffusion.B[0][1]"),
    ("{model: constant}", "flow.diffusion.B"),
    ("{model: brownian, B: [[1, 0], [0, 1]]}", "flow.diffusion.model"),
    ("{model: constant, B: [[1, 0], [0, 1]], sigma: 2}", "flow.diffusion.sigma"),
    ("{model: affine, G0: [[0.1, 0], [0, 0.1]], G1: [[0.1, 0], [0, 0.1]]}",
     "flow.diffusion.G1"),
    ('{model: expression, G: [["0.25", "0"], ["0", "1/x"]]}', "flow.diffusion.G"),
    ('{model: expression, G: [["0.25", "0"], ["0", "q*x"]]}', "flow.diffusion.G"),
    ('{model: expression, G: [["0.25", "0"]]}', "flow.diffusion.G"),
    ("[[0.25, 0.0], [0.0, 0.25]]", "flow.diffusion"),
    ('{model: expression, G: [["0.25", "0"], ["0", "1/(x - 6)"]]}', "flow.diffusion"),
    ('{model: expression, G: [["sqrt(9 - y)", "0"], ["0", "0.25"]]}', "flow.diffusion"),
])
def test_bad_diffusions_name_the_field(diffusion: str, field: str) -> None:
    """Catches a wrong shape, a NaN/inf or a non-number accepted (every sampled trajectory
    would turn NaN later), an expression G finite at the origin but not inside the domain,
    and an unknown model or key silently ignored."""
    with pytest.raises(scenario_file.ScenarioError) as info:
        _parse(diffusion)
    assert info.value.field == field, str(info.value)
    assert str(info.value).startswith(f"noisy.yaml: {field}: ")


@pytest.mark.parametrize("seed", ["-1", "1.5", "true", "'0'"])
def test_bad_seed_names_the_field(seed: str) -> None:
    """Catches a seed that numpy's SeedSequence would reject only when the run starts."""
    with pytest.raises(scenario_file.ScenarioError) as info:
        _parse("{model: constant, B: [[0.25, 0.0], [0.0, 0.25]]}",
               **{"{seed: 7}": f"{{seed: {seed}}}"})
    assert info.value.field == "simulation.seed"


def test_cli_prints_one_line_and_exits_2_for_a_bad_diffusion(tmp_path: Path) -> None:
    """The command line's contract for bad input: one line naming file and field, exit 2,
    no traceback."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(BASE.replace("DIFFUSION", "{model: constant, B: [[0.25, .nan], [0, 1]]}"))
    out = subprocess.run([sys.executable, "-m", "pe_ros.cli", "solve", "relay", str(bad)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        f"error: {bad}: flow.diffusion.B[0][1]: must be finite, got nan"]
