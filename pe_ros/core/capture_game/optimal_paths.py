"""Time-optimal paths by backtracking the reachable sets (section 4.4.3, eqs. 99-103).

Active pursuer ``i`` and (when unique) the evader follow

    dX/dt = u_bar grad phi / |grad phi| + w(X, t)          (eqs. 99, 101)

with control ``u* = u_bar grad phi / |grad phi|`` (eqs. 100, 102). Integrating this
backwards in time from the capture point ``X_f`` at ``T`` to the start time recovers the
path. The level-set functions at intermediate times come from snapshots stored while the
fronts advance (:class:`FieldHistory`, linear in time between snapshots).

If ``X_f`` lies in the interior of the evader's (modified) reachable set, the evader's
optimal control is not unique (eq. 103); :func:`backtrack` is then not called for the
evader and the result says so.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass, field

import numba as nb
import numpy as np
from numpy.typing import NDArray

from ..flow.flow_field import FlowField
from ..level_set.grid import Grid

# one stored snapshot: the box, its float32 values, the float32 value everywhere outside it
_Stored = tuple[tuple[slice, ...], NDArray[np.float32], np.float32]

@nb.njit(cache=True, nogil=True)
def _scan_box(v, lim):  # pragma: no cover - compiled
    """Maximum ``top`` of ``float32(v)`` (``v``: 3D, C order) and the half-open box
    ``lim = [i0, j0, k0, i1, j1, k1]`` of its nodes below ``top``, in one pass.

    ``top`` may rise during the pass; every node seen before a rise is below the new
    maximum, so the box is then reset to the box of that C-order prefix. A NaN ends the
    pass and is returned (the caller falls back to numpy); an infinite ``top`` gives the
    whole grid (as numpy: ``not isfinite(top)``), a constant field the empty box at 0.
    """
    n0, n1, n2 = v.shape
    top = np.float32(v[0, 0, 0])
    if top != top:
        return top
    i0, j0, k0, i1, j1, k1 = n0, n1, n2, -1, -1, -1
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                x = np.float32(v[i, j, k])
                if x == top:
                    continue
                if x < top:
                    i0 = min(i0, i)
                    i1 = max(i1, i)
                    j0 = min(j0, j)
                    j1 = max(j1, j)
                    k0 = min(k0, k)
                    k1 = max(k1, k)
                elif x > top:
                    top = x
                    p = (i * n1 + j) * n2 + k - 1       # the last node before this one
                    pi, pj, pk = p // (n1 * n2), (p // n2) % n1, p % n2
                    i0, i1, j0, k0 = 0, pi, 0, 0
                    if pi > 0:
                        j1, k1 = n1 - 1, n2 - 1
                    elif pj > 0:
                        j1, k1 = pj, n2 - 1
                    else:
                        j1, k1 = 0, pk
                else:
                    return x                            # NaN
    if not np.isfinite(top):
        i0, j0, k0, i1, j1, k1 = 0, 0, 0, n0 - 1, n1 - 1, n2 - 1
    elif i1 < 0:
        i0, j0, k0, i1, j1, k1 = 0, 0, 0, -1, -1, -1
    lim[0], lim[1], lim[2] = i0, j0, k0
    lim[3], lim[4], lim[5] = i1 + 1, j1 + 1, k1 + 1
    return top


@nb.njit(cache=True, nogil=True)
def _copy_box(v, lim, out):  # pragma: no cover - compiled
    """``out = float32(v[i0:i1, j0:j1, k0:k1])`` (``lim`` as :func:`_scan_box` sets it)."""
    i0, j0, k0 = lim[0], lim[1], lim[2]
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            for k in range(out.shape[2]):
                out[i, j, k] = np.float32(v[i0 + i, j0 + j, k0 + k])


class Snapshots(Sequence[NDArray[np.float32]]):
    """One player's snapshots, stored losslessly cropped: ``snaps[k]`` is the full float32
    field (grid shape) of snapshot ``k``.

    A narrow-band solve clamps phi to ``+band h`` away from its fronts (and a set grown from
    a point is small for a long time), so each snapshot keeps only the bounding box of the
    nodes below the field's maximum, plus that maximum: every node outside the box holds
    it, and ``snaps[k]`` rebuilds the field exactly (a dense field's box is the whole grid,
    stored as before). The last two fields rebuilt are kept (a path reads snapshots k and
    k + 1 at every step). Without this, the 3D hurricane game at 129^3 kept ~1 GB of
    snapshots per team (Known limits in docs/chapter5.md).
    """

    def __init__(self, shape: tuple[int, ...]) -> None:
        self._shape = shape
        self._boxes: list[_Stored] = []
        self._cache: dict[int, NDArray[np.float32]] = {}

    def append(self, values: NDArray[np.floating],
               shared: dict[int, tuple[object, _Stored]] | None = None) -> None:
        """Store one snapshot (float32) of a field of the grid's shape.

        A float32 or float64 C-contiguous field of 1 to 3 dimensions is scanned and cropped
        by :func:`_scan_box` / :func:`_copy_box` (compiled, the GIL released: one pass for
        the maximum and the box, then a copy of the box alone; the numpy version took a
        cast, a max and a whole-grid ``nonzero``, ~4x the time at 129^3); any other field,
        one with a NaN or one whose maximum is zero (``max`` of ``-0.0`` and ``0.0`` may
        be either) takes :meth:`_crop`, the reference. Both store the same box, part and
        top, bit for bit (tests/core/capture_game/test_snapshot_store.py).

        ``shared`` (see :meth:`FieldHistory.append`): a memo of the fields stored in this
        round, by array identity; a field already in it is not scanned again and its stored
        box is shared (a box is never written after it is stored; :attr:`nbytes` counts it
        in every history that holds it).
        """
        if shared is not None:
            hit = shared.get(id(values))
            if hit is not None and hit[0] is values:
                self._boxes.append(hit[1])
                return
        self._boxes.append(self._store(values))
        if shared is not None:
            shared[id(values)] = (values, self._boxes[-1])

    @classmethod
    def _store(cls, values: NDArray[np.floating]) -> _Stored:
        """What :meth:`append` stores for ``values``."""
        v = np.asarray(values)
        if (v.size and 1 <= v.ndim <= 3 and v.flags.c_contiguous
                and v.dtype in (np.float64, np.float32)):
            v3 = v.reshape((1,) * (3 - v.ndim) + v.shape)
            lim = np.empty(6, dtype=np.int64)
            top = np.float32(_scan_box(v3, lim))
            if not np.isnan(top) and top != 0.0:
                lo, hi = lim[:3], lim[3:]
                part = np.empty(tuple(int(n) for n in (hi - lo)[3 - v.ndim:]), np.float32)
                _copy_box(v3, lim, part.reshape(tuple(int(n) for n in hi - lo)))
                box = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))[3 - v.ndim:]
                return box, part, top
        return cls._crop(v)

    @staticmethod
    def _crop(values: NDArray[np.floating]) -> _Stored:
        """The box of the nodes below the float32 field's maximum, the box's values and
        that maximum, by numpy (the reference of the compiled path)."""
        v = np.asarray(values).astype(np.float32)
        top = v.max() if v.size else np.float32(0.0)
        below = np.nonzero(v < top)
        box: tuple[slice, ...]
        if not np.isfinite(top):                # NaN or inf somewhere: keep it all
            box = tuple(slice(0, n) for n in v.shape)
        elif below[0].size == 0:
            box = tuple(slice(0, 0) for _ in v.shape)
        else:
            box = tuple(slice(int(ix.min()), int(ix.max()) + 1) for ix in below)
        return box, np.ascontiguousarray(v[box]), top

    def __len__(self) -> int:
        return len(self._boxes)

    def __getitem__(self, k: int) -> NDArray[np.float32]:  # type: ignore[override]
        k = range(len(self._boxes))[k]
        hit = self._cache.get(k)
        if hit is not None:
            return hit
        box, part, top = self._boxes[k]
        out = np.full(self._shape, top, dtype=np.float32)
        out[box] = part            # writable, as the compiled samplers expect (one type)
        if len(self._cache) >= 2:
            self._cache.pop(next(iter(self._cache)))
        self._cache[k] = out
        return out

    @property
    def nbytes(self) -> int:
        """Bytes held by the stored boxes."""
        return sum(part.nbytes for _, part, _ in self._boxes)


@dataclass
class FieldHistory:
    """Snapshots ``fields[id][k]`` (float32, grid shape; stored cropped, see
    :class:`Snapshots`) at ``times[k]`` [s].

    Values and gradients between snapshots are linear in time. The gradient at a point is
    the interpolated second-order finite-difference gradient of the snapshots
    (:meth:`.Grid.sample_gradient`, evaluated at the point's cell only).
    """

    grid: Grid
    times: list[float] = field(default_factory=list)
    fields: dict[str, Snapshots] = field(default_factory=dict)

    def append(self, t: float, phis: dict[str, NDArray[np.float64]],
               shared: dict[int, tuple[object, _Stored]] | None = None) -> None:
        """Snapshots of ``phis`` at ``t`` (ignored unless ``t`` is later than the last).

        ``shared``: one dict (start it empty) passed to the appends of one round, to
        several histories of the same fields at the same time (the team sweep's, one per
        evader, each holding every undecided pursuer): a field array met again is not
        scanned again and its stored box is shared. Only for one round, with no step in
        between: the memo goes by array identity, and the propagator recycles its arrays.
        """
        if self.times and t <= self.times[-1]:
            return
        self.times.append(float(t))
        for k, v in phis.items():
            self.fields.setdefault(k, Snapshots(tuple(self.grid.shape))).append(v, shared)

    @property
    def nbytes(self) -> int:
        """Bytes held by all stored snapshots."""
        return sum(s.nbytes for s in self.fields.values())

    def _bracket(self, t: float) -> tuple[int, float]:
        ts = self.times
        k = min(max(bisect.bisect_left(ts, t) - 1, 0), len(ts) - 2)
        a = (t - ts[k]) / (ts[k + 1] - ts[k])
        return k, min(max(a, 0.0), 1.0)

    def value(self, agent: str, t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        k, a = self._bracket(t)
        f = self.fields[agent]
        return ((1 - a) * self.grid.interpolate(f[k].astype(float), x)
                + a * self.grid.interpolate(f[k + 1].astype(float), x))

    def gradient(self, agent: str, t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """grad phi at ``x`` (shape ``(d,)``) and time ``t``."""
        k, a = self._bracket(t)
        f = self.fields[agent]
        return ((1 - a) * self.grid.sample_gradient(f[k], x)
                + a * self.grid.sample_gradient(f[k + 1], x))


@dataclass(frozen=True)
class AgentPath:
    """A time-optimal path: ``times`` (n,), ``positions`` (n, d), ``controls`` (n, d)."""

    agent_id: str
    times: NDArray[np.float64]
    positions: NDArray[np.float64]
    controls: NDArray[np.float64]

    @property
    def initial_control(self) -> NDArray[np.float64]:
        """u*(t0): the control to apply now in a receding-horizon loop."""
        return self.controls[0]


def backtrack(history: FieldHistory, flow: FlowField, agent: str, u_bar: float,
              x_final: NDArray[np.float64], t_final: float, t_init: float,
              start: NDArray[np.float64], t0: float, *, max_step: float | None = None
              ) -> AgentPath:
    """Integrate eq. (99)/(101) backwards (Heun) from ``(x_final, t_final)`` to ``t_init``.

    The level set is only defined from ``t_init`` (the exact small-time disk); the segment
    ``[t0, t_init]`` is closed by a straight line to ``start``.
    """
    grid = history.grid
    h = grid.min_spacing
    w_bar = max(flow.speed_bound(None) if flow.is_uniform else 0.0, 1e-9)

    def rate(x: NDArray[np.float64], t: float) -> tuple[NDArray[np.float64],
                                                        NDArray[np.float64]]:
        g = history.gradient(agent, t, x)
        n = np.linalg.norm(g)
        u = u_bar * g / n if n > 1e-12 else np.zeros_like(g)
        return u + np.asarray(flow.velocity(x, t), float), u

    ts, xs, us = [t_final], [np.asarray(x_final, float)], []
    x, t = xs[0].copy(), float(t_final)
    while t > t_init + 1e-12:
        v, u = rate(x, t)
        # the norm of a float64 vector is a float64 (a float); the stubs say floating
        speed: float = np.linalg.norm(v) + 1e-9  # type: ignore[assignment]
        dt = min(0.5 * h / max(speed, w_bar, u_bar), t - t_init)
        if max_step is not None:
            dt = min(dt, max_step)
        xp = x - dt * v
        v2, _ = rate(xp, t - dt)
        x = x - 0.5 * dt * (v + v2)
        t -= dt
        us.append(u)
        ts.append(t)
        xs.append(x.copy())
    _, u_last = rate(x, t)
    us.append(u_last)
    if t_init > t0:
        ts.append(t0)
        xs.append(np.asarray(start, float))
        us.append(u_last)
    times = np.array(ts[::-1])
    positions = np.array(xs[::-1])
    controls = np.array(us[::-1])
    return AgentPath(agent, times, positions, controls)
