"""Section 5.5's first example as shipped (config/scenarios/chapter5_hurricane.yaml): the
hurricane flow of eqs. (123)-(124), five pursuers, two evaders.

The text reports Prop. 5.1's teams P1, P2, P5 -> E1 and P3, P4 -> E2 (and T_1 = 1.20,
T_2 = 0.76, which docs/chapter5.md compares with the converged values; a grid this coarse
decides the split, not the times). The second method is Zermelo's navigation problem solved
by shooting (no level set): extremals ``dX/dt = u lambda / |lambda| + w``,
``d lambda / dt = -J^T lambda`` give the minimum time-to-reach ``T*(X_P0, X_E0)`` of
Problem 5.1 (proof 5.3.1 equates it with the first entry) and the fronts' meeting point
at capture: where the evader's last uncovered pocket closes, its front and its active
pursuers' fronts pass through one point ``X_f`` at ``T`` (four fronts: a vertex; three:
a point where their normals are coplanar).
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from pe_ros.core.capture_game.team_assignment import INTERPOLATED
from pe_ros.core.capture_game.team_game import TeamGameProblem, solve_team_game
from pe_ros.core.level_set.settings import LevelSetSettings
from pe_ros.scenario_file import load


def _extremal_ode(flow, u_bar):  # type: ignore[no-untyped-def]
    def ode(t, y):  # type: ignore[no-untyped-def]
        x, lam = y[:3], y[3:]
        J = flow.jacobian(x[None, :], t)[0]
        return np.concatenate([u_bar * lam / np.linalg.norm(lam) + flow.velocity(x, t),
                               -J.T @ lam])
    return ode


def _shoot(flow, start, u_bar, angles, T):  # type: ignore[no-untyped-def]
    """The extremal of initial heading ``angles`` (azimuth, elevation) at ``T``: (X,
    unit costate = the front's outward normal there)."""
    th, ph = angles
    lam0 = np.array([np.cos(th) * np.cos(ph), np.sin(th) * np.cos(ph), np.sin(ph)])
    sol = solve_ivp(_extremal_ode(flow, u_bar), (0.0, T), np.concatenate([start, lam0]),
                    rtol=1e-9, atol=1e-9)
    y = sol.y[:, -1]
    return y[:3], y[3:] / np.linalg.norm(y[3:])


def _angles(d: np.ndarray) -> list[float]:
    d = d / np.linalg.norm(d)
    return [float(np.arctan2(d[1], d[0])), float(np.arcsin(d[2]))]


def _zermelo_time(flow, start, u_bar, target) -> tuple[float, np.ndarray]:  # type: ignore[no-untyped-def]
    """Minimum time from ``start`` to ``target``: the initial heading and the time with
    X(T) = target, from the straight line in still air. Returns (T, the normal there)."""
    d = np.asarray(target, float) - np.asarray(start, float)
    fit = least_squares(lambda p: _shoot(flow, start, u_bar, p[:2], p[2])[0] - target,
                        [*_angles(d), np.linalg.norm(d) / u_bar], xtol=1e-12, ftol=1e-12)
    assert np.max(np.abs(fit.fun)) < 1e-6
    return float(fit.x[2]), _shoot(flow, start, u_bar, fit.x[:2], fit.x[2])[1]


def _fronts_meet(flow, players, X0, T0):  # type: ignore[no-untyped-def]
    """(X_f, T, normals, normal speeds) where the fronts of ``players`` ((start, u_bar)
    pairs) pass through one point with linearly dependent normals: four fronts in 3D
    always are (a vertex); for three the determinant is required to vanish. Newton from
    the level set's (X0, T0)."""
    def solve(p):  # type: ignore[no-untyped-def]
        X, T = np.array(p[:3]), p[3]
        ends = [_shoot(flow, x0, u, p[4 + 2 * k: 6 + 2 * k], T)
                for k, (x0, u) in enumerate(players)]
        r = [v for x, _ in ends for v in x - X]
        if len(players) == 3:
            r.append(np.linalg.det(np.array([n for _, n in ends])))
        return np.array(r), ends

    p0 = [*X0, T0, *[a for x0, _ in players for a in _angles(X0 - x0)]]
    fit = least_squares(lambda p: solve(p)[0], p0, xtol=1e-12, ftol=1e-12)
    assert np.max(np.abs(fit.fun)) < 1e-6
    X, T = fit.x[:3], float(fit.x[3])
    normals = np.array([n for _, n in solve(fit.x)[1]])
    speeds = np.array([u + float(flow.velocity(X, T) @ n) for (_, u), n in
                       zip(players, normals)])
    return X, T, normals, speeds


@pytest.mark.slow
def test_hurricane_teams_entry_and_capture_times_against_zermelo_extremals() -> None:
    """The shipped example at 33^3 (h = 4 m; the 3D band of 8 cells). (1) Prop. 5.1's
    teams are the text's, P1, P2, P5 -> E1 and P3, P4 -> E2. (2) Each pursuer's first
    entry is within one cell of front motion (h / the normal speed u + w . n at the
    evader's start) of Zermelo's minimum time-to-reach (measured: <= 0.12 of that at
    25-33^3), the other evader's later. (3) Each T_j and X_f is where the team's fronts
    meet by extremals - E1: the vertex of P1, P2, P5 and E1's fronts, 1.1765 s; E2: P3, P4
    and E2's fronts with coplanar normals, 0.7428 s (P4 alone: 0.8236 s, so P3 is needed)
    - within one cell of every front: a front moved by d_i shifts the meeting time by
    -sum c_i d_i / sum c_i s_i (c spanning the normals' dependency, s_i the normal
    speeds), so the bound is h sum |c_i| / |sum c_i s_i|; X_f within two cells. Measured:
    +0.0025 s, +0.0021 s (the level set converges to them from above: 1.1787 / 0.7447 at
    65^3, 1.1782 / 0.7438 at 129^3; the text prints 1.20 / 0.76). The split alone would
    not see the wind (still air gives the same teams); the times do: in still air P3
    reaches E2's start at 0.573 s, in the hurricane at 0.83 s. Catches the fronts advanced
    without (or with a wrongly scaled) sqrt(z / h) wind, a pursuer/evader index mix-up in
    the entry matrix, and a team game that plays a team with the wrong evader or
    pursuers."""
    sc = load("chapter5_hurricane")
    prob = TeamGameProblem(sc.flow, sc.domain,
                           tuple((v.id, v.position, v.max_speed) for v in sc.pursuers),
                           tuple((v.id, v.position, v.max_speed) for v in sc.evaders),
                           horizon=sc.simulation.t_max)
    settings = replace(LevelSetSettings(), grid_shape=33, band_cells=8.0,
                       history_interval=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)    # the flow outruns p1, p2 somewhere
        res = solve_team_game(prob, settings, classify=False, paths=False)
    assert res.teams == {"e1": ("p1", "p2", "p5"), "e2": ("p3", "p4")}
    entry = res.assignment.entry
    t = entry.times
    h = 128.0 / 32
    ratios = np.full((5, 2), np.nan)
    for i, p in enumerate(prob.pursuers):
        # Prop. 5.1 stops a front at its first entry: one finite time per row, the other
        # start not entered by then (the front was followed to at least that time)
        assert np.isfinite(t[i]).sum() == 1 and entry.how[i].count(INTERPOLATED) == 1
        for k, e in enumerate(prob.evaders):
            T, n = _zermelo_time(sc.flow, np.array(p.position), p.max_speed,
                                 np.array(e.position))
            tol = h / (p.max_speed + float(sc.flow.velocity(np.array(e.position), T) @ n))
            if np.isfinite(t[i, k]):
                ratios[i, k] = abs(t[i, k] - T) / tol
            else:
                assert T > np.nanmin(t[i]) + tol
    print("first-entry error / (h / normal speed)\n", np.round(ratios, 3))
    assert np.nanmax(ratios) < 1.0
    start = {v.id: (np.array(v.position), v.max_speed) for v in (*prob.pursuers,
                                                                 *prob.evaders)}
    for e, team in res.teams.items():
        game = res.games[e]
        assert game is not None and game.capture_time is not None
        X, T, normals, speeds = _fronts_meet(sc.flow, [start[k] for k in (*team, e)],
                                             game.capture_point, game.capture_time)
        c = np.linalg.svd(normals.T)[2][-1]          # sum_i c_i n_i = 0
        tol = h * float(np.sum(np.abs(c))) / abs(float(c @ speeds))
        print(f"{e}: T level set {game.capture_time:.4f} s, extremals {T:.4f} s "
              f"(tolerance {tol:.4f} s); X_f {np.round(game.capture_point, 2)} vs "
              f"{np.round(X, 2)}")
        assert abs(game.capture_time - T) < tol
        assert np.linalg.norm(game.capture_point - X) < 2 * h
