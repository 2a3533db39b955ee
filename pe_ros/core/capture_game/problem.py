"""The chapter 4 capture game: problem data and result (sections 4.3-4.4).

The multi-pursuer / one-evader game in a general flow by forward reachable sets: players,
domain (with obstacles), capture radius, start time and horizon
(:class:`CaptureGameProblem`), and what a solve finds (:class:`CaptureGameResult`: capture
time ``T`` of Theorem 4.1, capture point ``X_f`` of eq. 87, roles of section 4.4.2, optimal
paths of eqs. 99-103). The solve itself is :func:`~.solve.solve_capture_game`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..domain import Box, Domain, Obstacle, obstacle_distance
from ..flow.flow_field import FlowField
from ..level_set.grid import Grid
from ..sim.decision import Role
from .optimal_paths import AgentPath, FieldHistory

Progress = Callable[[float, str], None]
Cancel = Callable[[], bool]

CAPTURED, ESCAPED, CANCELLED = "captured", "escaped", "cancelled"


class CaptureOnDomainBoundaryWarning(UserWarning):
    """X_f lies on the domain's edge: the walls (state constraints) shape the answer."""


class FlowFasterThanVehicleWarning(UserWarning):
    """The flow outruns a vehicle somewhere: its reachable set drifts (eq. 94 still holds)."""


@dataclass(frozen=True)
class Player:
    """One agent of the game: its start ``X(t0)`` and speed bound (eqs. 80-81).

    ``position``: ``d`` entries [m]; ``max_speed`` [m/s] is ``u_bar_i`` for a pursuer and
    ``v_bar`` for the evader (the flow comes on top, ``dX/dt = u + w(X, t)``).
    """

    id: str
    position: tuple[float, ...]   # [m]
    max_speed: float              # [m/s]


def _player(p: Player | tuple) -> Player:
    if isinstance(p, Player):
        return p
    pid, pos, speed = p
    return Player(str(pid), tuple(float(v) for v in pos), float(speed))


@dataclass(frozen=True)
class CaptureGameProblem:
    """Problem data. ``pursuers``: ``[(id, position, max_speed), ...]``; ``evader`` likewise.

    ``domain``: the box and its static obstacles (:class:`~pe_ros.core.domain.Domain`; a
    plain :class:`~pe_ros.core.domain.Box` is taken with the flow's own obstacles).
    ``capture_radius`` [m] (0: point capture as in the dissertation), ``t0`` start time [s],
    ``horizon`` [s]: the solve reports escape if the usable set is still non-empty at
    ``t0 + horizon``.
    """

    flow: FlowField
    domain: Domain
    pursuers: tuple[Player, ...]
    evader: Player
    capture_radius: float = 0.0
    t0: float = 0.0
    horizon: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "pursuers", tuple(_player(p) for p in self.pursuers))
        object.__setattr__(self, "evader", _player(self.evader))
        if not isinstance(self.domain, Domain):
            object.__setattr__(self, "domain", _as_domain(self.domain, self.flow))
        if not self.pursuers:
            raise ValueError("capture game: needs at least one pursuer")
        ids = [p.id for p in self.pursuers] + [self.evader.id]
        if len(set(ids)) != len(ids):
            raise ValueError(f"capture game: ids must be unique, got {ids}")
        d = self.domain.dimension
        if self.flow.dimension != d:
            raise ValueError("capture game: flow and domain dimensions differ")
        for p in (*self.pursuers, self.evader):
            if len(p.position) != d:
                raise ValueError(f"capture game: {p.id} position must have {d} entries")
            if not p.max_speed > 0:
                raise ValueError(f"capture game: {p.id} max_speed must be > 0")
            if not bool(self.domain.contains(np.array(p.position))):
                raise ValueError(f"capture game: {p.id} starts outside the domain at "
                                 f"{p.position}")
            dist = obstacle_distance(self.obstacles, np.array(p.position))
            if dist is not None and float(dist) <= 0.0:
                raise ValueError(f"capture game: {p.id} starts inside an obstacle at "
                                 f"{p.position}")
        if self.capture_radius < 0 or not self.horizon > 0:
            raise ValueError("capture game: capture_radius must be >= 0 and horizon > 0")

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        return self.domain.obstacles

    def with_pursuers(self, ids: list[str] | tuple[str, ...]) -> CaptureGameProblem:
        keep = tuple(p for p in self.pursuers if p.id in ids)
        return replace(self, pursuers=keep)

    @property
    def prop_4_1(self) -> bool:
        """v_bar <= min_i u_bar_i: Proposition 4.1 applies (eq. 88)."""
        return self.evader.max_speed <= min(p.max_speed for p in self.pursuers)


@dataclass
class CaptureGameResult:
    """Outcome of :func:`~.solve.solve_capture_game`.

    ``status``: ``"captured"`` | ``"escaped"`` (usable set non-empty at the horizon;
    ``capture_time`` is then ``None``) | ``"cancelled"``. ``roles``: pursuer id ->
    :class:`~pe_ros.core.sim.decision.Role` (active, guard or redundant). ``paths``: id ->
    :class:`AgentPath` for active pursuers, guards and (if unique) the evader.
    ``subgames``: capture times of the reduced pursuer sets tried by the redundancy test
    (``None`` = escape). ``timings`` [s]: ``fronts_secs`` (the main solve, of which
    ``steps_secs`` front steps, ``capture_test_secs`` the usable-set test after every step,
    ``arrival_secs`` arrival-time bookkeeping), ``reinit_secs``, ``classification_secs``,
    ``paths_secs``, ``pocket_check_secs`` (eq. 97 games), ``total_secs``.

    Eq. (97) games only (Prop. 4.1 fails; ``None`` / ``False`` otherwise):
    ``subcell_margin`` [m] is the usable margin of the fields at ``T`` minimised below the
    grid scale (:func:`~.usable_set.usable_margin_subcell`; negative: a pocket about that
    inradius that the lattice capture test counted as captured). ``undecided_at_grid``:
    that pocket is still open ``h / v_bar`` after ``T`` (the fronts continued by eq. 97),
    so the capture rests on a sliver thinner than a cell that this grid cannot decide;
    ``T`` is then not a capture time to trust, refine the grid or use the forbidden-region
    method (:mod:`.forbidden_region`, docs/slower_pursuers.md).
    """

    success: bool
    status: str
    message: str
    capture_time: float | None
    capture_point: NDArray[np.float64] | None
    roles: dict[str, Role] = field(default_factory=dict)
    paths: dict[str, AgentPath] = field(default_factory=dict)
    evader_path_unique: bool | None = None
    subgames: dict[tuple[str, ...], float | None] = field(default_factory=dict)
    t_init: float = 0.0
    t_end: float = 0.0
    steps: int = 0
    timings: dict[str, float] = field(default_factory=dict)
    grid: Grid | None = None
    fields: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    arrival_times: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    history: FieldHistory | None = None
    front_values_at_capture: dict[str, float] = field(default_factory=dict)
    subcell_margin: float | None = None
    undecided_at_grid: bool = False

    @property
    def captured(self) -> bool:
        return self.status == CAPTURED


def _as_domain(box: Box, flow: FlowField) -> Domain:
    """``box`` itself if a domain, else the box with the flow's own obstacles."""
    return box if isinstance(box, Domain) else Domain.of(box, flow.obstacles)


def problem_from_arrays(flow: FlowField, domain: Box, pursuers: ArrayLike,
                        pursuer_speeds: ArrayLike, evader: ArrayLike, evader_speed: float,
                        **kw: object) -> CaptureGameProblem:
    """Convenience: pursuers named ``P1..Pn``, evader ``E``."""
    P = np.atleast_2d(np.asarray(pursuers, float))
    s = np.broadcast_to(np.asarray(pursuer_speeds, float), (len(P),))
    return CaptureGameProblem(flow, _as_domain(domain, flow),
                              tuple(Player(f"P{k + 1}", tuple(P[k]), float(s[k]))
                                    for k in range(len(P))),
                              Player("E", tuple(np.asarray(evader, float)), float(evader_speed)),
                              **kw)  # type: ignore[arg-type]
