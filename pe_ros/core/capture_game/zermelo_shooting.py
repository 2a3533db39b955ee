"""Zermelo extremals by shooting in 2D or 3D: minimum times and where fronts meet.

The second method for chapter 5's level-set results in flows without closed forms (the
hurricane of eqs. 123-124). Pontryagin's principle for ``dX/dt = u_bar n + w(X, t)``,
``|n| <= 1``, gives the extremals ``n = lambda / |lambda|``,
``d lambda / dt = -(dw/dX)^T lambda``; an extremal ends on its reachable set's front with
outward normal ``lambda / |lambda|`` (before caustics). Two shooting problems, solved by
least squares on the initial headings (``scipy.optimize.least_squares``, the state-costate
ODE by ``solve_ivp`` at ``rtol`` 1e-9):

* :func:`min_time_to_reach`: ``T*(X0, Y)`` of Problem 5.1 (the first entry of Prop. 5.1,
  proof 5.3.1): the heading and time with ``X(T) = Y``, started from the straight line;
* :func:`fronts_meet`: the point ``X_f`` and time ``T`` at which the fronts of ``k``
  players pass through one point with linearly dependent outward normals - the closing of
  the evader's last uncovered pocket (Theorem 5.1 with eq. 113): ``k = d + 1`` fronts meet
  at a vertex (``d + 1`` normals in ``R^d`` are always dependent); ``k = d`` fronts close
  a pocket where their normals are dependent (``det = 0``); ``k = 2`` fronts touch with
  parallel normals (one pursuer's set swallowing the evader's). Newton-type from a guess
  (the level set's ``X_f``, ``T``): it finds *a* meeting near the guess, not a proof that
  it is the last one. Also returns the normals and normal speeds ``u_bar + w . n``, from
  which the sensitivity of ``T`` to each front's position follows
  (:func:`meeting_time_tolerance`).

Nothing here is shared with the level-set code but the flow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from ..flow.flow_field import FlowField

Start = tuple[NDArray[np.float64], float]     # (start position, speed bound)


@dataclass(frozen=True)
class Meeting:
    """Where and when fronts meet: ``point`` ``(d,)`` [m], ``time`` [s], the fronts' unit
    outward ``normals`` ``(k, d)`` and normal ``speeds`` ``(k,)`` [m/s] there, and the
    largest residual [m] of the shooting equations."""

    point: NDArray[np.float64]
    time: float
    normals: NDArray[np.float64]
    speeds: NDArray[np.float64]
    residual: float


def _heading(angles: NDArray[np.float64], d: int) -> NDArray[np.float64]:
    if d == 2:
        return np.array([np.cos(angles[0]), np.sin(angles[0])])
    th, ph = angles
    return np.array([np.cos(th) * np.cos(ph), np.sin(th) * np.cos(ph), np.sin(ph)])


def _angles(direction: NDArray[np.float64]) -> list[float]:
    v = direction / np.linalg.norm(direction)
    if v.size == 2:
        return [float(np.arctan2(v[1], v[0]))]
    return [float(np.arctan2(v[1], v[0])), float(np.arcsin(np.clip(v[2], -1.0, 1.0)))]


def shoot(flow: FlowField, start: ArrayLike, u_bar: float, heading: ArrayLike, t0: float,
          t1: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The extremal with initial costate ``heading`` from ``(t0, start)`` at ``t1``:
    ``(X(t1), lambda(t1) / |lambda(t1)|)``."""
    x0 = np.asarray(start, float)
    d = x0.size

    def ode(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        x, lam = y[:d], y[d:]
        J = np.asarray(flow.jacobian(x[None, :], t), float)[0]
        return np.concatenate([u_bar * lam / np.linalg.norm(lam)
                               + np.asarray(flow.velocity(x, t), float), -J.T @ lam])

    y0 = np.concatenate([x0, np.asarray(heading, float)])
    sol = solve_ivp(ode, (t0, t1), y0, rtol=1e-9, atol=1e-9)
    y = sol.y[:, -1]
    return y[:d], y[d:] / np.linalg.norm(y[d:])


def min_time_to_reach(flow: FlowField, start: ArrayLike, u_bar: float, target: ArrayLike, *,
                      t0: float = 0.0) -> tuple[float, NDArray[np.float64]]:
    """``T*(start, target)`` [s] and the front's outward normal at ``target`` then, from the
    still-air guess (straight line at full speed). ``ValueError`` if the shooting does not
    hit the target to 1e-6 m."""
    x0, y = np.asarray(start, float), np.asarray(target, float)
    d = x0.size
    na = d - 1

    def res(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return shoot(flow, x0, u_bar, _heading(p[:na], d), t0, t0 + p[na])[0] - y

    fit = least_squares(res, [*_angles(y - x0), np.linalg.norm(y - x0) / u_bar],
                        xtol=1e-12, ftol=1e-12)
    if np.max(np.abs(fit.fun)) > 1e-6:
        raise ValueError(f"min_time_to_reach: shooting missed by {np.max(np.abs(fit.fun))} m")
    T = float(fit.x[na])
    return T, shoot(flow, x0, u_bar, _heading(fit.x[:na], d), t0, t0 + T)[1]


def fronts_meet(flow: FlowField, players: list[Start], guess_point: ArrayLike,
                guess_time: float, *, t0: float = 0.0) -> Meeting:
    """The fronts of ``players`` (``(start, u_bar)``) through one point with linearly
    dependent normals (module docstring), from ``(guess_point, guess_time)``.
    ``ValueError`` if the equations are not solved to 1e-6."""
    X0 = np.asarray(guess_point, float)
    d = X0.size
    k = len(players)
    na = d - 1
    if not 2 <= k <= d + 1:
        raise ValueError(f"fronts_meet: needs 2..{d + 1} fronts, got {k}")

    def ends(p: NDArray[np.float64]) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        T = p[d]
        return [shoot(flow, x0, u, _heading(p[d + 1 + na * j: d + 1 + na * (j + 1)], d),
                      t0, t0 + T) for j, (x0, u) in enumerate(players)]

    def res(p: NDArray[np.float64]) -> NDArray[np.float64]:
        X = p[:d]
        e = ends(p)
        r = [v for x, _ in e for v in x - X]
        normals = np.array([n for _, n in e])
        if k == d and d == 3:
            r.append(float(np.linalg.det(normals)))
        elif k == 2:             # parallel: the second normal has no tangential part
            n1 = normals[0]
            helper = np.eye(d)[0] if abs(n1[0]) < 0.9 else np.eye(d)[1]
            t1 = helper - (helper @ n1) * n1
            t1 /= np.linalg.norm(t1)
            r.append(float(normals[1] @ t1))
            if d == 3:
                r.append(float(normals[1] @ np.cross(n1, t1)))
        return np.array(r)

    p0 = [*X0, guess_time, *[a for x0, _ in players for a in _angles(X0 - x0)]]
    fit = least_squares(res, p0, xtol=1e-12, ftol=1e-12)
    resid = float(np.max(np.abs(fit.fun)))
    if resid > 1e-6:
        raise ValueError(f"fronts_meet: equations not solved (residual {resid:.3g})")
    X, T = fit.x[:d], float(fit.x[d])
    normals = np.array([n for _, n in ends(fit.x)])
    speeds = np.array([u + float(np.asarray(flow.velocity(X, t0 + T), float) @ n)
                       for (_, u), n in zip(players, normals)])
    return Meeting(X, T, normals, speeds, resid)


def meeting_time_tolerance(meeting: Meeting, shift: float) -> float:
    """How far [s] the meeting time can move when every front moves by at most ``shift``
    [m] along its normal: ``shift sum |c_i| / |sum c_i s_i|`` with ``c`` spanning the
    normals' dependency (``sum c_i n_i = 0``) and ``s_i`` the normal speeds (front ``i``
    at ``t`` near ``T`` is ``n_i . (X - X_f) = s_i (t - T) + delta_i``)."""
    c = np.linalg.svd(meeting.normals.T)[2][-1]
    return float(shift * np.sum(np.abs(c)) / abs(float(c @ meeting.speeds)))
