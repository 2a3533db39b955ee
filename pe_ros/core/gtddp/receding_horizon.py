"""Receding-horizon GT-DDP for the pursuer-evader pairs of a live fleet (sections 7.3, 7.4.3).

Section 7.3, "apply the policy until the next solve": :class:`RecedingHorizonPursuit`
re-solves each pursuer-evader pair every ``period`` seconds over ``[t, t + H]``,
warm-started from that pair's previous solution, and applies the feedback law (161)
``u = u*(t) + L_u (x - x*(t))`` in between. The horizon is shortened to
``H = min(horizon, horizon_fraction d / (v_P - v_E))`` near capture: a fixed-time game whose
horizon exceeds the time to capture has no saddle point (the pursuer would have to overshoot,
``L_uu = -v_P (P - E) . [cos u, sin u]`` turns negative, eq. 166). A failed solve falls back
to the line of sight (pursuer at the evader, evader straight away), the saddle of the game
without flow.

Each pair plays :class:`~pe_ros.core.gtddp.flow_pursuit_game.FlowFieldPursuitGame` in the
fleet's flow.

:class:`GtddpSteering` is the controller ``gtddp`` of a scenario in the shape of every
planner (:class:`pe_ros.core.planners.Planner`): it takes the assignment planner's decision
as ``upstream``, steers each assigned pair and returns velocity commands for the pursuers
(u = 0 when unassigned) and the evaders it plays optimally (the maximising heading; an
unchased one flees its nearest pursuer), with the predicted trajectories of the pairs it
re-solved as ``Decision.paths``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..flow.flow_field import FlowField
from ..planners import Planner
from ..sim.decision import Decision, PredictedPath
from ..sim.fleet import FleetSnapshot
from ..sim.scenario import EVADER, PURSUER
from .differential_game import FloatArray
from .flow_pursuit_game import FlowFieldPursuitGame, line_of_sight
from .gtddp import GTDDPResult, GTDDPSettings, solve_gtddp, warm_start


@dataclass(frozen=True)
class RecedingHorizonSettings:
    """``horizon`` [s], ``period`` [s] between re-solves, GT-DDP ``solver`` settings;
    ``horizon_fraction`` of the no-flow time to capture caps the horizon, never below
    ``min_horizon`` [s]."""

    horizon: float = 2.0
    period: float = 0.1
    solver: GTDDPSettings = field(
        default_factory=lambda: GTDDPSettings(n_steps=40, max_iterations=3, gamma=0.8))
    horizon_fraction: float = 0.5
    min_horizon: float = 0.25

    def __post_init__(self) -> None:
        if not (self.horizon > 0 and self.period > 0 and self.min_horizon > 0):
            raise ValueError("horizon, period and min_horizon must be positive")


@dataclass(frozen=True)
class PairCommand:
    """Headings [rad] of one pursuer-evader pair at time ``t`` and the latest plan."""

    pursuer_id: str
    evader_id: str
    u: float
    v: float
    resolved: bool                 # a GT-DDP solve ran at this call
    status: str                    # status of the plan in use ("line_of_sight" = fallback)
    plan: GTDDPResult | None       # predicted trajectory: plan.t, plan.x


class _Pair:
    def __init__(self, game: FlowFieldPursuitGame) -> None:
        self.game = game
        self.plan: GTDDPResult | None = None
        self.t_solved = -np.inf


class RecedingHorizonPursuit:
    """GT-DDP in receding horizon for every assigned pursuer-evader pair of a fleet."""

    def __init__(self, flow: FlowField, settings: RecedingHorizonSettings, *,
                 in_flow: Mapping[str, bool] | None = None) -> None:
        self.flow, self.settings = flow, settings
        self.in_flow = dict(in_flow or {})
        self._pairs: dict[tuple[str, str], _Pair] = {}

    def update(self, snapshot: FleetSnapshot, active_of: Mapping[str, str]) -> list[PairCommand]:
        """Headings for every pair ``target -> pursuer`` of ``active_of`` at ``snapshot.time``.

        Raises ``ValueError`` for a non-finite state. Pairs not listed are forgotten.
        """
        ids = {vid: i for i, vid in enumerate(snapshot.ids)}
        if not np.isfinite(snapshot.time):
            raise ValueError(f"fleet state time {snapshot.time} is not finite")
        out, keep = [], set()
        for evader, pursuer in sorted(active_of.items()):
            ip, ie = ids.get(pursuer), ids.get(evader)
            if ip is None or ie is None or snapshot.roles[ip] != PURSUER \
                    or snapshot.roles[ie] != EVADER or snapshot.captured[ie]:
                continue
            x = np.concatenate([snapshot.positions[ip, :2], snapshot.positions[ie, :2]])
            if not np.all(np.isfinite(x)):
                raise ValueError(f"non-finite position of {pursuer} or {evader}: {x}")
            key = (pursuer, evader)
            keep.add(key)
            pair = self._pairs.get(key)
            if pair is None:
                pair = self._pairs[key] = _Pair(FlowFieldPursuitGame(
                    self.flow, pursuer_speed=snapshot.max_speeds[ip],
                    evader_speed=snapshot.max_speeds[ie],
                    pursuer_in_flow=self.in_flow.get(pursuer, True),
                    evader_in_flow=self.in_flow.get(evader, True)))
            out.append(self._command(pair, key, snapshot.time, x))
        for key in set(self._pairs) - keep:
            del self._pairs[key]
        return out

    def _command(self, pair: _Pair, key: tuple[str, str], t: float, x: FloatArray) -> PairCommand:
        s = self.settings
        resolved = False
        # 1e-9: period boundaries fall on sums of float step lengths
        if (pair.plan is None or t - pair.t_solved >= s.period - 1e-9
                or not pair.plan.t[0] - 1e-9 <= t <= pair.plan.t[-1]):
            pair.plan = self._solve(pair, t, x)
            pair.t_solved, resolved = t, True
        if pair.plan is None:
            los = line_of_sight(x)
            return PairCommand(*key, los, los, resolved, "line_of_sight", None)
        u, v = pair.plan.policy(t, x)
        return PairCommand(*key, float(u[0]), float(v[0]), resolved, pair.plan.status,
                           pair.plan)

    def _solve(self, pair: _Pair, t: float, x: FloatArray) -> GTDDPResult | None:
        s, g = self.settings, pair.game
        d = float(np.hypot(x[2] - x[0], x[3] - x[1]))
        H = s.horizon
        if g.v_P > g.v_E:
            H = min(H, max(s.min_horizon, s.horizon_fraction * d / (g.v_P - g.v_E)))
        n = s.solver.n_steps
        if pair.plan is not None:
            u0, v0 = warm_start(pair.plan, t, t + H, n)
        else:
            u0 = v0 = np.full((n + 1, 1), line_of_sight(x))
        res = solve_gtddp(g, x, t, t + H, u_init=u0, v_init=v0, settings=s.solver)
        if not res.success and pair.plan is not None:
            los = np.full((n + 1, 1), line_of_sight(x))     # retry cold
            res = solve_gtddp(g, x, t, t + H, u_init=los, v_init=los, settings=s.solver)
        return res if res.success else None


def flee_heading(snapshot: FleetSnapshot, evader_id: str) -> float | None:
    """Heading straight away from the nearest free pursuer (an unchased evader's play)."""
    i = snapshot.ids.index(evader_id)
    p = snapshot.index(PURSUER)
    if not len(p):
        return None
    dif = snapshot.positions[i, :2] - snapshot.positions[p, :2]
    k = int(np.argmin(np.hypot(dif[:, 0], dif[:, 1])))
    return float(np.arctan2(dif[k, 1], dif[k, 0]))


def with_solver(settings: RecedingHorizonSettings, **solver: Any) -> RecedingHorizonSettings:
    """``settings`` with some GT-DDP solver fields replaced."""
    return replace(settings, solver=replace(settings.solver, **solver))


class GtddpSteering(Planner):
    """Controller ``gtddp``: :class:`RecedingHorizonPursuit` behind the planner contract.

    ``speeds``: vehicle id -> max speed [m/s] (commands are ``speed [cos h, sin h]``);
    ``pursuers``: the ids it always commands; ``optimal_evaders``: evader ids it steers with
    the maximising control. ``in_flow``: vehicle id -> whether the flow acts on it.
    """

    def __init__(self, flow: FlowField, settings: RecedingHorizonSettings, *,
                 speeds: Mapping[str, float], pursuers: tuple[str, ...],
                 optimal_evaders: tuple[str, ...] = (),
                 in_flow: Mapping[str, bool] | None = None) -> None:
        self.settings = settings
        self.core = RecedingHorizonPursuit(flow, settings, in_flow=in_flow)
        self.speeds = dict(speeds)
        self.pursuers = tuple(pursuers)
        self.optimal_evaders = tuple(optimal_evaders)

    def warm_up(self, flow: FlowField) -> GTDDPResult:
        """Load (or compile) the numba kernels once, before the first real solve."""
        game = FlowFieldPursuitGame(flow, pursuer_speed=1.0, evader_speed=0.5)
        return solve_gtddp(game, [0.0, 0.0, 1.0, 1.0], 0.0, 0.5, u_init=0.78, v_init=0.78,
                           settings=GTDDPSettings(n_steps=4, max_iterations=1))

    def plan(self, snapshot: FleetSnapshot, flow: FlowField, *,
             upstream: Decision | None = None) -> Decision:
        active_of = upstream.active_pursuer_of() if upstream is not None else {}
        error, notes = None, []
        try:
            commands = self.core.update(snapshot, active_of)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            error, commands = f"GT-DDP failed at t={snapshot.time:.3f}: {exc}; u = 0", []
        headings: dict[str, float | None] = {p: None for p in self.pursuers}
        for ev in self.optimal_evaders:
            free = ev in snapshot.ids and not snapshot.captured[snapshot.ids.index(ev)]
            headings[ev] = flee_heading(snapshot, ev) if free else None
        paths: dict[str, PredictedPath] = {}
        for pc in commands:
            headings[pc.pursuer_id] = pc.u
            if pc.evader_id in self.optimal_evaders:
                headings[pc.evader_id] = pc.v
            if pc.resolved and pc.plan is not None:
                paths[pc.pursuer_id] = PredictedPath(pc.plan.t, pc.plan.x[:, :2],
                                                     pc.plan.u[:, 0])
            elif pc.resolved:
                notes.append(f"{pc.pursuer_id}: no saddle point, line of sight")
        controls = {vid: _velocity(self.speeds.get(vid, 0.0), h) for vid, h in headings.items()}
        return Decision(snapshot.time, upstream.assignments if upstream is not None else (),
                        controls, upstream.target_ids if upstream is not None else (),
                        notes=tuple(notes), error=error, paths=paths)


def _velocity(speed: float, heading: float | None) -> FloatArray:
    """``speed [cos h, sin h]``; u = 0 without a (finite) heading."""
    if heading is None or not math.isfinite(heading):
        return np.zeros(2)
    return np.array([speed * math.cos(heading), speed * math.sin(heading)])
