"""Exact pruning of the pursuer-target pairs of eq. (7) for the relay assignment (section 2.3).

The relay needs, for every target j, only the smallest time-to-intercept over the pursuers,
min_i T_ij (eq. 7), and its argmin (the lowest pursuer index on ties, as ``np.argmin``); a
pursuer that is the best for several targets then compares those targets' times, which are
the same minima. With n pursuers and m targets the full matrix solves n m pairs (250 000 at
1000 x 250); this module solves a few per target and returns the same minima bit for bit.

Why a pair can be skipped (uniform flow w = w(t), every u_i > w_bar, eq. 5). With
W(T) = int_t^{t+T} w, g_ij(T) = u_i T - |X_T^j - X_P^i - W(T)| is strictly increasing
(g' >= u_i - w_bar > 0), so for any B >= 0

    T_ij <= B   <=>   g_ij(B) >= 0   <=>   |c_j(B) - X_P^i| <= u_i B,   c_j(B) = X_T^j - W(B):

the pursuers that reach target j by time B are those in the disk of radius u_i B about
c_j(B) (in equal speeds, the image of the ordinary Voronoi diagram under the flow's
displacement, Prop. 2.1). With B_j the solved time of *one* pair (an upper bound of the
minimum), every minimiser lies in that disk; pursuers outside it have T_ij > B_j and cannot
be the argmin, not even in a tie. The disk test is applied to the solver's own W (the
table's interpolant) with a slack far above the solver's tolerance (xtol) and rounding, so
it keeps a superset: every pair it keeps is solved exactly as the full matrix would solve it
(:mod:`.zermelo`: a pair's result depends on that pair alone), and the minimum over the
superset is the minimum over all pairs.

Stages, on a k-d tree of the pursuers: (A) the nearest pursuer of each target gives B_j;
(B) the pursuer nearest to c_j(B_j) - the disk's centre, whose own g(B_j) is the largest in
equal speeds - usually lowers B_j to (nearly) the minimum; (C) the disk of radius
max_i u_i B_j + slack about c_j(B_j), filtered pair by pair with u_i, is solved and
minimised. Only when a solved pair hit the iteration limit (where the full matrix's
results are not the converged roots this argument needs), or a pursuer is within
MONOTONE_MARGIN of the wind bound, does it solve every pair.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ..flow.flow_field import FlowField
from .zermelo import (
    FlowIntegralTable,
    constant_wind_time,
    flow_integral_table,
    pair_positions,
    pairs_on_table,
    steady_pairs,
    table_horizon,
    time_to_intercept_batch,
)

#: relative slack of the disk test (module docstring): 10^3 above the default xtol 1e-12 and
#: far above rounding; it costs no pruning (it widens the disk by nanometres)
SLACK = 1e-9
#: pruning needs g_ij increasing on the solver's interpolated wind too, whose |w| may exceed
#: w_bar by ~h^3 max|w'''|; closer to w_bar than this, every pair is solved
MONOTONE_MARGIN = 1e-6
#: the first table reaches this many times the largest constant-wind root (w = w(t)) of the
#: first pairs solved; a solve whose iterates read beyond it is repeated on a full table
TABLE_PADDING = 1.25


@dataclass(frozen=True)
class BestIntercepts:
    """Result of :func:`best_intercepts`: for every target j its fastest pursuer (eq. 7)."""

    pursuer: NDArray[np.intp]         # (m,) i_j = argmin_i T_ij, the lowest i on ties
    time: NDArray[np.float64]         # (m,) T_{i_j j} [s]
    control: NDArray[np.float64]      # (m, d) Zermelo control of that pair (eq. 20)
    pairs_solved: int                 # eq. (7) solves, stages A-C together
    pairs_total: int                  # n m
    bound_was_best: int               # targets whose stage-B pair was the minimiser
    table_horizon: float              # [s] of the last flow-integral table (0 if steady)
    tables: int                       # tables made (1 + rebuilds; 0 in a steady flow)
    pruned: bool                      # False when every pair was solved (fallback)


class _Pairs:
    """Solves chosen pairs (i, j) of one fleet state with the arithmetic of
    :func:`~.zermelo.solve_intercept_pairs`, on one table extended only when needed."""

    def __init__(self, P: NDArray[np.float64], u: NDArray[np.float64],
                 E: NDArray[np.float64], flow: FlowField, t: float, w_bar: float,
                 xtol: float, max_iterations: int, table_step: float) -> None:
        self.P, self.u, self.E, self.flow, self.t, self.w_bar = P, u, E, flow, t, w_bar
        self.xtol, self.max_iterations, self.table_step = xtol, max_iterations, table_step
        self.w_t = flow.velocity(np.zeros((1, flow.dimension)), t)[0]
        self.w0 = self.w_t if flow.is_steady else None
        self.table: FlowIntegralTable | None = None
        self.solved = 0
        self.iterations = 0
        self.rebuilt = 0                  # tables made again, longer
        self.repeated = 0                 # solves repeated on a longer table

    def _covers(self, horizon: float) -> bool:
        need = max(1, int(np.ceil(horizon / self.table_step)))
        return self.table is not None and len(self.table.W) - 1 >= need

    def _extend(self, horizon: float) -> FlowIntegralTable:
        """The table, rebuilt to reach ``horizon`` if it does not (growing at least by
        TABLE_PADDING, so that a few later pairs slightly beyond it cost one rebuild)."""
        if not self._covers(horizon):
            if self.table is not None:
                horizon = max(horizon, TABLE_PADDING * self.table.horizon)
                self.rebuilt += 1
            self.table = flow_integral_table(self.flow, self.t, horizon, step=self.table_step)
        assert self.table is not None
        return self.table

    def solve(self, rows: NDArray[np.intp], cols: NDArray[np.intp],
              expect: NDArray[np.float64] | None = None,
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """T (k,) and U (k, d) of the pairs (rows[k], cols[k]); ``expect`` (k,) estimates
        the roots that matter (default: the constant-wind roots), sizing the table only."""
        Y = self.E[cols] - self.P[rows]
        u = self.u[rows]
        self.solved += len(rows)
        if len(rows) == 0:
            return np.zeros(0), np.zeros((0, self.P.shape[1]))
        if self.w0 is not None:
            T, U, _ = steady_pairs(Y, u, self.w0)
            return T, U
        # The full matrix's table reaches every bracket end |Y| / (u - w_bar), 2.4x the
        # roots at u = 1.2, w_bar = 0.5, and its cost grows with its horizon. A table
        # reaching past every T the kernel read gives the same bits (zermelo.pairs_on_table),
        # so start from a padded guess of the roots and lengthen only when the kernel read
        # beyond it.
        full = table_horizon(Y, u, self.w_bar, self.table_step)
        if not self._covers(full):
            if expect is None:
                expect = constant_wind_time(Y, u, self.w_t)
            guess = TABLE_PADDING * float(np.max(expect))
            self._extend(min(full, guess + self.table_step))
        table = self._extend(0.0)
        T, U, it, _, reach = pairs_on_table(Y, u, table, self.w_bar, xtol=self.xtol,
                                            max_iterations=self.max_iterations)
        if reach >= table.horizon - 2 * self.table_step and not self._covers(full):
            self.repeated += 1
            table = self._extend(full)
            T, U, it, _, reach = pairs_on_table(Y, u, table, self.w_bar, xtol=self.xtol,
                                                max_iterations=self.max_iterations)
        self.iterations = max(self.iterations, it)
        return T, U

    def displacement(self, T: NDArray[np.float64]) -> NDArray[np.float64]:
        """W(T) (k, d) as the solver sees it (T within the current table)."""
        if self.w0 is not None:
            return T[:, None] * self.w0
        assert self.table is not None
        return self.table.displacement(T)


def best_intercepts(
    pursuers: ArrayLike, max_speeds: ArrayLike, targets: ArrayLike, flow: FlowField,
    t: float, *, speed_bound: float | None = None, xtol: float = 1e-12,
    max_iterations: int = 60, table_step: float = 0.01,
) -> BestIntercepts:
    """min_i T_ij, its argmin and control for every target j, solving few pairs (module doc).

    pursuers (n, d), max_speeds scalar or (n,), targets (m, d); the flow uniform and every
    max speed above its bound (eq. 5), as :func:`~.zermelo.time_to_intercept_batch` requires
    (same keywords). Equal, bit for bit, to ``argmin`` / ``min`` over axis 0 of that
    function's ``time`` (and the matching ``control``) for finite inputs.
    """
    P, E = pair_positions(flow, pursuers, targets, "best_intercepts")
    n, m, d = len(P), len(E), flow.dimension
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(E))):
        raise ValueError("pursuer and target positions must be finite")
    u = np.ascontiguousarray(np.broadcast_to(np.asarray(max_speeds, dtype=float), (n,)))
    w_bar = float(flow.speed_bound() if speed_bound is None else speed_bound)
    if n and not np.all(u > w_bar):
        raise ValueError(
            f"pursuer max speed {float(u.min()):.6g} must exceed the flow bound "
            f"w_bar = {w_bar:.6g} (eq. 5); otherwise eq. (7) may have no root")
    if n == 0 or m == 0:
        return BestIntercepts(np.zeros(m, dtype=np.intp), np.full(m, np.inf),
                              np.zeros((m, d)), 0, 0, 0, 0.0, 0, True)
    if float(u.min()) - w_bar < MONOTONE_MARGIN:
        return _unpruned(P, u, E, flow, t, w_bar, xtol, max_iterations, table_step)
    pairs = _Pairs(P, u, E, flow, t, w_bar, xtol, max_iterations, table_step)
    tree = cKDTree(P)
    cols = np.arange(m)
    # (A) nearest pursuer in distance, (B) nearest to the disk's centre c_j(B_j)
    _, a = tree.query(E)
    bound, _ = pairs.solve(a, cols)
    _, b = tree.query(E - pairs.displacement(bound))
    other = np.flatnonzero(b != a)
    Tb, _ = pairs.solve(b[other], other, bound[other])
    lower = Tb < bound[other]
    bound[other[lower]] = Tb[lower]
    first = a.copy()
    first[other[lower]] = b[other[lower]]
    # (C) every pursuer whose disk test passes at B_j, filtered with its own speed
    centre = E - pairs.displacement(bound)
    u_max = float(u.max())
    scale = 1.0 + np.abs(centre).sum(axis=1) + float(np.abs(P).max()) + u_max * bound
    slack = (SLACK + 2.0 * xtol) * scale
    lists = tree.query_ball_point(centre, u_max * bound + slack)
    counts = np.fromiter((len(k) for k in lists), dtype=np.intp, count=m)
    rows = (np.concatenate([np.asarray(k, dtype=np.intp) for k in lists]) if counts.sum()
            else np.zeros(0, dtype=np.intp))
    pc = np.repeat(cols, counts)
    keep = (np.linalg.norm(centre[pc] - P[rows], axis=1)
            <= u[rows] * bound[pc] + slack[pc])
    # the bound's own pair is kept whatever the test says (its T is the bound)
    key = np.unique(np.concatenate([pc[keep] * n + rows[keep], cols * n + first]))
    rows, pc = key % n, key // n
    T, U = pairs.solve(rows, pc, bound[pc])
    if pairs.iterations >= max_iterations:
        return _unpruned(P, u, E, flow, t, w_bar, xtol, max_iterations, table_step)
    # per target: the smallest T, the lowest pursuer index among equal T
    order = np.lexsort((rows, T, pc))
    start = np.searchsorted(pc[order], cols)
    pick = order[start]
    best = rows[pick]
    return BestIntercepts(best.astype(np.intp), T[pick], U[pick], pairs.solved, n * m,
                          int(np.count_nonzero(best == first)),
                          pairs.table.horizon if pairs.table is not None else 0.0,
                          0 if pairs.table is None else 1 + pairs.rebuilt, True)


def _unpruned(P: NDArray[np.float64], u: NDArray[np.float64], E: NDArray[np.float64],
              flow: FlowField, t: float, w_bar: float, xtol: float, max_iterations: int,
              table_step: float) -> BestIntercepts:
    """Every pair, as :func:`~.zermelo.time_to_intercept_batch` (the fallback)."""
    batch = time_to_intercept_batch(P, E, u, flow, t, speed_bound=w_bar, xtol=xtol,
                                    max_iterations=max_iterations, table_step=table_step)
    cols = np.arange(len(E))
    best = np.argmin(batch.time, axis=0)
    n = len(P)
    return BestIntercepts(best.astype(np.intp), batch.time[best, cols],
                          batch.control[best, cols], n * len(E), n * len(E), 0, 0.0, 1,
                          False)
