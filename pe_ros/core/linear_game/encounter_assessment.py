"""Live use of chapter 3: judge a pursuer/evader pair by the linear-flow game.

The flow around the pair is replaced by its affine approximation at their midpoint,
w(x) ~ w(x_mid, t) + J (x - x_mid) with J = dw/dX (eqs. 37-43: A = J, gamma absorbs the
rest); the relative game then only depends on J, the speeds and the capture radius, and
:func:`pe_ros.core.linear_game.linear_flow_value.assess_encounter` answers capture zone vs
escape zone and the time to capture.
"""

from __future__ import annotations

from ..flow.flow_field import FlowField
from ..sim.fleet import FleetSnapshot
from .linear_flow_value import EncounterAssessment, assess_encounter


def assess_pair(snapshot: FleetSnapshot, flow: FlowField, pursuer_id: str, evader_id: str,
                *, horizon: float = 30.0) -> EncounterAssessment:
    """Raises ``KeyError`` for unknown ids and ``ValueError`` for a pair the game of
    chapter 3 does not cover (3D, evader not slower than the pursuer)."""
    for vid in (pursuer_id, evader_id):
        if vid not in snapshot.ids:
            raise KeyError(vid)
    i, j = snapshot.ids.index(pursuer_id), snapshot.ids.index(evader_id)
    if snapshot.positions.shape[1] != 2:
        raise ValueError("the linear-flow game of chapter 3 is planar (2D scenarios only)")
    xp, xe = snapshot.positions[i], snapshot.positions[j]
    mid = 0.5 * (xp + xe)
    w_mid = flow.velocity(mid, snapshot.time)
    J = flow.jacobian(mid, snapshot.time)
    return assess_encounter(xp, xe, w_mid, J, pursuer_speed=float(snapshot.max_speeds[i]),
                            evader_speed=float(snapshot.max_speeds[j]),
                            capture_radius=snapshot.capture_radius, horizon=horizon)

