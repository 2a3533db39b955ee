"""`pe-ros solve stochastic`: Prop. 6.1 from the section 6.4 scenario.

Values are the core's business (tests/core/stochastic/); here the command's contract: JSON
structure, the exact reference beside the grid's T, the Monte Carlo block with its seed,
the figure, the zero-diffusion reading of a deterministic flow, one-line errors (exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pe_ros.cli import main


def stochastic(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pe_ros.cli", "solve", "stochastic", *args],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow          # ~10 s: an interpreter, a solve, 200 sampled games, a figure
def test_section_6_4_json_reference_monte_carlo_and_plot(tmp_path: Path) -> None:
    """One run of the shipped scenario at 61 nodes with 200 sampled games and a figure: the
    grid's T lies within 0.02 s of the exact reference it prints (catches a reference built
    from other players, speeds or radius than the grid game), the probability is beta^2, and
    the Monte Carlo block names its seed and sample count (catches a default seed that is not
    the scenario's)."""
    fig = tmp_path / "fig40.png"
    out = stochastic("chapter6_stochastic", "--grid", "61", "--monte-carlo", "200", "--json",
                     "--quiet", "--plot", str(fig))
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["status"] == "captured" and res["covariance_mode"] == "uniform"
    assert res["probability"] == pytest.approx(0.9025)
    assert res["capture_radius"] == 0.5
    ref = res["exact_reference"]["capture_time"]
    assert abs(res["capture_time"] - ref) < 0.02
    mc = res["monte_carlo"]
    assert mc["samples"] == 200 and mc["seed"] == 0 and mc["pursuer"] == "feedback"
    assert mc["captured"] == round(mc["probability"] * 200)
    assert len(mc["interval"]) == 2 and mc["claimed_probability"] == pytest.approx(0.9025)
    assert fig.stat().st_size > 10_000


@pytest.mark.parametrize("argv, field", [
    (["chapter6_stochastic", "--confidence", "1.5"], "--confidence"),
    (["chapter6_stochastic", "--confidence", "0"], "--confidence"),
    (["chapter5_hurricane"], "dimension"),
    (["chapter4_flow107", "--monte-carlo", "10"], "--monte-carlo"),
    (["chapter4_rankine_four_slow"], "vehicles"),
])
def test_bad_input_is_one_line_and_exit_2(argv: list[str], field: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    """Confidence outside (0, 1), a 3D scenario, Monte Carlo in a deterministic flow, an
    evader faster than the pursuers: one ``error:`` line naming the field, exit 2 (catches a
    traceback, or a silent run of a game the chapter does not define)."""
    assert main(["solve", "stochastic", *argv, "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and field in err[0], err


def test_deterministic_flow_is_zero_diffusion_and_says_so(
        capsys: pytest.CaptureFixture[str]) -> None:
    """Flow (107) without noise: the output says zero diffusion and the covariances are 0
    (catches a deterministic flow silently given some default noise)."""
    assert main(["solve", "stochastic", "chapter4_flow107", "--grid", "51", "--json",
                 "--quiet"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert "zero diffusion" in res["diffusion_note"]
    assert res["covariance_mode"] == "none"
    assert all(v == [[0.0, 0.0], [0.0, 0.0]] for v in res["covariances"].values())


def test_team_scenario_prints_the_team_reference(capsys) -> None:  # type: ignore[no-untyped-def]
    """`pe-ros solve stochastic chapter6_stochastic_team` (three pursuers, by the union):
    the grid's T at 81 nodes lies within 0.03 s (a tenth of a 0.375 m cell at the closing
    speed, plus the reference's own width) of the team reference's interval, which must be
    a proper bracket; --monte-carlo is refused for a team with one line, exit 2 (the
    sampled games have one pursuer). Catches a team reference built from the first pursuer
    only (its T is > 3 s), one left out of the output, and a team silently sampled as one
    pursuer."""
    assert main(["solve", "stochastic", "chapter6_stochastic_team", "--grid", "81", "--json",
                 "--quiet"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["pursuers"] == ["p1", "p2", "p3"] and res["status"] == "captured"
    lo, hi = res["exact_reference"]["interval"]
    assert lo <= hi < lo + 0.01
    assert lo - 0.03 <= res["capture_time"] <= hi + 0.03, (lo, res["capture_time"], hi)
    assert main(["solve", "stochastic", "chapter6_stochastic_team", "--monte-carlo", "10",
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "one pursuer" in err[0]
