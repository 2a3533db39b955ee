"""Chapter 6 live and visible: the section 6.4 scenario (chapter6_stochastic) run by real
nodes over DDS (the fleet steps the flow by seeded Euler-Maruyama), its recorded plans
against the exact affine reference (support functions, no grid) from the very states the
planner observed, and the chapter 6 entities of the .rrd (the live bridge's and an offline
solve's with its sampled games), read back with Rerun's own reader."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pe_ros import conversions as cv
from pe_ros import scenario_file
from pe_ros.bags.bag_reader import BagReader
from pe_ros.cli import main
from pe_ros.core.capture_game.front_snapshots import front_snapshots
from pe_ros.core.planners import planner_for
from pe_ros.core.sim.fleet import Fleet
from pe_ros.core.stochastic.affine_reference import AffineStochasticGame, van_loan_covariance
from pe_ros.core.stochastic.moments import chi2_radius
from pe_ros.core.stochastic.stochastic_game import solve_stochastic_game
from pe_ros.core.stochastic.stochastic_planner import augmented_snapshots, vehicle_ellipses
from pe_ros.topics import FLEET_STATE, REACHABILITY_PLAN
from pe_ros.viz.message_sink import MessageSink
from pe_ros.viz.rerun_logger import RerunLogger
from pe_ros.viz.rrd_reader import read_rrd

NAME = "chapter6_stochastic"
A = np.array([[0.2, 0.3], [-0.15, 0.1]])           # eq. (138), section 6.4
X_S = np.array([15.0, 15.0])
Q = 0.25 ** 2 * np.eye(2)                          # B B'
STRIPS = "rerun.archetypes.LineStrips2D"
# Prop. 6.1's T on the planner's grid against the exact reference: a tenth of a cell
# (h = 0.3 m at the fast preset's 101 nodes) at the closing speed u - v = 2 m/s
T_TOL = 0.02


def _reference(x_p, x_e, t0: float) -> AffineStochasticGame:  # type: ignore[no-untyped-def]
    return AffineStochasticGame(A, -A @ X_S, np.asarray(x_p, float), 3.0,
                                np.asarray(x_e, float), 1.0, Q, Q, chi2_radius(0.95, 2),
                                capture_radius=0.5, t0=t0)


@pytest.fixture(scope="module")
def first_plan():  # type: ignore[no-untyped-def]
    """The scenario's planner at its first state, as the node runs it (offline)."""
    sc = scenario_file.load(NAME)
    planner = planner_for(sc)
    d = planner.plan(Fleet(sc).snapshot(), sc.flow)
    return sc, planner, d.plan


def test_plan_message_carries_the_stochastic_game(first_plan) -> None:  # type: ignore[no-untyped-def]
    """Message round trip of chapter 6's fields: T, beta, beta^2 the stochastic game's; the
    augmented sets segment for segment at the fronts' times; the ellipses' covariance
    row-major. A deterministic plan: NaN and empty. Catches a field left unfilled, segment
    counts out of step with the points, a transposed covariance (Sigma is symmetric, so
    the check uses the order of the ids as well), and stale fields on deterministic plans."""
    sc, _, p = first_plan
    fronts = front_snapshots(p.result, 5, p.capture_radius, evader_id=p.evader_id)
    aug = augmented_snapshots(p.result, p.stochastic, fronts)
    els = vehicle_ellipses(p.result, p.stochastic)
    msg = cv.reachability_plan_msg(p.result, p.evader_id, p.time, fronts,
                                   stochastic=p.stochastic.result, augmented=aug,
                                   ellipses=els)
    assert msg.capture_time == p.stochastic.result.capture_time
    conf, prob, back, ellipses = cv.stochastic_plan_arrays(msg)
    assert (conf, prob) == (0.95, pytest.approx(0.9025))
    assert [s.time for s in back] == [s.time for s in aug]
    for a, b in zip(aug, back):
        assert set(a.fronts) == set(b.fronts) == {"p1", "e1"}
        for k in a.fronts:
            np.testing.assert_allclose(b.fronts[k], a.fronts[k][:, :, :2])
    assert list(ellipses) == [e.vehicle_id for e in els]
    for e in els:
        np.testing.assert_allclose(ellipses[e.vehicle_id][1], e.covariance)
        np.testing.assert_allclose(ellipses[e.vehicle_id][0], e.center)
    det = cv.reachability_plan_msg(p.result, p.evader_id, p.time, fronts)
    assert math.isnan(det.confidence) and math.isnan(det.probability)
    assert cv.stochastic_plan_arrays(det)[2:] == ((), {})
    assert det.capture_time == p.result.capture_time


def test_rrd_of_a_stochastic_plan_and_of_an_offline_solve(
        first_plan, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Through the live bridge's sink (MessageSink) a stochastic plan draws augmented sets,
    ellipses and beta^2 on their own entities, and the next, deterministic plan clears them
    (a viewer would otherwise show stale ellipses); an offline solve with 2000 sampled games
    (seeded) writes its mean fronts, augmented sets, ellipses and samples. Read back with
    Rerun's RrdReader. Catches entities not logged, logged under another archetype, or
    never cleared."""
    import rerun as rr

    from pe_ros.viz.rrd_reader import read_column

    _, _, p = first_plan
    fronts = front_snapshots(p.result, 3, p.capture_radius, evader_id=p.evader_id)
    msg = cv.reachability_plan_msg(
        p.result, p.evader_id, p.time, fronts, stochastic=p.stochastic.result,
        augmented=augmented_snapshots(p.result, p.stochastic, fronts),
        ellipses=vehicle_ellipses(p.result, p.stochastic))
    later = cv.reachability_plan_msg(p.result, p.evader_id, p.time + 0.25, fronts)
    later.header.stamp = cv.stamp_from_seconds(p.time + 0.25)
    path = tmp_path / "plan.rrd"
    rec = rr.RecordingStream("pe_ros_test")
    rec.save(str(path))
    sink = MessageSink(RerunLogger(rec))
    sink.handle(REACHABILITY_PLAN, msg)
    sink.handle(REACHABILITY_PLAN, later)
    rec.flush()
    rec.disconnect()
    got = read_rrd(path)
    for e in ("/world/augmented/p1", "/world/augmented/e1", "/world/ellipses/p1",
              "/world/ellipses/e1"):
        assert STRIPS in got.archetypes.get(e, ()), e
        assert "rerun.archetypes.Clear" in got.archetypes[e], e    # by the later plan
    assert read_column(path, "/world/ellipses/e1", "LineStrips2D:labels")[0] == ["e1"]
    assert "rerun.archetypes.Scalars" in got.archetypes["/metrics/capture_probability/e1"]

    off = tmp_path / "offline.rrd"
    assert main(["solve", "stochastic", NAME, "--grid", "61", "--monte-carlo", "1000",
                 "--rrd", str(off), "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["rrd"] == str(off)
    got = read_rrd(off)
    for e in ("/world/fronts/p1", "/world/fronts/e1", "/world/augmented/p1",
              "/world/augmented/e1", "/world/ellipses/p1", "/world/ellipses/e1"):
        assert STRIPS in got.archetypes.get(e, ()), e
    for who in ("p1", "e1"):
        pts = read_column(off, f"/world/monte_carlo/{who}", "Points2D:positions")
        assert len(pts) == 1 and len(pts[0]) == 1000


@pytest.mark.ros
@pytest.mark.slow
def test_live_run_plays_prop_6_1_from_the_observed_states(tmp_path: Path) -> None:
    """`pe-ros launch chapter6_stochastic --record --in-process`: real nodes, lockstep, the
    fleet's noise seeded by the scenario. The simulator captures the evader; every recorded
    plan carries beta = 0.95, beta^2 and augmented sets of both players; each resolved plan
    (its mean game has paths) has two ellipses, its T lies within T_TOL of the exact
    reference from the fleet state of the plan's stamp (the noisy observed one), and its
    ellipses' Sigma is eq. (132) in closed form at T - t_solve. The first plan is the
    offline solve_stochastic_game of the initial state (the same grid: a regression of the
    wiring, not a second method). Catches replans from the noise-free nominal path or the
    initial state, plans that lose the chapter 6 fields on DDS or in the bag, a covariance
    clock at absolute time, and a run the simulator does not end in a capture. Both the
    .rrd and the bag are the live ones. Measured (seed 0): 4 resolved plans, |T - T_ref|
    <= 0.0061 s; capture at 1.65 s (1.50 s without the noise)."""
    sc = scenario_file.load(NAME)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "pe_ros.cli", "launch", NAME, "--output",
                           str(out), "--quiet", "--timeout", "120", "--record",
                           "--in-process"],     # 12 s instead of 23 s in separate processes
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "all_captured", summary
    states, plans = {}, []
    with BagReader(out / "bag") as reader:
        for topic, _, msg in reader.decoded([FLEET_STATE, REACHABILITY_PLAN]):
            if topic == FLEET_STATE:
                snap = cv.snapshot_from_msg(msg)
                states[round(snap.time, 9)] = snap
            else:
                plans.append(msg)
    assert plans
    resolved = 0
    for msg in plans:
        t = cv.seconds_from_stamp(msg.header.stamp)
        assert msg.confidence == 0.95 and msg.probability == pytest.approx(0.9025)
        assert {"p1", "e1"} <= set(msg.augmented_ids)
        if not msg.path_ids:        # a game below the grid's resolution: T = t_init
            continue
        resolved += 1
        snap = states[round(t, 9)]
        ref = _reference(snap.positions[0], snap.positions[1], t)
        T_ref = ref.capture_time(t + 10.0, scan=100)
        assert msg.capture_time == pytest.approx(T_ref, abs=T_TOL), t
        _, _, _, ellipses = cv.stochastic_plan_arrays(msg)
        assert set(ellipses) == {"p1", "e1"}
        S = van_loan_covariance(A, Q, msg.capture_time - t)
        for _, cov in ellipses.values():
            np.testing.assert_allclose(cov, S, atol=1e-6)
    assert resolved >= 2
    planner = planner_for(sc)
    first = solve_stochastic_game(planner.problem(Fleet(sc).snapshot(), sc.flow, "e1"),
                                  planner.level_set)
    assert cv.seconds_from_stamp(plans[0].header.stamp) == 0.0
    assert plans[0].capture_time == pytest.approx(first.capture_time, abs=1e-9)
    contents = read_rrd(out / f"{NAME}.rrd")
    for e in ("/world/augmented/p1", "/world/augmented/e1", "/world/ellipses/p1",
              "/world/ellipses/e1", "/world/fronts/p1"):
        assert STRIPS in contents.archetypes.get(e, ()), e


def _relay_copy(tmp_path: Path, mode: str = "relay") -> Path:
    text = scenario_file.resolve(NAME).read_text()
    old = "planner: {mode: reachability, replan_period: 0.25}"
    assert old in text
    f = tmp_path / f"ch6_{mode}.yaml"
    f.write_text(text.replace(old, f"planner: {{mode: {mode}}}"))
    return f


@pytest.mark.parametrize("mode", ["relay", "zvd"])
def test_launch_refuses_a_mode_that_cannot_use_the_diffusion(tmp_path: Path, capsys,  # type: ignore[no-untyped-def]
                                                             mode: str) -> None:
    """`pe-ros launch` of the stochastic scenario with planner mode relay / zvd: one line
    naming flow.diffusion and the mode, exit 2, and nothing started (not even the output
    folder). Catches the old behaviour (a warning at the planner's start, then a whole run
    planned on the drift F) and a refusal that comes from a node after the others started."""
    f = _relay_copy(tmp_path, mode)
    out = tmp_path / "run"
    assert main(["launch", str(f), "--output", str(out), "--quiet", "--no-rerun"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {f}: flow.diffusion: "), err
    assert f"mode {mode!r}" in err[0]
    assert not out.exists()


def test_launch_refusal_sees_the_mode_override(tmp_path: Path) -> None:
    """The planner's ``mode`` parameter (``LaunchOptions.extra``) overrides the scenario's
    reachability: the start-up check must judge the mode the planner will run, and pass
    the scenario's own mode (a check on the file's mode only, or one refusing every
    stochastic flow, fails one of the two)."""
    from pe_ros.core.stochastic.stochastic_planner import diffusion_refusal
    from pe_ros.launch import LaunchOptions, launch, refuse_diffusion

    sc = scenario_file.load(NAME)
    with pytest.raises(scenario_file.ScenarioError) as exc:
        launch(NAME, LaunchOptions(tmp_path / "run", extra={"planner": {"mode": "zvd"}}))
    assert exc.value.field == "flow.diffusion" and "'zvd'" in exc.value.problem
    assert not (tmp_path / "run").exists()
    refuse_diffusion(sc, LaunchOptions(tmp_path / "run"))      # reachability in 2D: allowed
    assert diffusion_refusal(sc) is None and diffusion_refusal(sc, "team") is None
    assert diffusion_refusal(scenario_file.load("chapter2_one_target"), "relay") is None


@pytest.mark.ros
def test_planner_node_refuses_a_mode_that_cannot_use_the_diffusion(ros) -> None:  # type: ignore[no-untyped-def]
    """The planner node's start-up validation (``ros2 run pe_ros planner`` outside the
    launcher): the stochastic scenario with ``-p mode:=relay`` is refused with the field
    flow.diffusion (run_node prints it as one line, exit 2), where it used to log a warning
    and plan on the drift F; the scenario's own mode starts."""
    from rclpy.parameter import Parameter

    from pe_ros.nodes.planner import Planner

    with pytest.raises(scenario_file.ScenarioError) as exc:
        Planner(context=ros.context, parameter_overrides=[
            Parameter("scenario", value=NAME), Parameter("mode", value="relay")])
    assert exc.value.field == "flow.diffusion" and "'relay'" in exc.value.problem
    node = ros.add(Planner(context=ros.context,
                           parameter_overrides=[Parameter("scenario", value=NAME)]))
    assert node.mode == "reachability"


def test_live_planner_plays_the_team_game_by_the_union() -> None:
    """The planner's reachability mode on chapter6_stochastic_team (three pursuers, the
    node's own code path, offline): the first plan carries Prop. 6.1's T of the whole team,
    which the team reference (exact support-function sets, branch and bound, no grid)
    brackets within T_TOL, and the augmented sets of all four players. Catches a live
    planner that plays the stochastic game for the nearest pursuer only (its T is > 3 s) or
    drops the other pursuers' sets from the plan."""
    from pe_ros.core.stochastic.affine_reference import AffineTeamGame

    sc = scenario_file.load("chapter6_stochastic_team")
    planner = planner_for(sc)
    p = planner.plan(Fleet(sc).snapshot(), sc.flow).plan
    assert p is not None and p.stochastic is not None
    T = p.stochastic.result.capture_time
    assert T is not None and p.stochastic.result.probability == pytest.approx(0.9025)
    team = AffineTeamGame(tuple(
        AffineStochasticGame(A, -A @ X_S, np.array(v.position), v.max_speed,
                             np.array(sc.evaders[0].position), 1.0, Q, Q, chi2_radius(0.95, 2),
                             capture_radius=0.5) for v in sc.pursuers))
    assert team.margin_bounds(T - T_TOL)[0] > 0.0 and team.margin_bounds(T + T_TOL)[1] <= 0.0
    fronts = front_snapshots(p.result, 3, p.capture_radius, evader_id=p.evader_id)
    aug = augmented_snapshots(p.result, p.stochastic, fronts)
    assert aug and set(aug[-1].fronts) == {"p1", "p2", "p3", "e1"}
    assert all(len(aug[-1].fronts[k]) for k in ("p1", "p2", "p3", "e1"))
