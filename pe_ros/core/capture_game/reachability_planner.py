"""Receding-horizon pursuit from level-set reachability (chapter 4, sections 4.3-4.5).

The one closed-loop policy of chapter 4: the planner node's ``reachability`` mode, the
offline fleet loop (:func:`pe_ros.core.sim.closed_loop.simulate`) and the point-capture
study of Fig. 31 (:func:`pe_ros.core.capture_game.closed_loop_pursuit.closed_loop_pursuit`) all
call
:class:`ReachabilityPlanner`; they differ only in how they step the vehicles.

At a replan the capture game of the current fleet state is solved
(:func:`pe_ros.core.capture_game.reachability_game.solve_capture_game`): capture time T, capture
point
X_f, roles, and the backtracked optimal paths (eqs. 99-102). Between replans every active
pursuer follows the control of its path at the current time at full speed,
``u* = u_bar grad(phi) / |grad(phi)|`` (eqs. 100, 102); redundant pursuers hold u = 0, and so
do guards unless ``guards_join``. A replan happens every ``replan_period`` simulation seconds
and whenever the evader is farther than ``deviation_tolerance`` from the position its
optimal path predicted (a suboptimal evader, e.g. one on a constant bearing, section 4.5).

End game. Once a pursuer is within ``end_game_cells`` grid cells (plus the capture radius)
of the evader the grid cannot resolve the game any more (the solver refuses it), and once
it could capture within ``intercept_within`` seconds the plan's sampled path is too coarse;
that pursuer then intercepts in the locally frozen flow: with ``d = X_E - X_P`` and the
evader's observed ground velocity relative to the flow at the pursuer,
``q = dX_E/dt - w(X_P)``, the smallest ``tau >= 0`` with ``|d + q tau| = r + u_bar tau``
(:func:`time_to_intercept`) is its time to go and it heads at ``d + q tau``. Freezing the
flow costs ``O(|dw/dX| |d| tau)``. No replan is made while any pursuer is in its end game.
When the last solve predicts escape the pursuers still chase this way (roles ``idle``).

With several evaders the game of chapter 4 is played against the free evader nearest to
any pursuer; the other evaders are left alone until it is captured. The decision has the
shape of the chapter 2 planners (:class:`RelayDecision`), so the same fleet, offline loop
and ROS planner node drive it.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..sim.fleet import FleetSnapshot
from ..flow.flow_field import Box, FlowField
from ..level_set import LevelSetSettings
from .reachability_game import (
    ACTIVE, GUARD, REDUNDANT, CaptureGameProblem, CaptureGameResult, Player, solve_capture_game,
)
from ..relay.relay_pursuit import IDLE, PursuerAssignment, RelayDecision
from ..sim.scenario import EVADER, PURSUER

PRESETS = {"fast": LevelSetSettings.fast, "default": LevelSetSettings.default,
           "accurate": LevelSetSettings.accurate}


@dataclass(frozen=True)
class ReachabilityPlannerSettings:
    replan_period: float = 0.5          # sim seconds between replans
    deviation_tolerance: float = 0.2    # [m] evader off its predicted path -> replan
    guards_join: bool = False           # guards intercept too
    preset: str = "fast"                # level-set preset: fast | default | accurate
    horizon: float = 10.0               # [s] a solve that finds no capture by then: escape
    end_game_cells: float = 3.0         # closer than this many cells (+ r): intercept
    intercept_within: float = 0.0       # [s] capture possible this soon: intercept

    def __post_init__(self) -> None:
        if self.preset not in PRESETS:
            raise ValueError(f"unknown preset {self.preset!r} (known: {', '.join(PRESETS)})")
        if not (self.replan_period > 0 and self.deviation_tolerance > 0 and self.horizon > 0):
            raise ValueError("replan_period, deviation_tolerance and horizon must be > 0")
        if not (self.end_game_cells >= 0 and self.intercept_within >= 0):
            raise ValueError("end_game_cells and intercept_within must be >= 0")


@dataclass
class Plan:
    """The current solve: made at ``time`` for ``evader_id``."""

    time: float
    evader_id: str
    result: CaptureGameResult


def time_to_intercept(d: NDArray[np.float64], q: NDArray[np.float64], u_bar: float,
                      r: float) -> float:
    """Smallest ``tau >= 0`` with ``|d + q tau| = r + u_bar tau`` (``inf`` if none).

    ``d``: evader minus pursuer position, ``q``: the evader's velocity relative to the
    (frozen) flow at the pursuer, ``u_bar``: pursuer speed, ``r``: capture radius."""
    if float(d @ d) <= r * r:
        return 0.0
    a = float(q @ q) - u_bar * u_bar
    b = 2.0 * (float(d @ q) - r * u_bar)
    c = float(d @ d) - r * r
    if abs(a) < 1e-14:
        return c / -b if b < 0 else math.inf
    disc = b * b - 4.0 * a * c
    if disc < 0:
        return math.inf
    roots = sorted(((-b - math.sqrt(disc)) / (2 * a), (-b + math.sqrt(disc)) / (2 * a)))
    pos = [x for x in roots if x >= 0.0]
    return pos[0] if pos else math.inf


@dataclass(frozen=True)
class Intercept:
    """Frozen-flow interception of the evader by one pursuer (see the module text)."""

    time: float                          # tau [s], inf if the pursuer cannot catch up
    distance: float                      # |d| [m]
    heading: NDArray[np.float64]         # unit vector towards d + q tau (d if tau = inf)


def intercept(snap: FleetSnapshot, flow: FlowField, pursuer: int, evader: int) -> Intercept:
    d = snap.positions[evader] - snap.positions[pursuer]
    q = snap.velocities[evader] - flow.velocity(snap.positions[pursuer], snap.time)
    tau = time_to_intercept(d, q, float(snap.max_speeds[pursuer]), snap.capture_radius)
    aim = d + q * tau if math.isfinite(tau) else d
    n = float(np.linalg.norm(aim))
    return Intercept(tau, float(np.linalg.norm(d)), aim / n if n > 1e-12 else np.zeros_like(d))


def _path_control(path, t: float, u_bar: float) -> NDArray[np.float64]:  # type: ignore[no-untyped-def]
    """The path's control at ``t`` (linear in time), at full speed ``u_bar`` (eq. 100)."""
    c = np.array([np.interp(t, path.times, path.controls[:, j])
                  for j in range(path.controls.shape[1])])
    n = float(np.linalg.norm(c))
    return u_bar * c / n if n > 1e-12 else np.zeros_like(c)


def _path_position(path, t: float) -> NDArray[np.float64]:  # type: ignore[no-untyped-def]
    return np.array([np.interp(t, path.times, path.positions[:, j])
                     for j in range(path.positions.shape[1])])


class ReachabilityPlanner:
    """Stateful receding-horizon planner; call it like a chapter 2 planner.

    ``level_set``: solver settings; default the preset named in ``settings``.
    After each call ``intercepting`` holds the pursuers in their end game, and ``error``
    the reason the last replan could not be solved (then every pursuer intercepts);
    ``notes`` the last solve's warnings, for the caller to report.
    """

    def __init__(self, domain: Box, capture_radius: float,
                 settings: ReachabilityPlannerSettings = ReachabilityPlannerSettings(), *,
                 level_set: LevelSetSettings | None = None, obstacles: tuple = (),
                 progress: Callable[[float, str], None] | None = None) -> None:
        self.domain = domain
        self.capture_radius = capture_radius
        self.settings = settings
        self.level_set = level_set or PRESETS[settings.preset]()
        self.obstacles = obstacles
        self.progress = progress
        self.plan: Plan | None = None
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
                                  horizon=self.settings.horizon, obstacles=self.obstacles)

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

    def _target(self, snap: FleetSnapshot) -> str | None:
        free = [i for i in snap.index(EVADER) if not snap.captured[i]]
        if not free:
            return None
        P = snap.positions[snap.index(PURSUER)]
        j = min(free, key=lambda i: float(np.min(np.linalg.norm(P - snap.positions[i], axis=1))))
        return snap.ids[j]

    def needs_replan(self, snap: FleetSnapshot, evader_id: str) -> bool:
        plan = self.plan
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

    def in_end_game(self, x: Intercept) -> bool:
        near = self.settings.end_game_cells * self.cell + self.capture_radius
        return x.distance <= near or x.time <= self.settings.intercept_within

    # -- decision -------------------------------------------------------------------------
    def __call__(self, snap: FleetSnapshot, flow: FlowField) -> RelayDecision:
        d = snap.positions.shape[1]
        target = self._target(snap)
        pursuers = list(snap.index(PURSUER))
        j = snap.ids.index(target) if target is not None else -1
        chase = {snap.ids[i]: intercept(snap, flow, i, j) for i in pursuers} \
            if target is not None else {}
        end = frozenset(k for k, x in chase.items() if self.in_end_game(x))
        if target is not None and not end and self.needs_replan(snap, target):
            try:
                self.plan = Plan(snap.time, target, self.solve(snap, flow, target))
                self.error = None
            except ValueError as exc:     # e.g. the evader left the domain: chase, report
                self.plan, self.error = None, str(exc)
        res = self.plan.result if (self.plan is not None and target is not None
                                   and self.plan.evader_id == target) else None
        captured = res is not None and res.capture_time is not None
        assignments, controls, intercepting = [], {}, set()
        for i in pursuers:
            pid, u_bar = snap.ids[i], float(snap.max_speeds[i])
            role = res.roles.get(pid, IDLE) if captured else IDLE   # type: ignore[union-attr]
            u = np.zeros(d)
            if target is not None and (pid in end or not captured or (
                    role == GUARD and self.settings.guards_join) or (
                    role == ACTIVE and pid not in res.paths)):     # type: ignore[union-attr]
                u = u_bar * chase[pid].heading
                intercepting.add(pid)
            elif role == ACTIVE:
                u = _path_control(res.paths[pid], snap.time, u_bar)  # type: ignore[union-attr]
            controls[pid] = u
            if role in (ACTIVE, GUARD, REDUNDANT):
                assignments.append(PursuerAssignment(
                    pid, target or "", role,
                    float(res.capture_time - snap.time),                  # type: ignore
                    tuple(np.asarray(res.capture_point, float).tolist())))  # type: ignore
            else:
                assignments.append(PursuerAssignment(pid, "", IDLE, float("nan"),
                                                     (float("nan"),) * d))
        self.intercepting = frozenset(intercepting)
        targets = (target,) if target else ()
        return RelayDecision(snap.time, tuple(assignments), controls,
                             np.zeros((len(assignments), len(targets))), targets)

