"""Namespaces (issue 16): two runs of one scenario in one ROS domain under different
namespaces do not see each other, ``use_sim_time`` and ``--params-file`` runs; remapping works
on the nodes' relative names (the flow felt by a vehicle as UUV Simulator's
``current_velocity``)."""

import json
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from geometry_msgs.msg import TwistStamped
from pe_ros_interfaces.msg import FleetState
from rclpy.parameter import Parameter

from pe_ros import scenario_file, topics
from pe_ros.bags.bag_reader import BagReader
from pe_ros.bags.to_rrd import bag_to_rrd
from pe_ros.conversions import fleet_state_msg
from pe_ros.core.planners import planner_for
from pe_ros.core.sim.closed_loop import simulate
from pe_ros.core.sim.fleet import Fleet
from pe_ros.nodes import common
from pe_ros.nodes.flow_field_server import FlowFieldServer
from pe_ros.viz.rrd_reader import read_rrd

pytestmark = pytest.mark.ros

SCENARIO = "chapter2_one_target"


def _launch(out: Path, namespace: str, *extra: str, scenario: str = SCENARIO
            ) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "pe_ros.cli", "launch", scenario, "--output", str(out),
           "--quiet", "--in-process", "--no-rerun", "--no-markers", "--record",
           "--timeout", "240", "--namespace", namespace, *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_two_runs_in_one_domain_stay_apart(tmp_path: Path) -> None:
    """Catches absolute names (or a recorder that keeps the whole domain): both runs would
    publish /pe/fleet/state, each planner would answer both fleets, each recorder would keep
    both runs' states (steps twice) and the captures would differ from the offline solve."""
    # two whole runs in one process each on 2 shared cores: a lockstep answer may take longer
    # than the bundled 2 s timeout under load, and a timed-out step changes the run (that is
    # the pacing's business, not the namespaces'): the same scenario with a 30 s timeout
    text = scenario_file.resolve(SCENARIO).read_text()
    assert "lockstep_timeout" not in text
    copy = tmp_path / f"{SCENARIO}.yaml"
    copy.write_text(text.replace("simulation:", "simulation:\n  lockstep_timeout: 30.0", 1))
    sc = scenario_file.load(str(copy))
    assert sc.simulation.lockstep_timeout == 30.0
    ref = simulate(sc, planner=planner_for(sc))
    params = tmp_path / "params.yaml"           # run_b also takes a parameter file
    params.write_text("/**/fleet_sim:\n  ros__parameters:\n    frame_id: map\n")
    runs = {"run_a": (), "run_b": ("--use-sim-time", "--params-file", str(params))}
    procs: dict[str, subprocess.CompletedProcess] = {}
    threads = [threading.Thread(target=lambda ns=ns, extra=extra: procs.__setitem__(
        ns, _launch(tmp_path / ns, ns, *extra, scenario=str(copy))))
        for ns, extra in runs.items()]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for ns in runs:
        proc = procs[ns]
        assert proc.returncode == 0, proc.stdout + proc.stderr
        summary = json.loads((tmp_path / ns / "summary.json").read_text())
        assert summary["status"] == "all_captured"
        live = {c["evader"]: c for c in summary["captures"]}
        for c in ref.captures:
            assert live[c.evader_id]["pursuer"] == c.pursuer_id
            assert abs(live[c.evader_id]["time"] - c.time) <= sc.simulation.dt + 1e-9, \
                proc.stdout + proc.stderr
        reader = BagReader(tmp_path / ns / "bag")
        try:
            names = set(reader.topics())
            state = topics.in_namespace(topics.FLEET_STATE, ns)
            states = [m for _, _, m in reader.decoded([state])]
        finally:
            reader.close()
        assert names and all(n.startswith(f"/{ns}/") for n in names), names
        assert state in names and f"/{ns}/clock" in names
        assert f"/{ns}/pe/fleet/command" in names      # the planner's commands
        steps = [m.step for m in states]
        # in order, each once (state 0 may be re-sent until answered: by design); the other
        # run's states would repeat steps
        later = [k for k in steps if k > 0]
        assert steps == sorted(steps) and later == sorted(set(later))
        assert len(set(steps)) >= ref.steps
        assert {m.header.frame_id for m in states} == {"map" if ns == "run_b" else "world"}
        # bag -> .rrd reads the namespaced names as the default ones (else it drew nothing)
        rrd = read_rrd(bag_to_rrd(tmp_path / ns / "bag", tmp_path / f"{ns}.rrd").output)
        assert rrd.rows["/world/pursuers"] >= len(steps)          # one row per state at least
        assert "/world/assignments" in rrd.entity_paths and "/world/flow" in rrd.entity_paths


def test_bad_namespace_is_refused(tmp_path: Path) -> None:
    """Catches a namespace handed to rcl unchecked (it aborts the node with a traceback)."""
    proc = _launch(tmp_path / "x", "9bad-name")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "--namespace" in proc.stderr and "Traceback" not in proc.stderr


def test_flow_remapped_to_current_velocity(ros) -> None:
    """Catches absolute topic names in the flow server: a remap of the relative name
    ``e1/flow`` (what UUV Simulator / DAVE users name ``current_velocity``) would not apply."""
    server = ros.add(FlowFieldServer(
        parameter_overrides=[Parameter("scenario", value=SCENARIO)],
        cli_args=["--ros-args", "-r", "e1/flow:=e1/current_velocity"], context=ros.context))
    assert [e.topic_name for e in ros.endpoints(server, "e1/current_velocity")] == \
        ["/e1/current_velocity"]
    snap = Fleet(scenario_file.load(SCENARIO)).snapshot()
    node = ros.node("uuv_listener")
    got: list[TwistStamped] = []
    node.create_subscription(TwistStamped, "/e1/current_velocity", got.append, common.SENSOR)
    pub = node.create_publisher(FleetState, topics.FLEET_STATE, common.RELIABLE)
    ros.wait_matched(pub, *ros.endpoints(server, common.FLEET_STATE),
                     *ros.endpoints(node, "/e1/current_velocity"),
                     *ros.endpoints(server, "e1/current_velocity"))
    pub.publish(fleet_state_msg(snap))
    ros.wait_for(lambda: got, what="the flow on /e1/current_velocity")
    assert node.count_publishers("/e1/flow") == 0          # renamed, not duplicated
