"""Interception in a locally frozen flow: the end game of chapter 4's receding horizon.

A pursuer at X_P with speed u_bar, an evader at X_E whose ground velocity relative to the
flow at the pursuer is ``q = dX_E/dt - w(X_P)`` and a capture radius r: with the flow
frozen at X_P, both move in the same uniform current, so in its frame the pursuer meets the
evader at the smallest ``tau >= 0`` with ``|d + q tau| = r + u_bar tau`` (``d = X_E - X_P``),
heading at ``d + q tau``. Freezing the flow costs ``O(|dw/dX| |d| tau)``.

With a stationary target unaffected by a steady uniform flow w this is eq. (7) of chapter 2
(q = -w, r = 0), which :mod:`pe_ros.core.relay.zermelo` solves in the cancellation-free form
for whole fleets (tests check that both agree). The receding-horizon planner uses it once a
pursuer is too close for the grid; the closed loop uses :class:`InterceptEvent` to find the
capture instant inside a step (point capture).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from ..flow.flow_integrator import advance
from ..sim.closed_loop import CAPTURED, EventHit
from ..sim.decision import Decision
from ..sim.fleet import FleetSnapshot
from ..sim.scenario import PURSUER


def interception_time(d: NDArray[np.float64], q: NDArray[np.float64], u_bar: float,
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
class FrozenFlowIntercept:
    """Frozen-flow interception of the evader by one pursuer (see the module text)."""

    time: float                          # tau [s], inf if the pursuer cannot catch up
    distance: float                      # |d| [m]
    heading: NDArray[np.float64]         # unit vector towards d + q tau (d if tau = inf)


def frozen_flow_intercept(snap: FleetSnapshot, flow: FlowField, pursuer: int,
                          evader: int) -> FrozenFlowIntercept:
    """Interception of vehicle ``evader`` by vehicle ``pursuer`` (indices into ``snap``)."""
    d = snap.positions[evader] - snap.positions[pursuer]
    q = snap.velocities[evader] - flow.velocity(snap.positions[pursuer], snap.time)
    tau = interception_time(d, q, float(snap.max_speeds[pursuer]), snap.capture_radius)
    aim = d + q * tau if math.isfinite(tau) else d
    n = float(np.linalg.norm(aim))
    return FrozenFlowIntercept(tau, float(np.linalg.norm(d)),
                               aim / n if n > 1e-12 else np.zeros_like(d))


@dataclass(frozen=True)
class InterceptEvent:
    """Closed-loop event: a pursuer reaches ``evader_id`` within the coming step.

    The first pursuer whose frozen-flow interception time is within the step captures at
    ``t + tau``; the evader's own motion over tau is integrated as the fleet does, and the
    capturer is placed there (it heads at the intercept point: the planner's end-game law).
    """

    evader_id: str
    flow: FlowField
    terminal: bool = True
    when: str = "step"

    def __call__(self, snap: FleetSnapshot, decision: Decision | None,
                 h: float) -> EventHit | None:
        j = snap.ids.index(self.evader_id)
        go = {snap.ids[i]: frozen_flow_intercept(snap, self.flow, i, j)
              for i in snap.index(PURSUER)}
        first = min(go, key=lambda k: go[k].time)
        tau = go[first].time
        if not tau <= h:
            return None
        xf = advance(snap.positions[j][None], snap.controls[j][None], snap.time, tau,
                     self.flow)[0] if tau > 0 else snap.positions[j].copy()
        return EventHit(tau, CAPTURED, f"captured by {first} at t={snap.time + tau:.3f} s at "
                        f"{np.round(xf, 3).tolist()}", {first: xf, self.evader_id: xf}, first)
