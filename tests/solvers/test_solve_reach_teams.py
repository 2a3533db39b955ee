"""`pe-ros solve reach` on a 3D scenario: chapter 5's team game (pe_ros/solvers/reach_teams.py).

Values are the core's business (tests/core/capture_game/test_team_*.py); here the command's
contract: the JSON of teams, the first-entry matrix, per-evader games and T_o, exit 1 when
an evader escapes, one-line errors."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCENARIO = """
name: teams3d
dimension: 3
domain: {lower: [0, 0, 0], upper: [10, 10, 10]}
flow: {model: uniform, velocity: [0.3, -0.2, 0.1]}
simulation: {t_max: 5.0, capture_radius: 0.1}
vehicles:
  - {id: p1, role: pursuer, position: [2, 2, 2], max_speed: 2.0}
  - {id: p2, role: pursuer, position: [8, 2, 5], max_speed: 2.5}
  - {id: p3, role: pursuer, position: [5, 8, 8], max_speed: 1.8}
  - {id: e1, role: evader, position: [4, 4, 4], max_speed: 1.0}
  - {id: e2, role: evader, position: [6, 6, 6], max_speed: 1.0}
"""


def strict_json(text: str) -> dict:
    """json.loads without the Infinity / NaN extension (not JSON)."""
    def refuse(name: str) -> None:
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def reach(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pe_ros.cli", "solve", "reach", *args],
                          capture_output=True, text=True, timeout=300)


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "teams3d.yaml"
    path.write_text(SCENARIO)
    return path


@pytest.mark.slow     # two interpreters (~2 s of imports each), a min-max table, a figure
def test_team_game_json(scenario: Path, tmp_path: Path) -> None:
    """Both evaders captured: T_o is the largest T_j, every pursuer has a role in the team
    the rule gave it, the entry matrix is pursuers x evaders, the 3D figure is written;
    a too-short horizon is an escape with exit 1 and null times. Catches a JSON that drops
    the second evader (the 2D command plays only the first) or inf written as a number."""
    plot = tmp_path / "teams.png"
    out = reach(str(scenario), "--grid", "17", "--rule", "min_max", "--json", "--quiet",
                "--preset", "fast", "--plot", str(plot))
    assert out.returncode == 0, out.stderr
    res = strict_json(out.stdout)
    assert res["plot"] == str(plot) and plot.stat().st_size > 10_000
    assert res["mode"] == "teams" and res["rule"] == "min_max" and res["status"] == "captured"
    assert res["teams"] == {"e1": ["p1", "p3"], "e2": ["p2"]}
    times = {e: g["capture_time"] for e, g in res["games"].items()}
    assert res["overall_capture_time"] == max(times.values())
    assert set(res["roles"]) == {"p1", "p2", "p3"}
    for e, team in res["teams"].items():
        assert set(res["games"][e]["roles"]) == set(team)
        paths = res["games"][e]["paths"]
        assert any(k in paths for k in team)
    entry = res["entry_times"]
    assert entry["pursuers"] == ["p1", "p2", "p3"] and entry["evaders"] == ["e1", "e2"]
    assert len(entry["times"]) == 3 and all(len(r) == 2 for r in entry["times"])
    assert any(r["team"] == ["p1", "p3"] and r["evader"] == "e1" for r in res["team_table"])
    assert "point capture" in res["capture_note"]

    short = reach(str(scenario), "--grid", "11", "--horizon", "1.0", "--json", "--quiet",
                  "--preset", "fast", "--no-classify")
    assert short.returncode == 1, short.stderr
    esc = strict_json(short.stdout)
    assert esc["status"] == "escaped" and esc["overall_capture_time"] is None
    assert all(g["capture_time"] is None for g in esc["games"].values())


def test_closed_loop_option_is_refused_in_3d(scenario: Path) -> None:
    out = reach(str(scenario), "--evader-bearing", "1.0", "--quiet")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "--evader-bearing" in out.stderr
