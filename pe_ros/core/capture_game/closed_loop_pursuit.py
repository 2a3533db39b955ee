"""Closed-loop play of the chapter 4 game with point capture (section 4.5, Fig. 31).

"The pursuer determines its control action at each instant of time using the reachability
set analysis of section 4.3" while the evader plays a suboptimal strategy (e.g. a constant
bearing ``u_E = v_bar [cos b, sin b]``). Against any evader the pursuers' reachability
strategy guarantees capture no later than the value ``T`` of the game (Theorem 4.1);
against a suboptimal one capture comes earlier (text: 0.93 s for ``b = pi/2`` and 1.04 s
for ``b = pi/4`` versus the value 1.08 s in flow (107)).

The policy is the planner's (:class:`~.reachability_planner.ReachabilityPlanner`, the same
object the planner node runs live) with a replan every ``replan_every`` steps; the vehicles
are the simulated fleet (:class:`~.fleet.Fleet`). What this driver adds to the fleet loop of
:func:`~.pursuit_simulation.simulate` is the capture instant: the fleet tests capture at
step ends with a capture radius, which never fires for the dissertation's point capture;
here, before each step, a pursuer that can reach the evader within the step in the frozen
local flow (:func:`~.reachability_planner.time_to_intercept`, the planner's own end-game
law, which it then follows) captures at ``t + tau``.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..sim.fleet import Fleet
from ..flow.flow_integrator import advance
from ..level_set.solver import LevelSetSettings
from .reachability_game import CAPTURED, ESCAPED, CaptureGameProblem, Cancel, Progress
from .reachability_planner import (
    ReachabilityPlanner, ReachabilityPlannerSettings, intercept, time_to_intercept,
)
from ..sim.scenario import (
    EVADER, PURSUER, Behaviour, FlowSpec, Scenario, SimulationSettings, VehicleSpec,
)

__all__ = ["ClosedLoopResult", "closed_loop_pursuit", "constant_bearing", "time_to_intercept"]

Heading = Callable[[NDArray[np.float64], float], NDArray[np.float64]]
"""Evader strategy: (position (2,), time) -> heading, ``|heading| <= 1``."""


def constant_bearing(bearing: float) -> Heading:
    """``u_E / v_bar = [cos b, sin b]`` (Fig. 31)."""
    n = np.array([math.cos(bearing), math.sin(bearing)])
    return lambda _x, _t: n


@dataclass
class ClosedLoopResult:
    """Outcome of :func:`closed_loop_pursuit`.

    ``status``: ``"captured"`` | ``"escaped"`` (horizon reached, or the evader left the
    domain) | ``"cancelled"``. ``times`` (n,) [s]; ``trajectories[id]`` (n, 2) [m], the last
    row at the capture time; ``controls[id]`` (n - 1, 2) [m/s] held over each step.
    ``predicted_capture_times``: the game value ``T`` found at each replan (absolute time;
    ``None`` where the solve reported escape), ``capturer``: the pursuer that captured;
    ``endgame_steps``: pursuer-steps spent in the planner's end game (interception).
    """

    success: bool
    status: str
    message: str
    capture_time: float | None
    capture_point: NDArray[np.float64] | None
    capturer: str | None
    times: NDArray[np.float64]
    trajectories: dict[str, NDArray[np.float64]]
    controls: dict[str, NDArray[np.float64]]
    dt: float
    replans: int = 0
    endgame_steps: int = 0
    predicted_capture_times: list[float | None] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def captured(self) -> bool:
        return self.status == CAPTURED


def _scenario(problem: CaptureGameProblem, dt: float, evader_behaviour: Behaviour
              ) -> Scenario:
    d = problem.domain.dimension
    vehicles = tuple(VehicleSpec(p.id, PURSUER, tuple(p.position), p.max_speed)
                     for p in problem.pursuers)
    ev = problem.evader
    vehicles += (VehicleSpec(ev.id, EVADER, tuple(ev.position), ev.max_speed,
                             evader_behaviour),)
    # with point capture the fleet's step-end test stays silent: capture is found below
    sim = SimulationSettings(dt=dt, t_max=problem.horizon, capture_radius=problem.capture_radius,
                             real_time_factor=0.0, command_timeout=math.inf)
    return Scenario("closed_loop", d, problem.domain, FlowSpec("given"), vehicles, sim)


def closed_loop_pursuit(problem: CaptureGameProblem, evader_heading: float | Heading, *,
                        dt: float, settings: LevelSetSettings | None = None,
                        replan_every: int = 1, progress: Progress | None = None,
                        cancel: Cancel | None = None) -> ClosedLoopResult:
    """Play ``problem`` from ``t0 = 0`` to the horizon with replanning pursuers.

    ``evader_heading``: a bearing [rad] (constant-bearing evader) or a :data:`Heading`
    callable. ``dt`` [s]: control step; the planner re-solves every ``replan_every`` steps
    with ``settings`` (default :meth:`LevelSetSettings.fast`).
    """
    if not dt > 0 or replan_every < 1:
        raise ValueError("closed loop: dt must be > 0 and replan_every >= 1")
    if problem.t0 != 0.0:
        raise ValueError("closed loop: the fleet clock starts at t0 = 0")
    settings = settings or LevelSetSettings.fast()
    if settings.history_interval is None:
        raise ValueError("closed loop: settings.history_interval must be set (paths)")
    bearing = isinstance(evader_heading, (int, float))
    heading = constant_bearing(float(evader_heading)) if bearing else evader_heading
    behaviour = Behaviour("constant_bearing", bearing=float(evader_heading)) if bearing \
        else Behaviour("external")
    tic = _time.perf_counter()
    fleet = Fleet(_scenario(problem, dt, behaviour), problem.flow)
    planner = ReachabilityPlanner(
        problem.domain, problem.capture_radius,
        ReachabilityPlannerSettings(replan_period=replan_every * dt * (1 - 1e-9),
                                    horizon=problem.horizon, intercept_within=dt),
        level_set=settings, obstacles=problem.obstacles)
    ev = problem.evader.id
    j = fleet.ids.index(ev)
    times: list[float] = [0.0]
    traj = {k: [fleet.positions[i].copy()] for i, k in enumerate(fleet.ids)}
    ctrl: dict[str, list[NDArray[np.float64]]] = {k: [] for k in fleet.ids}
    predicted: list[float | None] = []
    endgame = 0

    def finish(status: str, msg: str, T: float | None = None,
               xf: NDArray[np.float64] | None = None, who: str | None = None
               ) -> ClosedLoopResult:
        return ClosedLoopResult(
            status == CAPTURED, status, msg, T, xf, who, np.array(times),
            {k: np.array(v) for k, v in traj.items()},
            {k: np.array(v).reshape(-1, problem.domain.dimension) for k, v in ctrl.items()},
            dt, planner.solves, endgame, predicted, _time.perf_counter() - tic)

    while not fleet.done:
        if cancel is not None and cancel():
            return finish("cancelled", "cancelled")
        t = fleet.time
        if not bool(problem.domain.contains(fleet.positions[j])):
            return finish(ESCAPED, f"the evader left the domain at t={t:.3f} s")
        if not bearing:
            fleet.set_command(ev, problem.evader.max_speed
                              * np.asarray(heading(fleet.positions[j], t), float))
        snap = fleet.snapshot()
        solves = planner.solves
        decision = planner(snap, problem.flow)
        if planner.solves > solves:
            predicted.append(planner.plan.result.capture_time)  # type: ignore[union-attr]
        h = min(dt, problem.horizon - t)
        go = {snap.ids[i]: intercept(snap, problem.flow, i, j) for i in snap.index(PURSUER)}
        first = min(go, key=lambda k: go[k].time)
        if go[first].time <= h:
            tau = go[first].time
            # the evader's own motion over tau, integrated as the fleet does
            xf = advance(snap.positions[j][None], snap.controls[j][None], t, tau,
                         problem.flow)[0] if tau > 0 else snap.positions[j].copy()
            for k in traj:
                traj[k].append(xf.copy() if k in (first, ev) else
                               fleet.positions[fleet.ids.index(k)].copy())
            times.append(t + tau)
            return finish(CAPTURED, f"captured by {first} at t={t + tau:.3f} s at "
                          f"{np.round(xf, 3).tolist()}", t + tau, xf, first)
        for pid, u in decision.controls.items():
            fleet.set_command(pid, u)
        endgame += len(planner.intercepting)
        u_all = fleet.controls()
        fleet.step()
        times.append(fleet.time)
        for i, k in enumerate(fleet.ids):
            ctrl[k].append(u_all[i].copy())
            traj[k].append(fleet.positions[i].copy())
        if progress is not None:
            progress(fleet.time / problem.horizon, f"t={fleet.time:.3f} s")
    if fleet.captures:        # the fleet's step-end test (capture radius > 0)
        c = fleet.captures[0]
        return finish(CAPTURED, f"captured by {c.pursuer_id} at t={c.time:.3f} s at "
                      f"{np.round(c.position, 3).tolist()}", c.time, np.array(c.position),
                      c.pursuer_id)
    return finish(ESCAPED, f"no capture by the horizon t={fleet.time:.3f} s")

