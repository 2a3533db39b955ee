"""The deterministic solvers given a stochastic scenario (``flow.diffusion``): each refuses it
with one line naming the field, exit 2, before it solves anything (issue 14: "a stochastic
flow in a mode that cannot use it: one line naming the field, exit 2"). They used to print a
``note: flow.diffusion`` line and play the drift F (reach, relay) or say nothing (zvd)."""

import contextlib
import io
from dataclasses import dataclass
from pathlib import Path

import pytest

from pe_ros.cli import main
from pe_ros.resources import bundled_scenarios


@dataclass
class Outcome:
    returncode: int
    stdout: str
    stderr: str


def solve(*args: str) -> Outcome:
    """``pe-ros solve ...`` in this interpreter (an exception escaping the CLI fails the
    test: the one-line contract allows no traceback)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["solve", *args, "--quiet"])
    return Outcome(rc, out.getvalue(), err.getvalue())


def _one_error_line(out: Outcome, source: str) -> str:
    """The single stderr line of a refusal: ``error: <file>: flow.diffusion: ...``."""
    assert out.returncode == 2, out.stdout + out.stderr
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"error: {source}: flow.diffusion: "), lines[0]
    return lines[0]


def test_linear_game_refuses_a_stochastic_flow_naming_the_diffusion() -> None:
    """The chapter 3 game has no noise model: it must not play the drift silently (it used
    to refuse with 'needs a 2D affine flow', naming the wrong field for an affine drift)."""
    out = solve("linear-game", "chapter6_stochastic", "--resolution", "21")
    line = _one_error_line(out, str(bundled_scenarios()["chapter6_stochastic"]))
    assert "solve stochastic" in line


@pytest.mark.parametrize("solver", ["reach", "relay", "zvd"])
def test_deterministic_solvers_refuse_a_stochastic_flow(solver: str) -> None:
    """Catches a solver that plays the drift F and exits 0 with a note (the old reach and
    relay) or silently (the old zvd), and a refusal that prints a traceback, a second line
    or a partial result on stdout. The message names the solver and where Prop. 6.1 is."""
    out = solve(solver, "chapter6_stochastic", *(["--preset", "fast"] if solver == "reach"
                                                 else []))
    line = _one_error_line(out, str(bundled_scenarios()["chapter6_stochastic"]))
    assert f"`pe-ros solve {solver}`" in line and "`pe-ros solve stochastic`" in line


def test_reach_refuses_a_3d_stochastic_flow(tmp_path: Path) -> None:
    """The 3D team game (chapter 5) has no augmented sets either: catches a refusal placed
    after the 3D branch of ``solve reach`` (which would run the whole hurricane game)."""
    text = bundled_scenarios()["chapter5_hurricane"].read_text()
    f = tmp_path / "hurricane_noisy.yaml"
    f.write_text(_with_diffusion(text, "[[0.5, 0, 0], [0, 0.5, 0], [0, 0, 0.1]]"))
    _one_error_line(solve("reach", str(f), "--grid", "17"), str(f))


def test_the_deterministic_scenario_is_not_refused() -> None:
    """Positive control: the same solver on a deterministic flow still runs (a refusal keyed
    on something other than the diffusion, e.g. the affine drift, would fail here)."""
    out = solve("relay", "chapter2_one_target")
    assert out.returncode in (0, 1), out.stderr
    assert "flow.diffusion" not in out.stderr


def _with_diffusion(text: str, B: str) -> str:
    """``text`` (a scenario) with ``flow.diffusion: {model: constant, B}`` added."""
    lines = text.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("flow:"))
    if lines[k].strip() == "flow:":
        lines.insert(k + 1, f"  diffusion: {{model: constant, B: {B}}}")
    else:                                   # flow: {model: ..., ...}
        assert lines[k].rstrip().endswith("}"), lines[k]
        lines[k] = lines[k].rstrip()[:-1] + f", diffusion: {{model: constant, B: {B}}}}}"
    return "\n".join(lines) + "\n"
