"""The one offline closed loop: the fleet (:mod:`.fleet`) driven by planners, without ROS.

Follows the live system step for step: at each step time the planners decide from the
current fleet state, their commands are held for one dt, the fleet advances and captures
are tested at the step's end. Run live in lockstep, the ROS nodes perform exactly this
sequence, which is why a lockstep live run reproduces :func:`simulate`.

Several planners form a chain: each one decides on the state with the commands of the ones
before it already set (so it sees their current velocities) and gets the previous decision
as ``upstream``; the last decision is the one logged. Fig. 31's study puts an evader
strategy first and the pursuers' planner second.

Events (scipy ``solve_ivp`` style) find instants the step-end tests miss; a ``terminal``
event ends the run there, the others are recorded. Two kinds:

* :class:`Crossing` - scipy's own kind: ``g(positions, t) -> float`` with ``direction``
  (+1: g rising through zero, -1: falling, 0: either). ``g`` is evaluated at both ends of
  every step; where its sign changes, the instant is located by Brent's method on the
  fleet's own motion inside the step (:meth:`Fleet.preview`, the held controls and the
  exact flow integration), to ``xtol``.
* :class:`Event` - a locator for what a sign change cannot see: called with the state,
  the decision and the coming step length ``h``, it returns ``None`` or an
  :class:`EventHit` at ``t + tau`` (``0 <= tau <= h``). With ``when = "state"`` it is
  checked before anyone decides (stop conditions such as "the evader left the domain",
  ``tau = 0``), otherwise after the decision (an interception inside the step, which
  point capture needs: a distance touches zero without changing sign).
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from ..flow.flow_field import FlowField
from .decision import AssignmentLog, Decision
from .fleet import Capture, Fleet, FleetSnapshot
from .scenario import Scenario

CAPTURED, TIME_LIMIT, CANCELLED = "captured", "time_limit", "cancelled"


class PlannerLike(Protocol):
    """What the loop needs of a planner (:class:`pe_ros.core.planners.Planner`)."""

    def plan(self, snapshot: FleetSnapshot, flow: FlowField, *,
             upstream: Decision | None = None) -> Decision: ...


@dataclass(frozen=True)
class EventHit:
    """An event at ``time`` = step time + ``tau`` [s].

    ``status``/``message`` become the run's if the event is terminal; ``positions``: where
    the event puts the vehicles it concerns at that instant (the others are recorded where
    they were at the step's start); ``vehicle``: the vehicle that caused it (a capturer).
    """

    tau: float
    status: str
    message: str
    positions: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)
    vehicle: str | None = None
    time: float = float("nan")


class Event(Protocol):
    """``event(snapshot, decision, h) -> EventHit | None`` (module docstring).

    ``decision`` is None for ``when == "state"`` events.
    """

    @property
    def terminal(self) -> bool: ...

    @property
    def when(self) -> str: ...         # "state" | "step"

    def __call__(self, snapshot: FleetSnapshot, decision: Decision | None, h: float, /
                 ) -> EventHit | None: ...


@dataclass(frozen=True)
class Crossing:
    """A scipy-style event: fires where ``g(positions (n, d), t)`` crosses zero in a step.

    ``direction``: +1 only when g rises through zero, -1 only when it falls, 0 both.
    ``status``/``message`` describe the hit (``{time}`` in the message is replaced by the
    instant); ``xtol`` [s] is the accuracy of the located instant.
    """

    g: Callable[[NDArray[np.float64], float], float]
    status: str
    message: str
    direction: int = 0
    terminal: bool = True
    xtol: float = 1e-12

    def fires(self, g0: float, g1: float) -> bool:
        """Does a change from ``g0`` to ``g1`` count (sign change in the direction)?"""
        if self.direction >= 0 and g0 < 0.0 <= g1:
            return True
        return self.direction <= 0 and g0 > 0.0 >= g1


@dataclass(frozen=True)
class PursuitResult:
    """Outcome of :func:`simulate`.

    ``times`` (k,) [s]; ``positions`` (k, n, d) [m] (the last row at a terminal event's
    instant if there was one); ``controls`` (s, n, d) [m/s], u held over each full step.
    ``status``: ``"captured"`` (every evader, or a terminal capture event),
    ``"time_limit"``, ``"cancelled"`` or a terminal event's own status.
    """

    success: bool                         # every evader captured (or a terminal capture)
    status: str
    message: str
    captures: tuple[Capture, ...]
    assignment_changes: tuple[tuple[float, str, str], ...]   # (time, target, pursuer)
    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    ids: tuple[str, ...]
    steps: int
    wall_time: float = field(default=0.0)
    controls: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 0)))
    events: tuple[EventHit, ...] = ()

    @property
    def capture_time(self) -> float:
        """Time the last evader was captured; inf if not all were."""
        return max(c.time for c in self.captures) if self.success else float("inf")


def simulate(
    scenario: Scenario,
    *,
    planner: PlannerLike | Sequence[PlannerLike] | None = None,
    events: Sequence[Event] = (),
    crossings: Sequence[Crossing] = (),
    progress: Callable[[float], None] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> PursuitResult:
    """Run the scenario to capture of all evaders, ``t_max`` or a terminal event.

    ``planner``: one planner or a chain (module docstring); default the relay of
    section 2.3. ``events``, ``crossings``: the two kinds of events of the module
    docstring. ``progress(t)`` is called after every step, ``cancel()`` before it.
    To let a subset of pursuers play alone, pass ``scenario.with_pursuers(ids)``.
    """
    start = _time.perf_counter()
    chain = _chain(planner)
    fleet = Fleet(scenario)
    flow = scenario.flow
    log = AssignmentLog()
    times, positions = [fleet.time], [fleet.positions.copy()]
    controls: list[NDArray[np.float64]] = []
    hits: list[EventHit] = []

    def result(status: str, message: str, success: bool) -> PursuitResult:
        d = scenario.dimension
        return PursuitResult(
            success=success, status=status, message=message, captures=tuple(fleet.captures),
            assignment_changes=tuple(log.changes), times=np.array(times),
            positions=np.array(positions), ids=fleet.ids, steps=fleet.step_index,
            wall_time=_time.perf_counter() - start,
            controls=np.array(controls).reshape(-1, len(fleet.ids), d), events=tuple(hits))

    def at_event(snap: FleetSnapshot, hit: EventHit, event: Event) -> PursuitResult | None:
        hit = EventHit(hit.tau, hit.status, hit.message, hit.positions, hit.vehicle,
                       snap.time + hit.tau)
        hits.append(hit)
        if not event.terminal:
            return None
        if hit.positions:
            times.append(hit.time)
            positions.append(np.array([hit.positions.get(k, fleet.positions[i])
                                       for i, k in enumerate(fleet.ids)], dtype=float))
        return result(hit.status, hit.message, hit.status == CAPTURED)

    while not fleet.done:
        if cancel is not None and cancel():
            return result(CANCELLED, "cancelled", False)
        h = min(scenario.simulation.dt, scenario.simulation.t_max - fleet.time)
        for event in events:
            if event.when == "state":
                state = fleet.snapshot()
                hit = event(state, None, h)
                if hit is not None and (out := at_event(state, hit, event)) is not None:
                    return out
        decision: Decision | None = None
        for p in chain:
            snap = fleet.snapshot()
            decision = p.plan(snap, flow, upstream=decision)
            for vid, u in decision.controls.items():
                fleet.set_command(vid, u)
        snap = fleet.snapshot()
        if decision is not None:
            log.update(snap.time, decision.active_pursuer_of())
        for event in events:
            if event.when == "step":
                hit = event(snap, decision, h)
                if hit is not None and (out := at_event(snap, hit, event)) is not None:
                    return out
        controls.append(fleet.controls())
        if crossings:
            t0, dt = fleet.time, scenario.simulation.dt
            g0 = [c.g(fleet.positions, t0) for c in crossings]
            end = fleet.preview(dt)
            found = []
            for c, a in zip(crossings, g0):
                if c.fires(a, c.g(end, t0 + dt)):
                    tau = brentq(lambda s, c=c, t0=t0: c.g(fleet.preview(s), t0 + s),
                                 0.0, dt,
                                 xtol=c.xtol)
                    found.append((tau, c))
            for tau, c in sorted(found, key=lambda f: f[0]):
                at = fleet.preview(tau)
                hit = EventHit(tau, c.status, c.message.replace("{time}", f"{t0 + tau:.6f}"),
                               dict(zip(fleet.ids, at)), None, t0 + tau)
                hits.append(hit)
                if c.terminal:
                    times.append(hit.time)
                    positions.append(at)
                    return result(hit.status, hit.message, hit.status == CAPTURED)
        fleet.step()
        times.append(fleet.time)
        positions.append(fleet.positions.copy())
        if progress is not None:
            progress(fleet.time)
    ok = fleet.evaders_left == 0
    msg = (f"all {len(scenario.evaders)} evaders captured by t = {fleet.time:.3f} s" if ok
           else f"{fleet.evaders_left} evader(s) free at the time limit t = {fleet.time:.3f} s")
    return result(CAPTURED if ok else TIME_LIMIT, msg, ok)


def _chain(planner: PlannerLike | Sequence[PlannerLike] | None) -> list[PlannerLike]:
    if planner is None:
        from ..relay.relay_pursuit import RelayPlanner

        return [RelayPlanner()]
    if isinstance(planner, Sequence):
        return list(planner)
    return [planner]
