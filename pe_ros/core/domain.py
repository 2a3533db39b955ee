"""Where the game is played: an axis-aligned box and the solid obstacles inside it.

:class:`Box` is ``lower <= X <= upper`` (metres, 2D or 3D). :class:`Domain` is a box with
static obstacles (section 4.5's island): a scenario carries one, built once at the edge
(the flow model contributes its own solid regions, :attr:`FlowField.obstacles`), and every
consumer (fleet, planners, level-set solver, viewer) reads it from there.

Obstacles are signed distance functions, negative inside: :class:`DiskObstacle` (a disk or
ball) and :class:`BoxObstacle` (an axis-aligned box).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True)
class Box:
    """Axis-aligned domain ``lower <= X <= upper`` (metres)."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.lower) != len(self.upper) or len(self.lower) not in (2, 3):
            raise ValueError("domain: lower and upper must both have 2 or 3 entries")
        if any(not (lo < hi) for lo, hi in zip(self.lower, self.upper)):
            raise ValueError("domain: every lower bound must be below its upper bound")

    @property
    def dimension(self) -> int:
        return len(self.lower)

    def contains(self, points: ArrayLike, *, tol: float = 1e-9) -> NDArray[np.bool_]:
        """Boolean mask of shape ``points.shape[:-1]``."""
        p = np.asarray(points, dtype=float)
        lo = np.asarray(self.lower) - tol
        hi = np.asarray(self.upper) + tol
        return np.all((p >= lo) & (p <= hi), axis=-1)


@dataclass(frozen=True)
class DiskObstacle:
    """A disk (2D) or ball (3D) ``|X - center| <= radius`` [m]."""

    center: tuple[float, ...]
    radius: float

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise ValueError("disk obstacle: radius must be > 0")

    def signed_distance(self, x: ArrayLike) -> NDArray[np.float64]:
        p = np.asarray(x, dtype=float)
        return np.linalg.norm(p - np.asarray(self.center), axis=-1) - self.radius


@dataclass(frozen=True)
class BoxObstacle:
    """An axis-aligned box ``lower <= X <= upper`` [m]."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def signed_distance(self, x: ArrayLike) -> NDArray[np.float64]:
        p = np.asarray(x, dtype=float)
        lo, hi = np.asarray(self.lower), np.asarray(self.upper)
        c, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        q = np.abs(p - c) - half
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
        inside = np.minimum(np.max(q, axis=-1), 0.0)
        return outside + inside


Obstacle = DiskObstacle | BoxObstacle


def obstacle_distance(obstacles: tuple[Obstacle, ...] | None,
                      x: ArrayLike) -> NDArray[np.float64] | None:
    """Signed distance to the union of ``obstacles`` at ``x`` (``None`` if there are none)."""
    if not obstacles:
        return None
    return np.min(np.stack([o.signed_distance(x) for o in obstacles]), axis=0)


@dataclass(frozen=True)
class Domain(Box):
    """A :class:`Box` with static obstacles; usable wherever a box is expected."""

    obstacles: tuple[Obstacle, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "obstacles", tuple(self.obstacles or ()))

    @classmethod
    def of(cls, box: Box, obstacles: tuple[Obstacle, ...] = ()) -> Domain:
        """``box`` as a domain, with its own obstacles (if a domain) and ``obstacles``."""
        own = box.obstacles if isinstance(box, Domain) else ()
        return cls(tuple(box.lower), tuple(box.upper), own + tuple(obstacles))

    @property
    def box(self) -> Box:
        return Box(self.lower, self.upper)

    def obstacle_distance(self, x: ArrayLike) -> NDArray[np.float64] | None:
        """Signed distance to the obstacles at ``x`` (``None`` without obstacles)."""
        return obstacle_distance(self.obstacles, x)
