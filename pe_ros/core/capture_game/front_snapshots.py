"""Fronts over time of a solved capture game: nested zero level sets, as in Figs. 21-31.

Chapter 4, sections 4.4-4.5 of the dissertation. For ``count`` times evenly spread over a
solve of :func:`pe_ros.core.capture_game.solve.solve_capture_game` (from ``t_init``, where
the fronts start, to the capture time ``T``, or to the end of the solve on escape) this gives

* every player's front ``{phi = 0}`` (eq. 93: the boundary of its reachable set at
  ``t``, the modified evader set of eqs. 96-97 when Proposition 4.1 does not apply), and
* the boundary of the evader's usable reachable set (Definition 4.3, eq. 86), the zero
  level of ``psi = max(phi_E, r - min_i phi_P^i)`` (the form after eq. 97 that
  :func:`~pe_ros.core.capture_game.usable_set.usable_margin` tests), ``r`` the capture
  radius.

Fields between the stored snapshots of :class:`~.optimal_paths.FieldHistory` are
interpolated linearly in time, the same rule the path backtracking (eqs. 99-102) uses. The
HJ fields are flat inside the sets, not signed distances, so only their signs (and zero
levels) are used. The last snapshot is the solve's end, taken from
``result.fields``; at a capture its usable set is empty by Theorem 4.1 (``T`` is the
first time it is).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..level_set.contour import zero_contour

if TYPE_CHECKING:   # FrontSnapshot alone (message conversion) needs no solver imports
    from .optimal_paths import FieldHistory
    from .problem import CaptureGameResult

_NO_SEGMENTS = np.zeros((0, 2, 2))


@dataclass(frozen=True)
class FrontSnapshot:
    """Fronts at absolute time ``time`` [s].

    ``fronts``: player id -> zero-level segments (k, 2, 2) of its reachable set (eq. 93);
    ``usable``: segments (k, 2, 2) of the boundary of the evader's usable reachable set
    (Definition 4.3), empty when that set is empty.
    """

    time: float
    fronts: dict[str, NDArray[np.float64]]
    usable: NDArray[np.float64] = field(default_factory=lambda: _NO_SEGMENTS.copy())


def usable_field(phi_e: NDArray[np.float64], phi_ps: list[NDArray[np.float64]],
                 capture_radius: float = 0.0) -> NDArray[np.float64]:
    """``psi = max(phi_E, r - min_i phi_P^i)`` on the nodes (eq. after 97).

    ``psi < 0`` exactly on the usable set ``{phi_E < 0, min_i phi_P^i > r}``.
    """
    cover = np.minimum.reduce([np.asarray(p, float) for p in phi_ps])
    return np.maximum(np.asarray(phi_e, float), capture_radius - cover)


def _field_at(history: FieldHistory, agent: str, t: float) -> NDArray[np.float64]:
    """``fields[agent]`` at ``t``, linear in time between the bracketing snapshots."""
    ts, f = history.times, history.fields[agent]
    if len(ts) == 1:
        return f[0].astype(float)
    k = int(np.clip(np.searchsorted(ts, t) - 1, 0, len(ts) - 2))
    a = float(np.clip((t - ts[k]) / (ts[k + 1] - ts[k]), 0.0, 1.0))
    return (1.0 - a) * f[k].astype(float) + a * f[k + 1].astype(float)


def _evader_id(result: CaptureGameResult, evader_id: str | None) -> str:
    if evader_id is not None:
        if evader_id not in result.fields:
            raise ValueError(f"front snapshots: no field for evader {evader_id!r}")
        return evader_id
    rest = [k for k in result.fields if k not in result.roles]
    if len(rest) != 1:
        raise ValueError("front snapshots: cannot tell the evader from the roles (escape or "
                         "cancelled solve); pass evader_id")
    return rest[0]


def front_snapshots(result: CaptureGameResult, count: int = 5, capture_radius: float = 0.0,
                    *, evader_id: str | None = None) -> tuple[FrontSnapshot, ...]:
    """Fronts and usable-set boundary at ``count`` times evenly spread over the solve.

    Times run from ``result.t_init`` to ``result.capture_time`` (or ``result.t_end`` when
    not captured), increasing; the last snapshot is built from ``result.fields`` (the
    fields at that time). Fields in between are interpolated linearly in time from
    ``result.history``; without a history (a solve with ``paths=False`` or
    ``history_interval=None``) only that last snapshot is returned. ``capture_radius``
    [m] must be the solve's ``r``. ``evader_id`` defaults to the one field id without a
    role, which needs a captured solve. 2D only: a 3D (or grid-less) result gives ``()``.
    """
    if count < 1:
        raise ValueError(f"front snapshots: count must be >= 1, got {count}")
    grid = result.grid
    if grid is None or grid.dimension != 2 or not result.fields:
        return ()
    ev = _evader_id(result, evader_id)
    pids = [k for k in result.fields if k != ev]
    x, y = grid.axes
    t_cap = result.capture_time
    captured = t_cap is not None
    t_last = float(t_cap) if t_cap is not None else float(result.t_end)

    def snapshot(t: float, phis: dict[str, NDArray[np.float64]], empty: bool) -> FrontSnapshot:
        fronts = {k: zero_contour(x, y, phis[k]) for k in (*pids, ev)}
        usable = _NO_SEGMENTS.copy() if empty else zero_contour(
            x, y, usable_field(phis[ev], [phis[k] for k in pids], capture_radius))
        return FrontSnapshot(t, fronts, usable)

    last = snapshot(t_last, result.fields, captured)
    hist = result.history
    if hist is None or not hist.times or count == 1 or t_last <= result.t_init:
        return (last,)
    out = [snapshot(float(t), {k: _field_at(hist, k, float(t)) for k in (*pids, ev)}, False)
           for t in np.linspace(result.t_init, t_last, count)[:-1]]
    return (*out, last)
