"""Robust optimal line-of-sight navigation (ROLS), eqs. (13)-(14) of chapter 2.

The pursuer moves along the current line of sight Y = X_T - X_P with the largest speed
that the flow allows: the cross-track component of w is cancelled and the rest of the
control budget is spent along e_1 = Y / |Y|,

    u_ROLS = sqrt(u_bar^2 - <w, e_2>^2) e_1 - <w, e_2> e_2,     e_2 = S e_1,  (13)-(14)

S the rotation by +90 degrees. Its closing speed along e_1 is at least sqrt(u_bar^2 - w_bar^2)
(eq. 16), which is what Prop. 2.2 needs; the capture condition itself is checked in
:mod:`pe_ros.core.relay.capture_guarantee`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

S = np.array([[0.0, -1.0], [1.0, 0.0]])


def rols_control(line_of_sight: ArrayLike, w: ArrayLike, max_speed: ArrayLike
                 ) -> NDArray[np.float64]:
    """u_ROLS of eq. (13) for Y = ``line_of_sight`` (..., 2), flow w (..., 2), u_bar (...).

    Requires |<w, e_2>| <= u_bar (always true when u_bar > w_bar, eq. 5); raises
    ``ValueError`` otherwise. Y = 0 (already at the target) gives u = 0.
    """
    Y = np.asarray(line_of_sight, dtype=float)
    if Y.shape[-1] != 2:
        raise ValueError("ROLS (eqs. 13-14) is planar: line_of_sight must have shape (..., 2)")
    w_ = np.broadcast_to(np.asarray(w, dtype=float), Y.shape)
    u_bar = np.asarray(max_speed, dtype=float)[..., None]
    r = np.linalg.norm(Y, axis=-1, keepdims=True)
    e1 = np.divide(Y, r, out=np.zeros_like(Y), where=r > 0)
    e2 = e1 @ S.T
    cross = np.sum(w_ * e2, axis=-1, keepdims=True)
    along2 = u_bar**2 - cross**2
    if np.any(along2 < 0):
        raise ValueError("ROLS: the cross-track flow exceeds the pursuer's max speed (eq. 5)")
    u = np.sqrt(along2) * e1 - cross * e2
    return np.where(r > 0, u, 0.0)


def closing_speed(line_of_sight: ArrayLike, w: ArrayLike, target_velocity: ArrayLike,
                  max_speed: ArrayLike) -> NDArray[np.float64]:
    """-d|Y|/dt under ROLS (eq. 17 projected on e_1); positive means the gap shrinks."""
    Y = np.asarray(line_of_sight, dtype=float)
    u = rols_control(Y, w, max_speed)
    r = np.linalg.norm(Y, axis=-1, keepdims=True)
    e1 = np.divide(Y, r, out=np.zeros_like(Y), where=r > 0)
    Ydot = -u - np.asarray(w, dtype=float) + np.asarray(target_velocity, dtype=float)
    return -np.sum(Ydot * e1, axis=-1)
