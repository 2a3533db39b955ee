"""Receding-horizon pursuit from level-set reachability (chapter 4, sections 4.3-4.5).

The one closed-loop policy of chapter 4 (planner mode ``reachability``): the planner node,
the offline closed loop (:func:`pe_ros.core.sim.closed_loop.simulate`) and the
point-capture study of Fig. 31 (:mod:`.closed_loop_pursuit`) all run
:class:`ReachabilityPlanner`.

At a replan the capture game of the current fleet state is solved
(:func:`~.solve.solve_capture_game`): capture time T, capture point X_f, roles,
and the backtracked optimal paths (eqs. 99-102). Between replans every active pursuer
follows the control of its path at the current time at full speed,
``u* = u_bar grad(phi) / |grad(phi)|`` (eqs. 100, 102); redundant pursuers hold u = 0, and so
do guards unless ``guards_join``. A replan happens every ``replan_period`` simulation seconds
and whenever the evader is farther than ``deviation_tolerance`` from the position its
optimal path predicted (a suboptimal evader, e.g. one on a constant bearing, section 4.5).

End game. Once a pursuer is within ``end_game_cells`` grid cells (plus the capture radius)
of the evader the grid cannot resolve the game any more (the solver refuses it), and once
it could capture within ``intercept_within`` seconds the plan's sampled path is too coarse;
that pursuer then intercepts in the locally frozen flow (:mod:`.interception`: the smallest
``tau >= 0`` with ``|d + q tau| = r + u_bar tau``, heading at ``d + q tau``). No replan is
made while any pursuer is in its end game. When the last solve predicts escape the pursuers
still chase this way (roles ``idle``).

With several evaders the game of chapter 4 is played against the free evader nearest to
any pursuer; the other evaders are left alone until it is captured.

Stochastic flow (chapter 6, 2D). A replan also plays Prop. 6.1's game from the same observed
(noisy) state (:mod:`pe_ros.core.stochastic.stochastic_planner`): the plan carries its
expected capture time ``T``, ``beta^2`` and ``beta`` (``settings.confidence``) in
``Plan.stochastic``, while the commands are the mean game's above (the flow's velocity is the
drift F). Where Prop. 6.1's game does not apply (3D) the plan is the mean game's alone, and
``notes`` says so.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..domain import Box, Domain
from ..flow.flow_field import FlowField
from ..level_set.settings import PRESETS, LevelSetSettings, preset
from ..planners import Planner
from ..sim.decision import Assignment, Decision, Role
from ..sim.fleet import FleetSnapshot
from ..sim.scenario import EVADER, PURSUER
from .interception import FrozenFlowIntercept, frozen_flow_intercept
from .problem import CaptureGameProblem, CaptureGameResult, Player
from .solve import solve_capture_game

if TYPE_CHECKING:
    from ..stochastic.stochastic_planner import StochasticPlan


#: the ``fast`` preset's overrides in 3D (the live replan of chapter 5's games): WENO5 +
#: TVD-RK3 at CFL 1.0 of the directional rate (``cfl_rate``: the least CFL bound over the
#: front's normals) on the 5-cell band instead of ENO2 + RK2 at CFL 0.6 on 6 cells - the
#: 3D kernels' chunked SIMD path and fewer steps (0.58x of WENO5 + RK2 at CFL 0.9 of the
#: axis rate, the setting before), at errors of the same size against the Zermelo
#: extremals and the 3D closed form; the re-initialisation every 10 steps kept. Two stage
#: threads: the results are the one thread's bit for bit, and in lockstep the other nodes
#: wait for the decision anyway. Measurements: docs/chapter5.md ("2026-12-18" sections).
#: 2D keeps the preset as it is.
FAST_3D: Mapping[str, object] = MappingProxyType(
    {"scheme": "weno5", "rk_order": 3, "cfl": 1.0, "cfl_rate": "directional",
     "band_cells": 5.0, "threads": 2})


@dataclass(frozen=True)
class ReachabilityPlannerSettings:
    """When :class:`ReachabilityPlanner` replans (section 4.5) and when it hands a pursuer
    to the frozen-flow intercept of the end game (module docstring); times in sim seconds."""

    replan_period: float = 0.5          # sim seconds between replans
    deviation_tolerance: float = 0.2    # [m] evader off its predicted path -> replan
    guards_join: bool = False           # guards intercept too
    preset: str = "fast"                # level-set preset: fast | default | accurate
    horizon: float = 10.0               # [s] a solve that finds no capture by then: escape
    end_game_cells: float = 3.0         # closer than this many cells (+ r): intercept
    intercept_within: float = 0.0       # [s] capture possible this soon: intercept
    grid: int = 0                       # nodes on the longest axis (0: the preset's grid)
    confidence: float = 0.95            # beta of Prop. 6.1's ellipses (stochastic flows)

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            preset(self.preset)           # raises the registry's "unknown preset" error
        if not (self.replan_period > 0 and self.deviation_tolerance > 0 and self.horizon > 0):
            raise ValueError("replan_period, deviation_tolerance and horizon must be > 0")
        if not (self.end_game_cells >= 0 and self.intercept_within >= 0):
            raise ValueError("end_game_cells and intercept_within must be >= 0")
        if not 0.0 < self.confidence < 1.0:
            raise ValueError(f"confidence must lie in (0, 1), got {self.confidence}")
        if self.grid != 0 and self.grid < 11:
            raise ValueError(f"grid must be 0 (the preset's) or >= 11 nodes, got {self.grid}")

    def level_set(self, domain: Box) -> LevelSetSettings:
        """The preset's solver settings (``fast`` in 3D with :data:`FAST_3D`); with
        ``grid``, that many nodes on the longest axis of ``domain`` and (nearly) square
        cells on the others."""
        extra = dict(FAST_3D) if self.preset == "fast" and len(domain.lower) == 3 else {}
        if not self.grid:
            return preset(self.preset, **extra)
        lengths = np.subtract(domain.upper, domain.lower)
        return preset(self.preset, **extra, grid_shape=tuple(
            max(5, int(round(L / lengths.max() * (self.grid - 1))) + 1) for L in lengths))


@dataclass(frozen=True)
class Plan:
    """The current solve: made at ``time`` for ``evader_id`` with ``capture_radius`` [m].
    ``stochastic``: Prop. 6.1's game of the same state (a stochastic flow; else ``None``)."""

    time: float
    evader_id: str
    result: CaptureGameResult
    capture_radius: float
    stochastic: StochasticPlan | None = None


def _path_control(path, t: float, u_bar: float) -> NDArray[np.float64]:  # type: ignore[no-untyped-def]
    """The path's control at ``t`` (linear in time), at full speed ``u_bar`` (eq. 100)."""
    c = np.array([np.interp(t, path.times, path.controls[:, j])
                  for j in range(path.controls.shape[1])])
    n = float(np.linalg.norm(c))
    return u_bar * c / n if n > 1e-12 else np.zeros_like(c)


def _path_position(path, t: float) -> NDArray[np.float64]:  # type: ignore[no-untyped-def]
    return np.array([np.interp(t, path.times, path.positions[:, j])
                     for j in range(path.positions.shape[1])])


class ReachabilityPlanner(Planner):
    """Mode ``reachability``: the stateful receding-horizon planner of the module text.

    ``domain``: a :class:`~pe_ros.core.domain.Domain` (its obstacles are the game's); a
    plain box has none. ``level_set``: solver settings; default the preset named in
    ``settings``. Each decision carries the plan in force (``Decision.plan``, a
    :class:`Plan`; ``new_plan`` when it was made at that call), the last solve's warnings
    (``notes``) and the reason a replan could not be solved (``error``; then every pursuer
    intercepts). After each call ``intercepting`` holds the pursuers in their end game and
    ``solves`` counts the solves so far.
    """

    def __init__(self, domain: Box, capture_radius: float,
                 settings: ReachabilityPlannerSettings = ReachabilityPlannerSettings(), *,
                 level_set: LevelSetSettings | None = None,
                 progress: Callable[[float, str], None] | None = None) -> None:
        self.domain = Domain.of(domain)
        self.capture_radius = capture_radius
        self.settings = settings
        self.level_set = level_set or settings.level_set(domain)
        self.progress = progress
        self.current: Plan | None = None
        self.solves = 0
        self.intercepting: frozenset[str] = frozenset()
        self.error: str | None = None    # why the last replan failed (None: it did not)
        self.notes: list[str] = []       # the last solve's warnings (e.g. X_f on a wall)
        shape = self.level_set.grid_shape
        n = shape if isinstance(shape, int) else min(shape)
        self.cell = max(hi - lo for lo, hi in zip(domain.lower, domain.upper)) / (n - 1)

    # -- the game -------------------------------------------------------------------------
    def problem(self, snap: FleetSnapshot, flow: FlowField, evader_id: str
                ) -> CaptureGameProblem:
        pursuers = tuple(Player(snap.ids[i], tuple(snap.positions[i].tolist()),
                                float(snap.max_speeds[i])) for i in snap.index(PURSUER))
        j = snap.ids.index(evader_id)
        evader = Player(evader_id, tuple(snap.positions[j].tolist()), float(snap.max_speeds[j]))
        return CaptureGameProblem(flow, self.domain, pursuers, evader,
                                  capture_radius=self.capture_radius, t0=snap.time,
                                  horizon=self.settings.horizon)

    def solve(self, snap: FleetSnapshot, flow: FlowField, evader_id: str, *,
              cancel: Callable[[], bool] | None = None) -> CaptureGameResult:
        self.solves += 1
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", UserWarning)
            res = solve_capture_game(self.problem(snap, flow, evader_id), self.level_set,
                                     progress=self.progress, cancel=cancel)
        self.notes = list(dict.fromkeys(str(w.message) for w in caught
                                        if issubclass(w.category, UserWarning)))
        return res

    def solve_stochastic(self, snap: FleetSnapshot, flow: FlowField, evader_id: str
                         ) -> StochasticPlan | None:
        """Prop. 6.1's game of ``snap`` (module docstring) for a stochastic 2D flow, else
        ``None``; a game that cannot be played adds its reason to ``notes``."""
        if not flow.is_stochastic:
            return None
        if snap.positions.shape[1] != 2:
            self.notes.append("stochastic flow in 3D: the plan is the mean game's (Prop. "
                              "6.1's augmented sets are 2D)")
            return None
        from ..stochastic.stochastic_planner import play_stochastic_game

        try:
            return play_stochastic_game(self.problem(snap, flow, evader_id), self.level_set,
                                        self.settings.confidence)
        except ValueError as exc:
            self.notes.append(f"Prop. 6.1's game not played (mean game only): {exc}")
            return None

    def _target(self, snap: FleetSnapshot) -> str | None:
        free = [i for i in snap.index(EVADER) if not snap.captured[i]]
        if not free:
            return None
        P = snap.positions[snap.index(PURSUER)]
        j = min(free, key=lambda i: float(np.min(np.linalg.norm(P - snap.positions[i], axis=1))))
        return snap.ids[j]

    def needs_replan(self, snap: FleetSnapshot, evader_id: str) -> bool:
        plan = self.current
        if plan is None or plan.evader_id != evader_id:
            return True
        if snap.time - plan.time >= self.settings.replan_period - 1e-9:
            return True
        path = plan.result.paths.get(evader_id)
        if path is not None:
            now = snap.positions[snap.ids.index(evader_id)]
            if np.linalg.norm(now - _path_position(path, snap.time)) > \
                    self.settings.deviation_tolerance:
                return True
        return False

    def in_end_game(self, x: FrozenFlowIntercept) -> bool:
        near = self.settings.end_game_cells * self.cell + self.capture_radius
        return x.distance <= near or x.time <= self.settings.intercept_within

    # -- decision -------------------------------------------------------------------------
    def plan(self, snap: FleetSnapshot, flow: FlowField, *,
             upstream: Decision | None = None) -> Decision:
        d = snap.positions.shape[1]
        target = self._target(snap)
        pursuers = list(snap.index(PURSUER))
        j = snap.ids.index(target) if target is not None else -1
        chase = {snap.ids[i]: frozen_flow_intercept(snap, flow, i, j) for i in pursuers} \
            if target is not None else {}
        end = frozenset(k for k, x in chase.items() if self.in_end_game(x))
        new_plan = False
        if target is not None and not end and self.needs_replan(snap, target):
            try:
                mean = self.solve(snap, flow, target)
                self.current = Plan(snap.time, target, mean, self.capture_radius,
                                    self.solve_stochastic(snap, flow, target))
                self.error, new_plan = None, True
            except ValueError as exc:     # e.g. the evader left the domain: chase, report
                self.current, self.error = None, str(exc)
        res = self.current.result if (self.current is not None and target is not None
                                      and self.current.evader_id == target) else None
        captured = res is not None and res.capture_time is not None
        assignments, controls, intercepting = [], {}, set()
        for i in pursuers:
            pid, u_bar = snap.ids[i], float(snap.max_speeds[i])
            role = Role(res.roles.get(pid, Role.IDLE)) if captured else Role.IDLE  # type: ignore[union-attr]
            u = np.zeros(d)
            if target is not None and (pid in end or not captured or (
                    role == Role.GUARD and self.settings.guards_join) or (
                    role == Role.ACTIVE and pid not in res.paths)):  # type: ignore[union-attr]
                u = u_bar * chase[pid].heading
                intercepting.add(pid)
            elif role == Role.ACTIVE:
                u = _path_control(res.paths[pid], snap.time, u_bar)  # type: ignore[union-attr]
            controls[pid] = u
            if role != Role.IDLE:
                assignments.append(Assignment(
                    pid, target or "", role,
                    float(res.capture_time - snap.time),  # type: ignore[union-attr, operator]
                    tuple(np.asarray(res.capture_point, float).tolist())))  # type: ignore[union-attr]
            else:
                assignments.append(Assignment.idle(pid, d))
        self.intercepting = frozenset(intercepting)
        targets = (target,) if target else ()
        return Decision(snap.time, tuple(assignments), controls, targets,
                        notes=tuple(self.notes), error=self.error,
                        plan=self.current, new_plan=new_plan)

