"""Receding-horizon team pursuit: chapter 5's game played live (sections 5.2-5.4).

The closed-loop policy of planner mode ``reachability`` for scenarios with several evaders
in 3D (:func:`pe_ros.core.planners.planner_for` picks it): at the first decision the
pursuers are partitioned into teams from the fronts (:func:`~.team_assignment.assign_teams`:
Prop. 5.1, or the min-max rule), and the partition stays fixed, as section 5.2's
decomposition has it (Problem 5.1 is solved once at ``t0``). Then each team plays the
many-pursuer / one-evader game of Problem 5.2 against its evader with the chapter 4
receding-horizon policy (:class:`~.reachability_planner.ReachabilityPlanner`, one per team,
on the fleet restricted to the team and its evader): Theorem 5.1's capture time ``T_j``,
``X_f``, roles (active / guard / redundant, section 5.4.2) and the backtracked paths of eqs.
(118)-(121), re-solved every ``replan_period`` and when the evader leaves its predicted
path, with the frozen-flow intercept of the end game. The teams do not interact: a pursuer
whose evader is captured stays idle (u = 0); so does a pursuer in no team.

Why one :class:`ReachabilityPlanner` per team and not one solve of
:func:`~.team_game.solve_team_game` per replan: the team games are independent (each
pursuer captures at most one evader), so each team replans on its own schedule, and the
first plans equal the offline ``solve_team_game`` on the same grid (same teams, same
one-evader problems).

Solver settings: the planner settings' preset (``ReachabilityPlannerSettings.level_set``;
``fast`` in 3D is WENO5 + TVD-RK3 at CFL 1.0 of the directional rate on the 5-cell band,
2 stage threads, :data:`~.reachability_planner.FAST_3D`) on :data:`DEFAULT_GRID_3D` nodes
unless the settings name a grid. What a live replan costs (docs/chapter5.md, "2026-12-18:
the live replan"): after the first decision only the team whose evader left its predicted
path, or whose period ran out, replans, and its game is the remaining one (front steps
about proportional to the time left).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..domain import Box, Domain
from ..flow.flow_field import FlowField
from ..level_set.settings import LevelSetSettings
from ..planners import Planner
from ..sim.decision import Assignment, Decision
from ..sim.fleet import FleetSnapshot
from ..sim.scenario import EVADER, PURSUER
from .reachability_planner import Plan, ReachabilityPlanner, ReachabilityPlannerSettings
from .team_assignment import RULES, TeamAssignment, TeamGameProblem, assign_teams

#: nodes on the longest axis of a 3D game when the settings name no grid (8x dearer per
#: halving of the cell; ``pe-ros solve reach`` uses the same default)
DEFAULT_GRID_3D = 33


@dataclass(frozen=True)
class TeamPlan:
    """The plans in force at ``time`` [s]: evader id -> its team's :class:`Plan`
    (``plans``); ``fresh``: the evader ids whose plan was made at this decision;
    ``assignment``: the fixed teams (made at the first decision)."""

    time: float
    plans: dict[str, Plan]
    fresh: tuple[str, ...]
    assignment: TeamAssignment

    @property
    def new_plans(self) -> tuple[Plan, ...]:
        """The plans made at this decision, in evader order."""
        return tuple(self.plans[e] for e in self.fresh)


class TeamPlanner(Planner):
    """Chapter 5's team game in receding horizon (module docstring).

    ``domain``, ``capture_radius`` [m], ``settings`` and ``level_set`` as in
    :class:`ReachabilityPlanner` (one per team, all with these); ``rule``: the assignment
    rule (:data:`~.team_assignment.RULES`). ``Decision.plan`` is a :class:`TeamPlan`
    (``new_plan`` when any team replanned); ``Decision.target_ids`` the free evaders with a
    team. After a call, ``teams`` holds evader id -> pursuer ids (``None`` before the first)
    and ``solves`` counts the team solves so far (the assignment not included).
    """

    def __init__(self, domain: Box, capture_radius: float,
                 settings: ReachabilityPlannerSettings | None = None, *,
                 rule: str = "prop_5_1", level_set: LevelSetSettings | None = None,
                 progress: Callable[[float, str], None] | None = None) -> None:
        if rule not in RULES:
            raise ValueError(f"unknown team rule {rule!r} (known: {', '.join(RULES)})")
        self.domain = Domain.of(domain)
        self.capture_radius = capture_radius
        settings = settings or ReachabilityPlannerSettings()
        if not settings.grid and len(domain.lower) == 3:    # a 2D preset's grid, cubed: too big
            settings = replace(settings, grid=DEFAULT_GRID_3D)
        self.settings = settings
        self.level_set = level_set or settings.level_set(domain)
        self.rule = rule
        self.progress = progress
        self.assignment: TeamAssignment | None = None
        self.team_planners: dict[str, ReachabilityPlanner] = {}

    @property
    def teams(self) -> dict[str, tuple[str, ...]] | None:
        return None if self.assignment is None else self.assignment.teams

    @property
    def solves(self) -> int:
        return sum(p.solves for p in self.team_planners.values())

    def problem(self, snap: FleetSnapshot, flow: FlowField) -> TeamGameProblem:
        """The team game of ``snap`` (eqs. 108-109): every pursuer, every free evader."""
        def players(idx):  # type: ignore[no-untyped-def]
            return tuple((snap.ids[i], tuple(snap.positions[i].tolist()),
                          float(snap.max_speeds[i])) for i in idx)
        free = [i for i in snap.index(EVADER) if not snap.captured[i]]
        return TeamGameProblem(flow, self.domain, players(snap.index(PURSUER)), players(free),
                               capture_radius=self.capture_radius, t0=snap.time,
                               horizon=self.settings.horizon)

    def _assign(self, snap: FleetSnapshot, flow: FlowField) -> TeamAssignment:
        self.assignment = assign_teams(self.problem(snap, flow), self.level_set,
                                       rule=self.rule)
        self.team_planners = {
            e: ReachabilityPlanner(self.domain, self.capture_radius, self.settings,
                                   level_set=self.level_set, progress=self.progress)
            for e, team in self.assignment.teams.items() if team}
        return self.assignment

    def plan(self, snap: FleetSnapshot, flow: FlowField, *,
             upstream: Decision | None = None) -> Decision:
        d = snap.positions.shape[1]
        if not len(snap.index(EVADER)) or snap.captured[snap.index(EVADER)].all():
            return Decision(snap.time, tuple(Assignment.idle(snap.ids[i], d)
                                             for i in snap.index(PURSUER)),
                            {snap.ids[i]: np.zeros(d) for i in snap.index(PURSUER)})
        try:
            assignment = self.assignment or self._assign(snap, flow)
        except ValueError as exc:      # e.g. a grid too coarse for r: hold, report, retry
            return Decision(snap.time, tuple(Assignment.idle(snap.ids[i], d)
                                             for i in snap.index(PURSUER)),
                            {snap.ids[i]: np.zeros(d) for i in snap.index(PURSUER)},
                            error=f"team assignment failed: {exc}")
        captured = {v for v, c in zip(snap.ids, snap.captured) if c}
        by_pursuer: dict[str, Assignment] = {}
        controls = {snap.ids[i]: np.zeros(d) for i in snap.index(PURSUER)}
        notes: list[str] = []
        errors: list[str] = []
        plans: dict[str, Plan] = {}
        fresh: list[str] = []
        targets: list[str] = []
        for ev, sub_planner in self.team_planners.items():
            if ev in captured:
                continue
            team = assignment.teams[ev]
            dec = sub_planner.plan(snap.restricted(frozenset((*team, ev))), flow)
            targets.append(ev)
            controls.update(dec.controls)
            by_pursuer.update({a.pursuer_id: a for a in dec.assignments})
            notes.extend(f"team {ev}: {n}" for n in dec.notes)
            if dec.error:
                errors.append(f"team {ev}: {dec.error}")
            if dec.plan is not None:
                plans[ev] = dec.plan
                if dec.new_plan:
                    fresh.append(ev)
        assignments = tuple(by_pursuer.get(snap.ids[i]) or Assignment.idle(snap.ids[i], d)
                            for i in snap.index(PURSUER))
        return Decision(snap.time, assignments, controls, tuple(targets), notes=tuple(notes),
                        error="; ".join(errors) or None,
                        plan=TeamPlan(snap.time, plans, tuple(fresh), assignment),
                        new_plan=bool(fresh))
