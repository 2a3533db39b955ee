"""Section 5.5's first example as shipped (config/scenarios/chapter5_hurricane.yaml): the
hurricane flow of eqs. (123)-(124), five pursuers, two evaders.

The text reports Prop. 5.1's teams P1, P2, P5 -> E1 and P3, P4 -> E2 (and T_1 = 1.20,
T_2 = 0.76, which docs/chapter5.md compares with the converged values; a grid this coarse
decides the split, not the times). The second method for the first-entry times is
Zermelo's navigation problem solved by shooting (no level set): the minimum time-to-reach
``T*(X_P0, X_E0)`` of Problem 5.1, which proof 5.3.1 equates with the first entry.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from pe_ros.core.capture_game.team_assignment import INTERPOLATED, assign_teams
from pe_ros.core.capture_game.team_game import TeamGameProblem
from pe_ros.core.level_set.settings import LevelSetSettings
from pe_ros.scenario_file import load


def _zermelo_time(flow, start, u_bar, target) -> tuple[float, np.ndarray]:  # type: ignore[no-untyped-def]
    """Minimum time from ``start`` to ``target`` for dX/dt = u_bar lambda / |lambda| + w(X),
    d lambda / dt = -J(X)^T lambda (Pontryagin): the initial heading (two angles) and the
    time solving X(T) = target, from the straight line in still air. Returns (T, the
    heading at arrival)."""
    def ode(t, y):  # type: ignore[no-untyped-def]
        x, lam = y[:3], y[3:]
        J = flow.jacobian(x[None, :], t)[0]
        return np.concatenate([u_bar * lam / np.linalg.norm(lam) + flow.velocity(x, t),
                               -J.T @ lam])

    def shoot(p):  # type: ignore[no-untyped-def]
        th, ph, T = p
        lam0 = np.array([np.cos(th) * np.cos(ph), np.sin(th) * np.cos(ph), np.sin(ph)])
        sol = solve_ivp(ode, (0.0, T), np.concatenate([start, lam0]), rtol=1e-9, atol=1e-9)
        return sol.y[:, -1]

    d = np.asarray(target, float) - np.asarray(start, float)
    p0 = [np.arctan2(d[1], d[0]), np.arcsin(d[2] / np.linalg.norm(d)),
          np.linalg.norm(d) / u_bar]
    fit = least_squares(lambda p: shoot(p)[:3] - target, p0, xtol=1e-12, ftol=1e-12)
    assert np.max(np.abs(fit.fun)) < 1e-6
    end = shoot(fit.x)
    return float(fit.x[2]), end[3:] / np.linalg.norm(end[3:])


def test_hurricane_prop_5_1_split_is_the_texts() -> None:
    """Prop. 5.1 on the fronts at 25^3 (h = 5.3 m) reproduces the text's split
    P1, P2, P5 -> E1 and P3, P4 -> E2, and each pursuer's first entry is within one cell of
    front motion (h / the front's normal speed u + w . n at the evader's start, n the
    extremal's heading) of the minimum time-to-reach by Zermelo extremals (measured: <= 0.12
    of that), the other evader's later. The split alone would not see the wind (still air
    gives the same teams); the times do: in still air P3 reaches E2's start at 0.573 s, in
    the hurricane at 0.84 s. Catches the fronts advanced without (or with a wrongly
    scaled) sqrt(z / h) wind, and a pursuer/evader index mix-up in the entry matrix."""
    sc = load("chapter5_hurricane")
    prob = TeamGameProblem(sc.flow, sc.domain,
                           tuple((v.id, v.position, v.max_speed) for v in sc.pursuers),
                           tuple((v.id, v.position, v.max_speed) for v in sc.evaders),
                           horizon=sc.simulation.t_max)
    settings = replace(LevelSetSettings(), grid_shape=25, history_interval=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)    # the flow outruns p1, p2 somewhere
        got = assign_teams(prob, settings)
    assert got.teams == {"e1": ("p1", "p2", "p5"), "e2": ("p3", "p4")}
    t = got.entry.times
    h = 128.0 / 24
    ratios = np.full((5, 2), np.nan)
    for i, p in enumerate(prob.pursuers):
        # Prop. 5.1 stops a front at its first entry: one finite time per row, the other
        # start not entered by then (the front was followed to at least that time)
        assert np.isfinite(t[i]).sum() == 1 and got.entry.how[i].count(INTERPOLATED) == 1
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
