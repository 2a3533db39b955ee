"""When a live fleet takes its next step: start-up, real-time pacing and lockstep.

The ``fleet_sim`` node owns a :class:`Pacer` per scenario and asks :meth:`Pacer.tick` on
every timer tick (and on every command when running as fast as possible); it answers with
what to do now. Wall time is an argument (``now``, seconds of a monotonic clock): the pacer
never reads a clock.

- Start: once the node reports everyone there (``ready()``) for ``start_delay`` wall
  seconds -> ``START`` (publish "running" and state 0).
- Pacing: with ``real_time_factor`` r > 0 steps are at least dt / r wall seconds apart
  (late steps are not caught up twice); r = 0 steps as fast as the answers come.
- Lockstep: the next step waits until every commanded vehicle has sent a command since the
  last state was published, or ``lockstep_timeout`` wall seconds passed (``STEP`` with the
  vehicles that did not answer in ``missing``). State 0 is sent again (``RESEND``) every
  ``resend_after`` wall seconds while nobody has answered it.
- A tick that comes more than ``starved_after`` wall seconds after the previous one (the node's
  executor was blocked: in one process, by a planner's long first decision) does not time
  out: it waits once, so that the answers queued behind the block are taken first.
- End: once the fleet is done, ``FINISH`` once, then ``WAIT`` for ever.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from .scenario import SimulationSettings

WAIT = "wait"
START = "start"
RESEND = "resend"
STEP = "step"
FINISH = "finish"


@dataclass(frozen=True)
class PacingSettings:
    """How a live run is paced against the wall clock (module docstring).

    Built once per run from the scenario's :class:`SimulationSettings` by :meth:`of`, with
    the node's overrides.
    """

    dt: float                       # simulation step [s]
    real_time_factor: float         # sim s per wall s; 0 = as fast as possible
    lockstep: bool
    lockstep_timeout: float         # wall s
    start_delay: float              # wall s between "everyone is there" and step 0
    resend_after: float = 0.5       # wall s without an answer to state 0 -> send it again
    starved_after: float = 0.25     # wall s between ticks that mean a blocked executor

    @classmethod
    def of(cls, simulation: SimulationSettings, *, real_time_factor: float = -1.0,
           lockstep: bool | None = None, start_delay: float = 0.5) -> PacingSettings:
        """The scenario's pacing; ``real_time_factor < 0`` and ``lockstep=None`` keep the
        scenario's values."""
        return cls(simulation.dt,
                   simulation.real_time_factor if real_time_factor < 0 else real_time_factor,
                   simulation.lockstep if lockstep is None else lockstep,
                   simulation.lockstep_timeout, start_delay)


@dataclass(frozen=True)
class Tick:
    """The answer of :meth:`Pacer.tick`: what the fleet node does now."""

    action: str                     # WAIT | START | RESEND | STEP | FINISH
    missing: tuple[str, ...] = ()   # STEP after a lockstep timeout: who did not answer


class Pacer:
    """Start-up, pacing and lockstep bookkeeping of one run (see the module docstring)."""

    def __init__(self, settings: PacingSettings, commanded: Iterable[str]) -> None:
        self.settings = settings
        self.commanded = frozenset(commanded)
        self.fresh: set[str] = set()     # vehicles that answered the last published state
        self.started = False
        self.finished = False
        self.ready_since: float | None = None
        self.last_publish = 0.0
        self.next_step = 0.0
        self.last_tick: float | None = None

    def command(self, vehicle_id: str) -> bool:
        """A command from ``vehicle_id`` arrived; True if the fleet should tick at once
        (running as fast as possible)."""
        self.fresh.add(vehicle_id)
        return self.started and self.settings.real_time_factor == 0.0

    def commands(self, vehicle_ids: Iterable[str]) -> bool:
        """:meth:`command` for several vehicles at once (one fleet-wide command message)."""
        self.fresh.update(vehicle_ids)
        return self.started and self.settings.real_time_factor == 0.0

    def published(self, now: float) -> None:
        """A state was published at wall time ``now``: wait for fresh answers to it."""
        self.fresh = set()
        self.last_publish = now

    def tick(self, now: float, *, ready: Callable[[], bool], done: bool,
             first_step: bool) -> Tick:
        """What to do at wall time ``now``. ``ready()``: everyone the run waits for is
        there (asked only before the start); ``done``: the fleet has ended; ``first_step``:
        the fleet is still at step 0."""
        s = self.settings
        starved = self.last_tick is not None and now - self.last_tick > s.starved_after
        self.last_tick = now
        if not self.started:
            if ready():
                if self.ready_since is None:
                    self.ready_since = now
                if now - self.ready_since >= s.start_delay:
                    self.started = True
                    return Tick(START)
            return Tick(WAIT)
        if done:
            if self.finished:
                return Tick(WAIT)
            self.finished = True
            return Tick(FINISH)
        if s.real_time_factor > 0 and now < self.next_step:
            return Tick(WAIT)
        missing: tuple[str, ...] = ()
        if s.lockstep and not self.commanded <= self.fresh:
            waited = now - self.last_publish
            if waited < s.lockstep_timeout or starved:
                if not starved and not self.fresh and waited > s.resend_after and first_step:
                    return Tick(RESEND)
                return Tick(WAIT)
            missing = tuple(sorted(self.commanded - self.fresh))
        if s.real_time_factor > 0:
            self.next_step = max(now, self.next_step) + s.dt / s.real_time_factor
        return Tick(STEP, missing)
