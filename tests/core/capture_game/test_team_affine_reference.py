"""Chapter 5's fronts against the exact reachable sets of an affine 3D flow.

:mod:`pe_ros.core.capture_game.affine_reach` is checked first against closed forms and
simulated extremal controls (it is the reference, so it must be right on its own), then
used to check the level-set fronts, the first-entry times of Prop. 5.1 and a one-pursuer
capture time (eq. 113) at a coarse grid. The tolerance of every level-set comparison is one
cell of front position per front, the accuracy the 3D level-set tests already hold the
scheme to (tests/core/level_set/test_level_set.py), converted to time by the front's
normal speed taken from the reference; nothing is fitted to the measured errors (quoted in
the comments, ``pytest -s`` prints them).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pe_ros.core.capture_game.affine_reach import AffineReachableSet, capture_time
from pe_ros.core.capture_game.problem import CaptureGameProblem
from pe_ros.core.capture_game.propagation import small_time_front
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.capture_game.team_assignment import TeamGameProblem, assign_teams
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import AffineFlow
from pe_ros.core.level_set.front_propagator import FrontPropagator
from pe_ros.core.level_set.grid import Grid
from pe_ros.core.level_set.settings import LevelSetSettings

#: strain + rotation + a vertical shear, about the box centre: |w| <= 1.3 m/s within 3 m
A3 = np.array([[0.2, 0.3, 0.0], [-0.15, 0.1, 0.05], [0.0, 0.1, -0.1]])
FLOW = AffineFlow.about(A3, [5.0, 5.0, 5.0])
BOX = Box((0.0, 0.0, 0.0), (10.0, 10.0, 10.0))
N = 25
H = 10.0 / (N - 1)
COARSE = LevelSetSettings(grid_shape=N, scheme="eno2", rk_order=2, cfl=0.6, reinit_every=0,
                          history_interval=None)


def _reach(x0, u, A=A3, b=None):  # type: ignore[no-untyped-def]
    b = -np.asarray(A) @ np.array([5.0, 5.0, 5.0]) if b is None else b
    return AffineReachableSet(tuple(map(tuple, np.asarray(A))), tuple(b), tuple(x0), u)


# --- the reference on its own --------------------------------------------------------------

def test_support_function_is_attained_by_the_extremal_control_and_bounds_every_other() -> None:
    """h(l, t) against simulation: the control u*(s) = u e^{A^T (t - s)} l / |.| drives
    dX/dt = A X + b + u to a point with l . X(t) = h(l, t) (the support point), and random
    admissible controls stay below. Catches e^{A s} for e^{A^T s}, a wrong centre c(t) or
    a quadrature error (each moves l . X(t) off h by > 1e-3 here)."""
    R = _reach((4.0, 5.5, 6.0), 2.0)
    t = 1.3
    A, b = np.array(R.A), np.array(R.b)
    rng = np.random.default_rng(11)
    for ell in rng.normal(size=(4, 3)):
        ell /= np.linalg.norm(ell)

        def ode(s, x, ell=ell):  # type: ignore[no-untyped-def]
            q = expm(A.T * (t - s)) @ ell
            return A @ x + b + 2.0 * q / np.linalg.norm(q)

        sol = solve_ivp(ode, (0.0, t), R.x0, rtol=1e-11, atol=1e-11)
        assert float(ell @ sol.y[:, -1]) == pytest.approx(float(R.support(ell, t)), abs=1e-8)
        for u in rng.normal(size=(3, 3)):
            u = 2.0 * u / np.linalg.norm(u)
            other = solve_ivp(lambda s, x, u=u: A @ x + b + u, (0.0, t), R.x0, rtol=1e-11,
                              atol=1e-11)
            assert float(ell @ other.y[:, -1]) < float(R.support(ell, t)) - 1e-6


def test_signed_distance_first_entry_and_capture_time_closed_forms() -> None:
    """A = a I: R(t) is the ball of radius u (e^{at} - 1) / a about e^{at} X0, so the
    signed distance, the entry time of a point on the axis and the one-on-one capture time
    (e^{aT} d = (u - v)(e^{aT} - 1) / a) are closed forms; a skew A rotates the ball
    rigidly. Catches a sign error inside the set, a bracketing that returns the scan step
    instead of the root (errors ~ t / 400), or the maximisation stopping at the coarse
    lattice (~1e-3 m)."""
    a, t = 0.3, 1.0
    iso = AffineReachableSet(((a, 0, 0), (0, a, 0), (0, 0, a)), (0, 0, 0), (1.0, 0, 0), 2.0)
    pts = np.array([[3.0, 0, 0], [0.5, 0.1, 0.2], [2.9, 1.4, 0.1], [1.0, 0.0, 0.0]])
    exact = np.linalg.norm(pts - np.exp(a * t) * np.array([1.0, 0, 0]), axis=1) \
        - 2.0 * (np.exp(a * t) - 1) / a
    np.testing.assert_allclose(iso.signed_distance(pts, t), exact, atol=1e-7)
    E = (5 + 2 / a) / (1 + 2 / a)            # 5 - E = 2 (E - 1) / a
    assert iso.first_entry_time([5.0, 0, 0], 3.0) == pytest.approx(np.log(E) / a, abs=1e-8)
    P = AffineReachableSet(iso.A, iso.b, (0.0, 0, 0), 2.0)
    Ev = AffineReachableSet(iso.A, iso.b, (1.0, 0, 0), 1.0)
    assert capture_time(P, Ev, 5.0) == pytest.approx(np.log(1 / (1 - a)) / a, abs=1e-8)
    om = 0.4
    rot = AffineReachableSet(((0, -om, 0), (om, 0, 0), (0, 0, 0)), (0, 0, 0), (2.0, 0, 1.0),
                             1.5)
    c = np.array([2 * np.cos(om * t), 2 * np.sin(om * t), 1.0])
    np.testing.assert_allclose(rot.signed_distance(pts, t),
                               np.linalg.norm(pts - c, axis=1) - 1.5 * t, atol=1e-7)


# --- the level-set fronts against it ---------------------------------------------------------

def _zero_crossings(grid: Grid, phi: np.ndarray) -> np.ndarray:
    """Points where phi changes sign along the grid's edges (linear interpolation)."""
    pts = []
    X = grid.points
    for ax in range(3):
        a = [slice(None)] * 3
        b = [slice(None)] * 3
        a[ax], b[ax] = slice(0, -1), slice(1, None)
        pa, pb = phi[tuple(a)], phi[tuple(b)]
        cross = (pa <= 0) != (pb <= 0)
        f = pa[cross] / (pa[cross] - pb[cross])
        pts.append(X[tuple(a)][cross] + f[:, None] * (X[tuple(b)][cross] - X[tuple(a)][cross]))
    return np.concatenate(pts)


def test_level_set_front_lies_within_one_cell_of_the_exact_convex_set() -> None:
    """Eq. (114) in a 3D affine flow (strain, rotation, shear: the set is no ball): every
    zero crossing of the level set after 1.2 s is within one cell of the exact front
    (measured: 0.11 h at 25^3). Catches a flow term with the wrong sign or transposed
    Jacobian in 3D (the front then drifts several cells), or a lost axis in the 3D
    stencils."""
    grid = Grid.from_box(BOX, N)
    prop = FrontPropagator(grid, FLOW, COARSE)
    x0, u, t_init, t_end = np.array([4.0, 5.5, 5.0]), 2.0, 2.25 * H / 2.0, 1.2
    phi = small_time_front(prop, FLOW, x0, u, 0.0, t_init)
    t, speed = t_init, prop.speed_field(u)
    while t < t_end - 1e-12:
        (phi,), dt = prop.step([phi], [speed], t, t_end)
        t += dt
    pts = _zero_crossings(grid, phi)
    assert len(pts) > 300
    err = np.abs(_reach(x0, u).signed_distance(pts, t_end))
    print(f"front error vs the exact set: max {err.max() / H:.3f} h, mean "
          f"{err.mean() / H:.3f} h over {len(pts)} crossings")
    assert err.max() < H


PURSUERS = [("P1", (3.2, 4.0, 4.5), 2.0), ("P2", (7.2, 5.5, 5.0), 2.5),
            ("P3", (5.0, 7.4, 4.0), 1.8)]
EVADERS = [("E1", (4.5, 4.8, 5.4), 1.0), ("E2", (6.2, 6.0, 4.4), 0.8)]


def test_first_entry_times_and_teams_match_the_exact_sets() -> None:
    """Prop. 5.1 on the level-set fronts against the support-function reference: every
    t[i, k] within one cell of front motion (h / normal speed at entry) of the exact first
    entry, and the teams equal argmin_k of the exact matrix (its row gaps exceed the
    tolerance, so the comparison decides). Catches sampling the wrong field or point
    (pursuer/evader index swapped), an entry taken at the step's end instead of
    interpolated when steps are long, or the initial small-time set misplaced."""
    prob = TeamGameProblem(FLOW, BOX, PURSUERS, EVADERS, horizon=3.0)
    got = assign_teams(prob, COARSE, full_matrix=True)
    ref = np.array([[_reach(p, u).first_entry_time(e, 3.0, scan=60) for _, e, _ in EVADERS]
                    for _, p, u in PURSUERS])
    # the front's normal speed at the entry, from the reference: -d(sd)/dt there
    rate = np.array([[-(_reach(p, u).signed_distance(e, ref[i, k] + 1e-4)
                        - _reach(p, u).signed_distance(e, ref[i, k] - 1e-4)) / 2e-4
                      for k, (_, e, _) in enumerate(EVADERS)]
                     for i, (_, p, u) in enumerate(PURSUERS)])
    tol = H / rate
    err = np.abs(got.entry.times - ref)
    print("entry-time error / tolerance:\n", np.round(err / tol, 3))
    assert np.all(err < tol)
    for i, (pid, _, _) in enumerate(PURSUERS):
        best = int(np.argmin(ref[i]))
        others = np.delete(ref[i], best)
        assert np.min(others) - ref[i, best] > 2 * tol[i].max()        # a decided split
        assert pid in got.teams[EVADERS[best][0]]


def test_one_pursuer_capture_time_matches_the_exact_containment_time() -> None:
    """Eq. (113) with one pursuer: the level-set game's T against the first time the
    evader's exact set lies in the pursuer's (h_E <= h_P for every direction), within one
    cell per front of margin motion (2 h / the margin's rate at T). Catches a capture test
    that compares the fronts at the wrong time or with a flipped sign."""
    p, e = PURSUERS[1], EVADERS[0]
    prob = CaptureGameProblem(FLOW, BOX, (p,), e, horizon=4.0)
    res = solve_capture_game(prob, COARSE, classify=False, paths=False)
    P, E = _reach(p[1], p[2]), _reach(e[1], e[2])
    T_ref = capture_time(P, E, 4.0, scan=80)
    from pe_ros.core.capture_game.affine_reach import containment_margin
    rate = -(containment_margin(E, P, T_ref + 1e-4) - containment_margin(E, P, T_ref - 1e-4)) \
        / 2e-4
    print(f"T level set {res.capture_time:.4f} s, exact {T_ref:.4f} s, tolerance "
          f"{2 * H / rate:.4f} s")
    assert res.captured and abs(res.capture_time - T_ref) < 2 * H / rate
