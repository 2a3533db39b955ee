"""Chapter 5 live: the 3D hurricane team game (chapter5_hurricane_live) run by real nodes over
DDS, against the offline closed loop and the offline team game on the same 33^3 grid."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pe_ros import scenario_file
from pe_ros.core.capture_game.team_game import solve_team_game
from pe_ros.core.capture_game.team_planner import TeamPlanner
from pe_ros.core.planners import planner_for
from pe_ros.core.sim.closed_loop import simulate
from pe_ros.core.sim.fleet import Fleet
from pe_ros.viz.rrd_reader import read_rrd

pytestmark = [pytest.mark.ros, pytest.mark.slow]
NAME = "chapter5_hurricane_live"


def test_team_planner_first_plan_is_the_offline_team_game() -> None:
    """The live policy's first decision has the teams and T_j of solve_team_game on the same
    grid and problem (catches a planner that assigns by another rule, plays a team against
    the wrong evader, or solves on another grid / capture radius)."""
    sc = scenario_file.load(NAME)
    planner = planner_for(sc)
    assert isinstance(planner, TeamPlanner)
    snap = Fleet(sc).snapshot()
    decision = planner.plan(snap, sc.flow)
    # the planner plays each team's game from t0 (one ReachabilityPlanner per team), so the
    # reference is solve_team_game's separate games, not its one sweep (whose T_j differ by
    # the time discretisation)
    ref = solve_team_game(planner.problem(snap, sc.flow), planner.level_set, one_sweep=False)
    assert ref.captured
    assert planner.teams == ref.teams
    assert set(decision.plan.fresh) == set(ref.teams)
    for a in decision.assignments:
        ev = next(e for e, team in ref.teams.items() if a.pursuer_id in team)
        assert a.target_id == ev and a.role == ref.roles[a.pursuer_id]
        assert a.time_to_intercept == pytest.approx(ref.capture_times[ev], abs=1e-9)


def test_live_3d_team_run_matches_offline(tmp_path: Path) -> None:
    """Live (separate processes, lockstep) = offline closed loop with the same planner: every
    evader captured by the same pursuer within one step, each by a member of its team and no
    later than its T_j (the evaders drift, suboptimally, so T_j bounds their capture); the
    .rrd holds the 3D meshes of every team's fronts and usable set. Catches a team plan
    lost on the way (one plan per team at one state), 3D fronts not reaching the viewer, and
    a live loop that diverges from the offline one."""
    sc = scenario_file.load(NAME)
    planner = planner_for(sc)
    ref = simulate(sc, planner=planner)
    teams = planner.teams
    first = solve_team_game(planner.problem(Fleet(sc).snapshot(), sc.flow), planner.level_set,
                            paths=False, one_sweep=False)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "pe_ros.cli", "launch", NAME, "--output",
                           str(out), "--quiet", "--timeout", "150"],
                          capture_output=True, text=True, timeout=200)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "all_captured"
    live = {c["evader"]: c for c in summary["captures"]}
    assert set(live) == {c.evader_id for c in ref.captures} == {v.id for v in sc.evaders}
    for c in ref.captures:
        assert live[c.evader_id]["pursuer"] == c.pursuer_id
        assert c.pursuer_id in teams[c.evader_id]
        assert abs(live[c.evader_id]["time"] - c.time) <= sc.simulation.dt + 1e-9
        assert c.time <= first.capture_times[c.evader_id] + sc.simulation.dt
    contents = read_rrd(out / f"{NAME}.rrd")
    for ev, team in teams.items():
        for pid in (*team, ev):
            path = f"/world/teams/{ev}/fronts/{pid}"
            assert "rerun.archetypes.Mesh3D" in contents.archetypes.get(path, ()), path
        assert "rerun.archetypes.Mesh3D" in contents.archetypes[f"/world/teams/{ev}/usable_set"]
    assert "rerun.archetypes.Arrows3D" in contents.archetypes["/world/flow"]
