"""End to end: chapter 2 scenarios live over DDS (nodes as separate processes, and all in
one process) against the offline closed loop of the core with the same planner."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pe_ros import scenario_file
from pe_ros.core.planners import planner_for
from pe_ros.core.sim.closed_loop import simulate
from pe_ros.viz.rrd_reader import read_rrd

pytestmark = pytest.mark.ros


def offline(name: str):
    sc = scenario_file.load(name)
    return sc, simulate(sc, planner=planner_for(sc))


@pytest.mark.parametrize("name,mode", [("chapter2_one_target", "processes"),
                                       ("chapter2_one_target", "in-process"),
                                       ("chapter2_three_targets", "processes"),
                                       ("chapter4_flow107_bearing_pi2", "processes")])
def test_live_run_matches_offline(tmp_path: Path, name: str, mode: str) -> None:
    sc, ref = offline(name)
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "pe_ros.cli", "launch", name, "--output", str(out), "--quiet",
           "--timeout", "240"]
    if mode == "in-process":
        cmd.append("--in-process")
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "all_captured"

    # every capture: same pursuer, time within one simulation step of the offline solve
    live = {c["evader"]: c for c in summary["captures"]}
    assert set(live) == {c.evader_id for c in ref.captures} == {v.id for v in sc.evaders}
    for c in ref.captures:
        assert live[c.evader_id]["pursuer"] == c.pursuer_id
        assert abs(live[c.evader_id]["time"] - c.time) <= sc.simulation.dt + 1e-9
    # the same sequence of active pursuers (the relay switches), at the same times
    live_seq = [(c["target"], c["pursuer"]) for c in summary["assignment_changes"]]
    assert live_seq == [(tgt, p) for _, tgt, p in ref.assignment_changes]
    for c, (t, _, _) in zip(summary["assignment_changes"], ref.assignment_changes):
        assert abs(c["time"] - t) <= sc.simulation.dt + 1e-9
    if name == "chapter2_one_target":
        assert len(live_seq) >= 2          # the relay really switched

    contents = read_rrd(out / f"{name}.rrd")
    expected = ["/world/pursuers", "/world/evaders", "/world/flow", "/world/assignments",
                "/world/captures", "/events", "/world/trails"]
    if sc.planner.mode == "zvd":
        expected.append("/world/zvd")
    if sc.planner.mode == "reachability":
        expected += ["/world/fronts/p1", "/world/fronts/e1", "/world/capture_point",
                     "/world/predicted_paths/p1", "/world/usable_set"]
    for entity in expected:
        assert entity in contents.entity_paths, entity
    # one fleet state per step, from t = 0 to capture, all reached the viewer
    assert contents.rows["/world/pursuers"] >= ref.steps
    if mode == "processes":
        assert sorted(p.name for p in (out / "logs").iterdir()) == [
            "fleet_sim.log", "flow_field_server.log", "planner.log", "rerun_bridge.log",
            "rviz_markers.log"]
