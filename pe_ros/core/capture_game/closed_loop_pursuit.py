"""Closed-loop play of the chapter 4 game with point capture (section 4.5, Fig. 31).

"The pursuer determines its control action at each instant of time using the reachability
set analysis of section 4.3" while the evader plays a suboptimal strategy (e.g. a constant
bearing ``u_E = v_bar [cos b, sin b]``). Against any evader the pursuers' reachability
strategy guarantees capture no later than the value ``T`` of the game (Theorem 4.1);
against a suboptimal one capture comes earlier (text: 0.93 s for ``b = pi/2`` and 1.04 s
for ``b = pi/4`` versus the value 1.08 s in flow (107)).

This is a front door over the one closed loop (:func:`pe_ros.core.sim.closed_loop.simulate`):
the policy is the planner's (:class:`~.reachability_planner.ReachabilityPlanner`, the
object the planner node runs live) with a replan every ``replan_every`` steps, the vehicles
are the simulated fleet, and two events end the play: the evader leaving the domain
(escape) and the in-step interception (:class:`~.interception.InterceptEvent`), which gives
the capture instant that point capture needs (the fleet's step-end test with a capture
radius never fires for r = 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from ..level_set import LevelSetSettings
from ..planners import Planner
from ..sim.closed_loop import CANCELLED, Event, EventHit, simulate
from ..sim.decision import Decision
from ..sim.fleet import FleetSnapshot
from ..sim.scenario import EVADER, PURSUER, Behaviour, Scenario, SimulationSettings, VehicleSpec
from .interception import InterceptEvent
from .problem import CAPTURED, ESCAPED, Cancel, CaptureGameProblem, Progress
from .reachability_planner import ReachabilityPlanner, ReachabilityPlannerSettings

__all__ = ["ClosedLoopResult", "closed_loop_pursuit", "constant_bearing"]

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
    # with point capture the fleet's step-end test stays silent: the event finds capture
    sim = SimulationSettings(dt=dt, t_max=problem.horizon, capture_radius=problem.capture_radius,
                             real_time_factor=0.0, command_timeout=math.inf)
    return Scenario("closed_loop", d, problem.domain, problem.flow, vehicles, sim)


@dataclass(frozen=True)
class _HeadingPolicy(Planner):
    """The evader's strategy as the first planner of the chain: u_E = v_bar heading(X, t)."""

    evader_id: str
    speed: float
    heading: Heading

    def plan(self, snapshot: FleetSnapshot, flow: FlowField, *,
             upstream: Decision | None = None) -> Decision:
        j = snapshot.ids.index(self.evader_id)
        u = self.speed * np.asarray(self.heading(snapshot.positions[j], snapshot.time), float)
        return Decision(snapshot.time, (), {self.evader_id: u})


class _Recorded(Planner):
    """The pursuers' planner, recording the value found at each replan and the end game."""

    def __init__(self, planner: ReachabilityPlanner) -> None:
        self.planner = planner
        self.predicted: list[float | None] = []
        self.intercepting: list[int] = []     # pursuers in their end game, per decision

    def plan(self, snapshot: FleetSnapshot, flow: FlowField, *,
             upstream: Decision | None = None) -> Decision:
        decision = self.planner.plan(snapshot, flow)
        if decision.new_plan:
            self.predicted.append(decision.plan.result.capture_time)
        self.intercepting.append(len(self.planner.intercepting))
        return decision


@dataclass(frozen=True)
class _LeftDomain:
    """Stop condition: the evader is outside the domain (it escaped the game)."""

    problem: CaptureGameProblem
    terminal: bool = True
    when: str = "state"

    def __call__(self, snap: FleetSnapshot, decision: Decision | None,
                 h: float) -> EventHit | None:
        j = snap.ids.index(self.problem.evader.id)
        if bool(self.problem.domain.contains(snap.positions[j])):
            return None
        return EventHit(0.0, ESCAPED, f"the evader left the domain at t={snap.time:.3f} s")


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
    ev = problem.evader
    chain: list[Planner] = []
    if isinstance(evader_heading, (int, float)):
        behaviour = Behaviour("constant_bearing", bearing=float(evader_heading))
    else:
        behaviour = Behaviour("external")
        chain.append(_HeadingPolicy(ev.id, ev.max_speed, evader_heading))
    scenario = _scenario(problem, dt, behaviour)
    planner = _Recorded(ReachabilityPlanner(
        problem.domain, problem.capture_radius,
        ReachabilityPlannerSettings(replan_period=replan_every * dt * (1 - 1e-9),
                                    horizon=problem.horizon, intercept_within=dt),
        level_set=settings))
    chain.append(planner)
    events: tuple[Event, ...] = (_LeftDomain(problem), InterceptEvent(ev.id, problem.flow))
    res = simulate(scenario, planner=chain, events=events,
                   progress=None if progress is None else
                   lambda t: progress(t / problem.horizon, f"t={t:.3f} s"), cancel=cancel)
    status, msg, T, xf, who = res.status, res.message, None, None, None
    hit = res.events[-1] if res.events else None
    steps = planner.intercepting     # end-game pursuer-steps: the decisions that were stepped
    if status == CAPTURED and hit is not None:
        T, xf, who = hit.time, hit.positions[ev.id], hit.vehicle
        steps = steps[:-1]           # the last decision ended in the capture, not a step
    elif status == CAPTURED or res.captures:   # the fleet's step-end test (radius > 0)
        c = res.captures[0]
        status, T, xf, who = CAPTURED, c.time, np.array(c.position), c.pursuer_id
        msg = (f"captured by {c.pursuer_id} at t={c.time:.3f} s at "
               f"{np.round(c.position, 3).tolist()}")
    elif status != CANCELLED and status != ESCAPED:
        status, msg = ESCAPED, f"no capture by the horizon t={res.times[-1]:.3f} s"
    return ClosedLoopResult(
        status == CAPTURED, status, msg, T, xf, who, res.times,
        {k: res.positions[:, i].copy() for i, k in enumerate(res.ids)},
        {k: res.controls[:, i].copy() for i, k in enumerate(res.ids)},
        dt, planner.planner.solves, sum(steps), planner.predicted, res.wall_time)
