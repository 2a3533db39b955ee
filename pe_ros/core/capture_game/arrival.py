"""First-arrival times of the fronts (``arrival[node]``: when ``phi`` first became <= 0).

Recorded during a solve for the viewer and for the tests that compare the level set with an
arrival-time method where one applies.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence
from typing import Any, TypeVar

import numba as nb
import numpy as np
from numpy.typing import NDArray

K = TypeVar("K", bound=Hashable)


@nb.njit(cache=True, nogil=True)
def _update_arrival(arrival, prev, cur, t, dt):  # pragma: no cover - compiled
    """First time ``cur <= 0``, linear in time between ``prev`` and ``cur`` (2D arrays,
    possibly views of a box of the grid)."""
    for i in range(arrival.shape[0]):
        for j in range(arrival.shape[1]):
            if arrival[i, j] == np.inf and cur[i, j] <= 0.0:
                a = prev[i, j] / max(prev[i, j] - cur[i, j], 1e-300)
                arrival[i, j] = t + dt * min(max(a, 0.0), 1.0)


@nb.njit(cache=True, nogil=True)
def _update_arrival_nodes(arrival, prev, cur, idx, t, dt):  # pragma: no cover - compiled
    """:func:`_update_arrival` at the flat indices ``idx`` of flat arrays."""
    for m in range(idx.shape[0]):
        q = idx[m]
        if arrival[q] == np.inf and cur[q] <= 0.0:
            a = prev[q] / max(prev[q] - cur[q], 1e-300)
            arrival[q] = t + dt * min(max(a, 0.0), 1.0)


def arrival_step(arrival: NDArray[np.float64], prev: NDArray[np.float64],
                  cur: NDArray[np.float64], t: float, dt: float,
                  box: tuple[slice, ...] | None,
                  nodes: NDArray[np.int64] | None = None) -> None:
    """Record first-arrival times ``arrival`` (inf: not reached yet) of the step from
    ``(t, prev)`` to ``(t + dt, cur)``. Only nodes with ``cur <= 0`` and no arrival yet
    change, i.e. nodes that were outside before; those lie in ``box``
    (:meth:`.FrontPropagator.sign_change_box`) - elsewhere ``phi <= 0`` already held - or,
    if given, among the flat indices ``nodes`` (:meth:`.FrontPropagator.sign_change_nodes`:
    the band's nodes, a fraction of its box). The same times either way."""
    if nodes is not None and arrival.flags.c_contiguous:
        _update_arrival_nodes(arrival.reshape(-1), np.ascontiguousarray(prev).reshape(-1),
                              np.ascontiguousarray(cur).reshape(-1), nodes, t, dt)
        return
    if box is not None:
        arrival, prev, cur = arrival[box], prev[box], cur[box]
    if arrival.size == 0:
        return
    n0 = arrival.shape[0]
    _update_arrival(arrival.reshape(n0, -1), prev.reshape(n0, -1), cur.reshape(n0, -1),
                    t, dt)


def arrival_steps(prop: Any, arrival: Mapping[K, NDArray[Any]],
                  prev: Mapping[K, NDArray[Any]], phis: Mapping[K, NDArray[Any]],
                  order: Sequence[K], t: float, dt: float) -> None:
    """:func:`arrival_step` of the fronts ``order`` (front ``f`` of the last step of
    ``prop``, a :class:`.FrontPropagator`, is ``order[f]``), in the propagator's threads:
    each front has its own arrays and the kernel releases the GIL, so the result is the
    loop's in order."""
    def arrive(f: int) -> None:
        k = order[f]
        arrival_step(arrival[k], prev[k], phis[k], t, dt, prop.sign_change_box(f),
                     prop.sign_change_nodes(f))
    prop.for_each_front(arrive, len(order))
