"""Capture guarantees of chapter 2: Prop. 2.2 (ROLS, eq. 15) and Prop. 2.3 / Cor. 2.3.

* Prop. 2.3 / Cor. 2.3 (Zermelo law, any target strategy, any wind with |w| <= w_bar):
  every target is captured iff max_j q_bar_j < u_bar - w_bar (eqs. 18, 32). With pursuers
  of different speeds the guarantee is checked against the slowest pursuer (any of them
  may end up the active one).
* Prop. 2.2 (ROLS law): capture if |<w - u_T, e_1>| < sqrt(u_bar^2 - w_bar^2) for all t
  (eq. 15). Since |<w - u_T, e_1>| <= w_bar + q_bar, the condition holds for every geometry
  and every target strategy when w_bar + q_bar < sqrt(u_bar^2 - w_bar^2) (the "worst case"
  check); :func:`rols_condition_along` checks eq. (15) itself along a trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..flow.flow_field import FlowField
from ..sim.scenario import Scenario


@dataclass(frozen=True)
class CaptureGuarantee:
    """Result of :func:`capture_guarantee` / :func:`check_scenario`."""

    guaranteed: bool                  # Cor. 2.3 (eq. 32) holds for the Zermelo law
    rols_guaranteed: bool             # eq. (15) holds for every geometry (worst case)
    u_bar: float                      # slowest pursuer [m/s]
    w_bar: float                      # flow bound (eq. 5) [m/s]
    q_bar: float                      # fastest target [m/s]
    margin: float                     # u_bar - w_bar - q_bar [m/s]; > 0 means guaranteed
    rols_margin: float                # sqrt(u_bar^2 - w_bar^2) - (w_bar + q_bar) [m/s]
    message: str
    unguaranteed_targets: tuple[str, ...] = ()   # targets with q_bar_j >= u_bar - w_bar


def capture_guarantee(pursuer_speeds: ArrayLike, target_speeds: ArrayLike, w_bar: float,
                      *, target_ids: tuple[str, ...] = ()) -> CaptureGuarantee:
    """Check eqs. (18)/(32) and the worst case of eq. (15) for speeds and a flow bound."""
    u = np.asarray(pursuer_speeds, dtype=float).ravel()
    q = np.asarray(target_speeds, dtype=float).ravel()
    if u.size == 0 or q.size == 0:
        raise ValueError("need at least one pursuer and one target")
    if np.any(u <= 0) or np.any(q < 0) or not w_bar >= 0:
        raise ValueError("speeds must be positive and w_bar non-negative")
    u_bar, q_bar = float(u.min()), float(q.max())
    margin = u_bar - w_bar - q_bar
    rols_margin = (float(np.sqrt(u_bar**2 - w_bar**2)) if u_bar > w_bar else -np.inf) \
        - (w_bar + q_bar)
    ids = target_ids or tuple(f"target {j}" for j in range(q.size))
    bad = tuple(ids[j] for j in range(q.size) if not q[j] < u_bar - w_bar)
    ok = margin > 0
    if u_bar <= w_bar:
        msg = (f"pursuers are not faster than the flow (u_bar = {u_bar:.3f} <= w_bar = "
               f"{w_bar:.3f}, eq. 5): some points cannot be reached")
    elif ok:
        msg = (f"capture guaranteed (Cor. 2.3): q_bar = {q_bar:.3f} < u_bar - w_bar = "
               f"{u_bar:.3f} - {w_bar:.3f}")
    else:
        msg = (f"capture NOT guaranteed by Prop. 2.3: q_bar = {q_bar:.3f} >= u_bar - w_bar = "
               f"{u_bar:.3f} - {w_bar:.3f} (targets {', '.join(bad)} can escape a wind "
               "along the line of sight)")
    return CaptureGuarantee(ok, rols_margin > 0, u_bar, float(w_bar), q_bar, margin,
                            rols_margin, msg, bad)


def check_scenario(scenario: Scenario, flow: FlowField) -> CaptureGuarantee:
    """:func:`capture_guarantee` for a scenario, with w_bar over the scenario's domain.

    Targets not affected by the flow (eq. 6, ``affected_by_flow: false``) count with their
    own max speed; a target that the flow also carries counts with q_bar + w_bar.
    """
    w_bar = float(flow.speed_bound(scenario.domain))
    q = [v.max_speed + (0.0 if not v.affected_by_flow else w_bar) for v in scenario.evaders]
    return capture_guarantee([v.max_speed for v in scenario.pursuers], q, w_bar,
                             target_ids=tuple(v.id for v in scenario.evaders))


def rols_condition_along(line_of_sight: ArrayLike, w: ArrayLike, target_velocity: ArrayLike,
                         max_speed: float, w_bar: float) -> NDArray[np.bool_]:
    """Eq. (15) at each sample: |<w - u_T, e_1>| < sqrt(u_bar^2 - w_bar^2); shapes (k, 2)."""
    Y = np.asarray(line_of_sight, dtype=float)
    r = np.linalg.norm(Y, axis=-1, keepdims=True)
    e1 = np.divide(Y, r, out=np.zeros_like(Y), where=r > 0)
    lhs = np.abs(np.sum((np.asarray(w, dtype=float) - np.asarray(target_velocity, dtype=float))
                        * e1, axis=-1))
    return lhs < np.sqrt(max(max_speed**2 - w_bar**2, 0.0))
