"""A brute-force reference for ``FlowField.speed_bound``: max |w| sampled densely.

Used wherever a result rests on a flow bound (eq. 5): the capture guarantees of chapter 2
(eqs. 15, 18, 32) trust ``speed_bound``, which for the shipped scenarios is a number typed
into the YAML file. A declared bound below the sampled maximum is a wrong guarantee.
"""

from __future__ import annotations

import numpy as np

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_field import FlowField


def sampled_max_speed(flow: FlowField, box: Box, t_end: float, *, n_space: int = 101,
                      n_time: int = 3001) -> float:
    """max |w(X, t)| over ``n_space``^d nodes of ``box`` (edges and corners included) and
    ``n_time`` times in ``[0, t_end]``; one node for uniform flows, one time for steady."""
    d = flow.dimension
    if flow.is_uniform:
        pts = np.asarray(box.lower, dtype=float)[None, :d]
    else:
        axes = [np.linspace(lo, hi, n_space) for lo, hi in zip(box.lower, box.upper)]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
    times = [0.0] if flow.is_steady else np.linspace(0.0, t_end, n_time)
    return max(float(np.linalg.norm(flow.velocity(pts, float(t)), axis=-1).max())
               for t in times)
