"""The planner contract and the registry of planning modes.

Contract for subclasses of :class:`Planner`
-------------------------------------------
1. ``plan(snapshot, flow, *, upstream=None) -> Decision`` is called once per fleet state,
   in time order, with the :class:`~pe_ros.core.sim.fleet.FleetSnapshot` of that state and
   the scenario's flow; it returns a :class:`~pe_ros.core.sim.decision.Decision` stamped
   with ``snapshot.time``. The planner never reads a clock.
2. ``Decision.controls`` holds u [m/s] (relative to the flow, ``|u| <= max_speed``) for
   every vehicle the planner steers; ``Decision.assignments`` one entry per pursuer of the
   snapshot, in its order, with a :class:`~pe_ros.core.sim.decision.Role`.
3. A planner may keep state between calls (a receding-horizon plan, warm starts); a new
   instance starts afresh, so "reset" means "build another one".
4. Failures that the planner can work around are reported in ``Decision.error`` /
   ``Decision.notes`` with a fallback control (the caller logs them); ``plan`` raises only
   for input it cannot use at all (e.g. a snapshot of another dimension).
5. ``upstream`` is the decision of the planner before this one in a chain: a controller
   (GT-DDP, chapters 7-8) steers the pairs that an assignment planner made. Assignment
   planners ignore it.

The modes a scenario can name in ``planner.mode`` are :data:`MODES`, built by
:func:`planner_for`; the offline closed loop (:func:`pe_ros.core.sim.closed_loop.simulate`)
and the planner node get their planner here, so both run the same arithmetic.

* ``relay`` - section 2.3 (eq. 7 and the Zermelo law), :class:`RelayPlanner`;
* ``zvd`` - sections 2.4-2.6: Method I or II with the Zermelo or ROLS law, with the
  Zermelo-Voronoi diagram attached to each decision,
  :class:`~pe_ros.core.relay.multi_target_assignment.SequentialPlanner`;
* ``predictive`` - issue 18, beyond chapter 2: the relay (or Method II, from
  ``planner.method``) on predicted intercepts of targets moving at their estimated
  velocities, with eq. (7) as the fallback,
  :class:`~pe_ros.core.relay.predictive_planner.PredictivePlanner`;
* ``reachability`` - chapter 4: the receding-horizon level-set capture game,
  :class:`~pe_ros.core.capture_game.reachability_planner.ReachabilityPlanner`; in 3D with
  several evaders, chapter 5's team game (the ``team`` mode);
* ``team`` - chapter 5: Prop. 5.1 teams fixed at the first decision, then one receding-horizon
  capture game per team, :class:`~pe_ros.core.capture_game.team_planner.TeamPlanner`.

The controllers a scenario can name in ``controller.type`` (besides ``none``) are
:data:`CONTROLLERS`, built by :func:`controller_for`; a controller is a planner that runs
after the mode's planner in a chain (contract item 5):

* ``gtddp`` - chapters 7-8: GT-DDP in receding horizon for every assigned pair,
  :class:`~pe_ros.core.gtddp.receding_horizon.GtddpSteering`.
"""

from __future__ import annotations

import abc
from collections.abc import Callable

from .flow.flow_field import FlowField
from .sim.decision import Decision
from .sim.fleet import FleetSnapshot
from .sim.scenario import Scenario

Progress = Callable[[float, str], None]


class Planner(abc.ABC):
    """A planning mode (see the module's contract)."""

    @abc.abstractmethod
    def plan(self, snapshot: FleetSnapshot, flow: FlowField, *,
             upstream: Decision | None = None) -> Decision:
        """The decision for one fleet state (contract items 1-5)."""


def _relay(scenario: Scenario, **_: object) -> Planner:
    from .relay.relay_pursuit import RelayPlanner

    return RelayPlanner()


def _zvd(scenario: Scenario, **_: object) -> Planner:
    from .relay.multi_target_assignment import AssignmentSettings, SequentialPlanner

    return SequentialPlanner(AssignmentSettings(scenario.planner.method, scenario.planner.law,
                                                diagram=True))


def _predictive(scenario: Scenario, **_: object) -> Planner:
    from .relay.predictive_planner import PredictivePlanner, PredictiveSettings

    return PredictivePlanner(PredictiveSettings(method=scenario.planner.method))


def _team(scenario: Scenario, *, reachability: object = None,
          progress: Progress | None = None, **_: object) -> Planner:
    from .capture_game.team_planner import TeamPlanner

    return TeamPlanner(scenario.domain, scenario.simulation.capture_radius,
                       reachability or reachability_settings(scenario),  # type: ignore[arg-type]
                       progress=progress)


def _reachability(scenario: Scenario, *, reachability: object = None,
                  progress: Progress | None = None, **_: object) -> Planner:
    from .capture_game.reachability_planner import ReachabilityPlanner

    if scenario.dimension == 3 and len(scenario.evaders) > 1:     # chapter 5: teams
        return _team(scenario, reachability=reachability, progress=progress)
    return ReachabilityPlanner(scenario.domain, scenario.simulation.capture_radius,
                               reachability or reachability_settings(scenario),  # type: ignore[arg-type]
                               progress=progress)


#: planner.mode -> factory(scenario, **options) (the one list of mode names)
MODES: dict[str, Callable[..., Planner]] = {
    "relay": _relay, "zvd": _zvd, "predictive": _predictive, "reachability": _reachability,
    "team": _team}


def _gtddp(scenario: Scenario, **overrides: float) -> Planner:
    from .gtddp.gtddp import GTDDPSettings
    from .gtddp.receding_horizon import GtddpSteering, RecedingHorizonSettings

    c = scenario.controller
    value = {k: overrides.get(k, getattr(c, k)) for k in ("horizon", "period", "gamma",
                                                          "iterations")}
    settings = RecedingHorizonSettings(
        horizon=value["horizon"], period=value["period"],
        solver=GTDDPSettings(n_steps=c.n_steps, gamma=value["gamma"],
                             max_iterations=int(value["iterations"])))
    return GtddpSteering(scenario.flow, settings,
                         speeds={v.id: v.max_speed for v in scenario.vehicles},
                         pursuers=tuple(v.id for v in scenario.pursuers),
                         optimal_evaders=tuple(c.optimal_evaders),
                         in_flow={v.id: v.affected_by_flow for v in scenario.vehicles})


#: controller.type -> factory(scenario, **overrides) ("none" is no controller)
CONTROLLERS: dict[str, Callable[..., Planner]] = {"gtddp": _gtddp}


def controller_for(scenario: Scenario, **overrides: float) -> Planner | None:
    """The scenario's controller (None for ``controller.type: none``); ``overrides``
    replace controller settings (``horizon``, ``period``, ``gamma``, ``iterations``)."""
    kind = scenario.controller.kind
    if kind == "none":
        return None
    if kind not in CONTROLLERS:
        raise ValueError(f"unknown controller {kind!r} (known: none, {', '.join(CONTROLLERS)})")
    return CONTROLLERS[kind](scenario, **overrides)


def planner_for(scenario: Scenario, *, mode: str | None = None,
                reachability: object = None, progress: Progress | None = None) -> Planner:
    """The planner of ``mode`` (default: the scenario's ``planner.mode``).

    ``reachability``: :class:`~pe_ros.core.capture_game.reachability_planner.
    ReachabilityPlannerSettings` overriding the scenario's; ``progress(fraction, message)``
    is called during long solves. Raises ``ValueError`` for an unknown mode.
    """
    mode = mode or scenario.planner.mode
    if mode not in MODES:
        raise ValueError(f"unknown planner mode {mode!r} (known: {', '.join(MODES)})")
    return MODES[mode](scenario, reachability=reachability, progress=progress)


def plays_stochastic_game(scenario: Scenario, mode: str | None = None) -> bool:
    """Whether ``mode`` (default the scenario's) plays Prop. 6.1's game in the scenario's
    flow: a stochastic flow, mode ``reachability`` or ``team``, 2D."""
    mode = mode or scenario.planner.mode
    return bool(scenario.flow.is_stochastic and mode in ("reachability", "team")
                and scenario.dimension == 2)


def stochastic_note(scenario: Scenario, mode: str | None = None, *,
                    confidence: float | None = None) -> str | None:
    """How ``mode`` (default the scenario's) treats a stochastic flow (chapter 6), as one
    log line; ``None`` for a deterministic flow. ``reachability`` and ``team`` in 2D play
    Prop. 6.1's game beside the mean game (per team); every other mode (and 3D) plans on
    the mean field F alone (a :class:`~pe_ros.core.flow.stochastic_flow.StochasticFlow`'s
    velocity is F, eq. 130). ``confidence``: the planner's beta (default the settings')."""
    flow = scenario.flow
    if not flow.is_stochastic:
        return None
    mode = mode or scenario.planner.mode
    if plays_stochastic_game(scenario, mode):
        c = reachability_settings(scenario).confidence if confidence is None else confidence
        return (f"stochastic flow: {mode} plays Prop. 6.1's game (augmented sets, "
                f"confidence {c:g}) at every replan; commands follow the mean game")
    where = "in 3D" if mode in ("reachability", "team") else f"mode {mode!r}"
    return (f"stochastic flow: {where} plans on the mean field F (eq. 130); the diffusion G "
            "is ignored by the planner (the simulator still applies it)")


def reachability_settings(scenario: Scenario):  # type: ignore[no-untyped-def]
    """The scenario's receding-horizon settings (chapter 4); the end game looks one
    simulation step ahead."""
    from .capture_game.reachability_planner import ReachabilityPlannerSettings

    p = scenario.planner
    return ReachabilityPlannerSettings(
        replan_period=p.replan_period, deviation_tolerance=p.deviation_tolerance,
        guards_join=p.guards_join, preset=p.level_set_preset, horizon=p.horizon,
        intercept_within=scenario.simulation.dt)
