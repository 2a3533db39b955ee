"""Static obstacles in the level-set solver (the shapes are :mod:`pe_ros.core.domain`).

Section 4.5 (channel example): "we stop the evolution of the parts of the reachability front
that would otherwise go through the obstacle". On obstacle nodes the solver sets the speed
and the flow to zero and, after every step, projects ``phi <- max(phi, -d_O)`` so that no
node inside an obstacle is ever reachable and fronts cannot tunnel through it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def apply_obstacles(phi: NDArray[np.float64],
                    distance: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """Remove obstacle interiors from the set ``{phi <= 0}``: ``max(phi, -d_O)``."""
    return phi if distance is None else np.maximum(phi, -distance)
