"""The forbidden-region method (eq. 86) and the level-set path (eqs. 96-97) on exact cases.

Exact references used here, all in still water or uniform flow (where a uniform flow only
translates every set, so the answers are the still-water ones moved by ``w t``):

* one player's reachable set: the disk ``|X - X0 - w t| <= u t``;
* **slower pursuers enclosing a faster evader** (Apollonius): pursuer ``i`` reaches ``X``
  first iff ``g_i(X) = |X - P_i| / u_i <= e(X) = |X - E0| / v``; such points are covered
  for good (still water: the sets only grow), so the evader can only ever use its own
  component of ``{e < g}``, ``g = min_i g_i``. When that component is bounded and
  star-shaped about ``E0`` (checked ray by ray: in, band, out), every point of it is
  reached along the straight line at ``e(X)`` and held until ``g(X)``, so the usable set
  at ``t`` is ``{e <= t < g}`` there and ``T = max g`` over the component (here a vertex
  where three pursuers arrive together);
* **the shadow of one slow pursuer**: no safe path enters its Apollonius disk ``A``, so
  a point behind it needs at least the shortest path around ``A`` (two tangents and an
  arc); a point with ``e(X) <= t < g(X)`` (in ``R_E(t) minus R_P(t)``, the set that
  eq. 88 would use) but with that path longer than ``v t`` is not in the usable set.

Tolerances are error models: a front error bound divided by the rate at which the exact
capture margin closes (``dm/dt`` at ``T``). The forbidden-region front error is asserted
below at 0.1 h in uniform flow; the level-set solver's is taken as a quarter cell (its
capture times converge at first order, docs/reachability.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.capture_game import reachability_examples as ex
from pe_ros.core.capture_game.forbidden_region import (
    ForbiddenRegionSettings,
    polygon_signed_distance,
    solve_forbidden_region,
)
from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.capture_game.zermelo_extremals import shoot_extremals
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings

# --- exact references ------------------------------------------------------------------

def _g(X, P, U):
    """Earliest arrival time of the pursuers at X, shape X.shape[:-1]."""
    return np.min(np.linalg.norm(np.asarray(X)[..., None, :] - P, axis=-1) / U, axis=-1)


def equal_arrival_vertices(P, U):
    """Points where three pursuers arrive together: ``|X - P_i| = U_i t`` for i = 0, 1, 2.

    Closed form: subtracting the squared equations pairwise leaves two linear equations,
    so ``X = A + B s`` with ``s = t^2``; the first equation is then a quadratic in ``s``.
    Returns ``[(t, X), ...]`` for its real roots ``s > 0`` (no iterative solver)."""
    P, U = np.asarray(P, float), np.asarray(U, float)
    M = -2.0 * np.array([P[1] - P[0], P[2] - P[0]])
    q = np.array([P[k] @ P[k] - P[0] @ P[0] for k in (1, 2)])
    du = np.array([U[k] ** 2 - U[0] ** 2 for k in (1, 2)])
    A = np.linalg.solve(M, -q)
    B = np.linalg.solve(M, du)
    D = A - P[0]
    coef = [B @ B, 2.0 * (B @ D) - U[0] ** 2, D @ D]
    roots = np.roots(coef) if abs(coef[0]) > 1e-14 else np.array([-coef[2] / coef[1]])
    out = []
    for s in roots:
        if abs(s.imag) < 1e-12 and s.real > 0:
            out.append((float(np.sqrt(s.real)), A + B * s.real))
    return out


def apollonius_capture(E0, v, pursuers):
    """(T, X_f, dm/dt at T) for slower pursuers enclosing the evader in still water.

    Asserts the construction applies: along every ray from E0 the sign of ``e - g``
    changes exactly twice (the evader's own region, the pursuers' band, the outside),
    so the evader's component is bounded and star-shaped. ``T = max g`` over it: a polar
    sample locates the maximum, which is then taken exactly as the vertex where the three
    earliest pursuers there arrive together (:func:`equal_arrival_vertices`). ``dm/dt``
    is the closing rate of the margin ``m(t) = -max_X min_i (|X - P_i| - u_i t)``
    (distance units) at that vertex, by the envelope theorem: ``sum_i lambda_i u_i``
    with ``lambda >= 0``, ``sum lambda = 1``, ``sum lambda_i n_i = 0`` (``n_i`` the unit
    vectors from the pursuers to the vertex; ``lambda >= 0`` also says the vertex is a
    maximum of ``g``, not a saddle).
    """
    E0 = np.asarray(E0, float)
    P = np.array([p for p, _ in pursuers], float)
    U = np.array([u for _, u in pursuers], float)
    th = np.linspace(0.0, 2 * np.pi, 360, endpoint=False)
    rs = np.linspace(1e-3, 30.0, 6000)
    d = np.stack([np.cos(th), np.sin(th)], -1)
    X = E0 + rs[None, :, None] * d[:, None, :]
    f = np.linalg.norm(X - E0, axis=-1) / v - _g(X, P, U)
    changes = np.sum(np.diff(np.sign(f), axis=1) != 0, axis=1)
    assert np.all(changes == 2), "not enclosed, or not star-shaped about E0"
    rstar = rs[np.argmax(f > 0, axis=1)]
    frac = np.linspace(0.0, 1.0, 300)[:-1]
    S = E0 + (frac[None, :, None] * rstar[:, None, None]) * d[:, None, :]
    G = _g(S, P, U)
    k = np.unravel_index(np.argmax(G), G.shape)
    x0 = S[k]
    act = np.argsort(np.linalg.norm(x0 - P, axis=-1) / U)[:3]
    T, xf = min(equal_arrival_vertices(P[act], U[act]),
                key=lambda tx: np.linalg.norm(tx[1] - x0))
    assert abs(T - G[k]) < 0.02 and T >= G[k] - 1e-9     # that vertex is the sample's max
    assert abs(_g(xf, P, U) - T) < 1e-12                 # no other pursuer is earlier there
    assert np.linalg.norm(xf - E0) / v < T                # inside the evader's region
    n = (xf - P[act]) / np.linalg.norm(xf - P[act], axis=-1)[:, None]
    lam = np.linalg.solve(np.vstack([n.T, np.ones(3)]), [0.0, 0.0, 1.0])
    assert np.all(lam > 0)
    return T, xf, float(lam @ U[act])


def geodesic_around_disk(a, b, c, rho):
    """Shortest path length from ``a`` to ``b`` (outside the disk) avoiding the disk."""
    a, b, c = (np.asarray(z, float) for z in (a, b, c))
    da, db = np.linalg.norm(a - c), np.linalg.norm(b - c, axis=-1)
    cosg = np.clip(((b - c) @ (a - c)) / (da * db), -1.0, 1.0)
    arc = np.arccos(cosg) - np.arccos(rho / da) - np.arccos(rho / db)
    around = np.sqrt(da**2 - rho**2) + np.sqrt(db**2 - rho**2) + rho * arc
    return np.where(arc > 0, around, np.linalg.norm(b - a, axis=-1))


# Four pursuers slower than the evader around it (v = 1): T is a three-pursuer vertex.
ENCLOSURE = [((1.0, 1.0), 0.8), ((-1.0, 1.0), 0.85), ((-1.1, -0.9), 0.9), ((1.2, -1.0), 0.75)]
BOX = Box((-4.0, -4.0), (6.0, 4.0))


def _enclosure(w):
    return problem_from_arrays(UniformFlow(list(w)), BOX, [p for p, _ in ENCLOSURE],
                               [u for _, u in ENCLOSURE], (0.0, 0.0), 1.0, horizon=2.5)


def _frs(**kw):
    """Forbidden-region settings for the tests: 180-gon initial polygons instead of 720
    (the chord error of a 180-gon of the start radius, 4 cells, is 6e-4 h); the measured
    values below are with these settings."""
    return ForbiddenRegionSettings(extremal_headings=180, **kw)


def _shape(h):
    return (int(round(10 / h)) + 1, int(round(8 / h)) + 1)


# --- the forbidden-region method alone -------------------------------------------------

def test_front_in_uniform_flow_is_the_translated_disk() -> None:
    """One player in w = (0.3, -0.2): its set at 1.7 s is the disk of radius u t around
    the drifted start. Catches a wrong departure point (sign of w or of the control,
    a missing RK stage: the disk would be off-centre by ~w t or ~|w| dt), a heading set
    that is not rotated (a visible 32-gon), or a start-time offset (radius off by u dt)."""
    w, u, t = np.array([0.3, -0.2]), 0.8, 1.7
    prob = problem_from_arrays(UniformFlow(list(w)), Box((-4.0, -4.0), (4.0, 4.0)),
                               [(-1.0, 0.0)], u, (3.5, 3.5), 1.0, horizon=t)
    s = _frs(grid_shape=161, dt=0.05)
    res = solve_forbidden_region(prob, s)
    assert res.status == "escaped"
    h = 8.0 / 160
    th = np.linspace(0.0, 2 * np.pi, 180, endpoint=False)
    c = np.array([-1.0, 0.0]) + w * t
    ring = c + u * t * np.stack([np.cos(th), np.sin(th)], -1)
    v = _sample(res.fields["P1"], Box((-4.0, -4.0), (4.0, 4.0)), ring)
    assert np.max(np.abs(v)) < 0.1 * h          # measured 0.08 h


def _sample(phi, box, pts):
    """Bilinear interpolation (a plain reference, not the solver's kernel)."""
    lo, hi = np.asarray(box.lower, float), np.asarray(box.upper, float)
    n = np.array(phi.shape)
    s = (np.asarray(pts, float) - lo) / (hi - lo) * (n - 1)
    i = np.clip(np.floor(s).astype(int), 0, n - 2)
    f = s - i
    return ((1 - f[:, 0]) * (1 - f[:, 1]) * phi[i[:, 0], i[:, 1]]
            + f[:, 0] * (1 - f[:, 1]) * phi[i[:, 0] + 1, i[:, 1]]
            + (1 - f[:, 0]) * f[:, 1] * phi[i[:, 0], i[:, 1] + 1]
            + f[:, 0] * f[:, 1] * phi[i[:, 0] + 1, i[:, 1] + 1])


def test_front_in_rankine_flow_matches_the_extremals() -> None:
    """Non-uniform flow: P1 of section 4.5 (1.5 m/s from [13, 13]) after 1.5 s; its front
    passes through the Zermelo extremals' endpoints (Pontryagin, no grid; before any
    caustic). Catches departure points traced in the wrong flow or without its spatial
    variation (e.g. w frozen at the arrival node: errors ~ |dw/dX| u t^2)."""
    prob = ex.rankine_three_pursuers(0.5, pursuers=(1,), horizon=1.5)
    res = solve_forbidden_region(prob, _frs(grid_shape=101, dt=0.05))
    fan = shoot_extremals(prob.flow, (13.0, 13.0), 1.5, 0.0, [1.5], n_headings=90)
    h = 25.0 / 100
    v = _sample(res.fields["P1"], prob.domain, fan.positions[0])
    assert np.max(np.abs(v)) < 0.1 * h          # measured 0.03 h


def test_polygon_signed_distance_of_a_square() -> None:
    """The initial fronts are signed distances of extremal polygons: sign and value."""
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    d = polygon_signed_distance(np.array([[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 0.5]]), sq)
    np.testing.assert_allclose(d, [-1.0, 1.0, np.sqrt(2.0), -0.5])


def test_with_faster_pursuers_it_is_eq_88() -> None:
    """Prop. 4.1 case (every pursuer faster): the rule reduces to eq. (88), and the
    capture time is the closed form of the guard configuration of test_solve.py
    (top vertex of two Apollonius circles of ratio 2: T = -1/6 + sqrt(R^2 - 1),
    R = 2 |P1| / 3). Catches a forbidden rule that removes too much (e.g. the evader's
    set cut by a pursuer's set it never entered)."""
    P = [(-3.0, 0.5), (0.0, -3.0), (3.0, 0.5)]
    prob = problem_from_arrays(UniformFlow([0.0, 0.0]), Box((-5.0, -5.0), (5.0, 5.0)), P, 2.0,
                               (0.0, 0.0), 1.0, horizon=2.5)
    res = solve_forbidden_region(prob, _frs(grid_shape=101, dt=0.05))
    R = 2.0 * np.hypot(3.0, 0.5) / 3.0
    T = -1.0 / 6.0 + np.sqrt(R * R - 1.0)                # 1.59717
    h = 0.1
    # the margin closes at about u - v = 1 m/s at the vertex
    assert res.captured and abs(res.capture_time - T) < 0.1 * h / 1.0
    assert np.linalg.norm(res.capture_point - [0.0, T]) < 1.5 * h


# --- both methods on exact cases ---------------------------------------------------------

@pytest.mark.parametrize("w", [(0.0, 0.0), (0.6, 0.3)], ids=["still", "uniform"])
def test_slower_pursuers_enclosing_a_faster_evader_capture_it_at_the_apollonius_vertex(w):
    """Eq. (86) with every pursuer slower (0.75-0.9 m/s vs 1): exact T = 1.71321 s at the
    vertex where P1, P3 and P4 arrive together (module docstring). Both methods must find
    capture (a solver that lets the evader pass through a slower pursuer's set reports
    escape), the time to their front error over the margin's closing rate (0.83 m/s), and
    X_f (moved by w T in the uniform flow)."""
    T, xf, rate = apollonius_capture((0.0, 0.0), 1.0, ENCLOSURE)
    xf = xf + np.array(w) * T
    prob = _enclosure(w)
    h = 0.05
    fr = solve_forbidden_region(prob, _frs(grid_shape=_shape(h), dt=0.1))
    assert fr.captured
    assert abs(fr.capture_time - T) < 0.1 * h / rate  # measured 3.4e-3, 2e-4 s (tol 6e-3)
    assert np.linalg.norm(fr.capture_point - xf) < h
    h_ls = 0.1
    ls = solve_capture_game(prob, LevelSetSettings.default(grid_shape=_shape(h_ls)),
                            classify=False, paths=False)
    assert ls.captured
    assert abs(ls.capture_time - T) < 0.25 * h_ls / rate     # measured 0.013 s (tol 0.03)
    assert np.linalg.norm(ls.capture_point - xf) < h_ls


SHADOW_P, SHADOW_U, SHADOW_T = (1.2, 0.0), 0.7, 6.0


def _shadow_points(h):
    """(shadowed, visible) sample points at SHADOW_T, at least 2 h from every boundary."""
    k = SHADOW_U / 1.0
    p = np.array(SHADOW_P)
    c, rho = p / (1 - k * k), np.linalg.norm(p) * k / (1 - k * k)   # Apollonius disk A
    xs = np.arange(-2.8, 6.8, h / 2)
    ys = np.arange(-3.8, 3.8, h / 2)
    X = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1).reshape(-1, 2)
    m, t = 2 * h, SHADOW_T
    e = np.linalg.norm(X, axis=-1)
    g = np.linalg.norm(X - p, axis=-1) / SHADOW_U
    naive = (e <= t - m) & (g > t + m / SHADOW_U)          # in R_E(t) \ R_P(t), eq. 88
    outside_a = np.linalg.norm(X - c, axis=-1) > rho + m
    X, naive = X[outside_a], naive[outside_a]
    L = geodesic_around_disk([0.0, 0.0], X, c, rho)
    shadowed = naive & (L > t + m)
    # visible: the straight segment from E0 keeps m away from A
    s = np.clip((X @ c) / np.maximum(np.einsum("ij,ij->i", X, X), 1e-12), 0.0, 1.0)
    seg = np.linalg.norm(s[:, None] * X - c, axis=-1)
    visible = naive & (seg > rho + m)
    return X[shadowed], X[visible]


def test_the_usable_set_excludes_the_shadow_of_a_slow_pursuer() -> None:
    """One pursuer at 0.7 m/s 1.2 m from the evader, still water, t = 6 s: the points
    behind its Apollonius disk that the straight line cannot reach are not usable (no
    safe path is shorter than the way around the disk), although they are in
    R_E(t) \\ R_P(t) - the set eq. (88) would use. The visible points are usable. Both
    methods. Catches a forbidden rule that is missing or only applied at the step's end
    points (the evader would reach the shadow through the pursuer's set), and one that
    removes visible points."""
    h = 0.1
    shadowed, visible = _shadow_points(h)
    assert len(shadowed) >= 20 and len(visible) >= 1000         # the test is not vacuous
    box = Box((-3.0, -4.0), (7.0, 4.0))
    prob = problem_from_arrays(UniformFlow([0.0, 0.0]), box, [SHADOW_P], SHADOW_U,
                               (0.0, 0.0), 1.0, horizon=SHADOW_T)
    shape = (101, 81)
    fr = solve_forbidden_region(prob, _frs(grid_shape=shape, dt=0.1))
    assert fr.status == "escaped"
    usable = np.maximum(_sample(fr.fields["E"], box, shadowed),
                        -_sample(fr.fields["P1"], box, shadowed))
    assert np.all(usable > 0)
    usable = np.maximum(_sample(fr.fields["E"], box, visible),
                        -_sample(fr.fields["P1"], box, visible))
    assert np.all(usable < 0)
    ls = solve_capture_game(prob, LevelSetSettings.default(grid_shape=shape), classify=False,
                            paths=False)
    assert ls.status == "escaped"
    for pts, sign in ((shadowed, 1.0), (visible, -1.0)):
        usable = np.maximum(_sample(ls.fields["E"], box, pts), -_sample(ls.fields["P1"], box,
                                                                          pts))
        assert np.all(sign * usable > 0)


DRIFT = dict(u=0.3, w=(1.0, 0.0), t=1.5)


def _drifting_problem():
    return problem_from_arrays(UniformFlow(list(DRIFT["w"])), Box((0.0, 0.0), (10.0, 10.0)),
                               [(2.0, 3.0), (2.0, 8.0)], [DRIFT["u"], 1.5], (5.0, 5.0), 1.0,
                               horizon=DRIFT["t"])


def _disk_error(phi, box):
    """Largest |phi| on the exact front of the drifting pursuer, and phi at its centre."""
    t = DRIFT["t"]
    c = np.array([2.0, 3.0]) + np.array(DRIFT["w"]) * t
    th = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
    ring = c + DRIFT["u"] * t * np.stack([np.cos(th), np.sin(th)], -1)
    return float(np.max(np.abs(_sample(phi, box, ring)))), float(_sample(phi, box, c[None])[0])


def test_forbidden_region_keeps_a_slow_pursuer_drifting_in_a_faster_flow() -> None:
    """A pursuer at 0.3 m/s in a 1 m/s uniform flow: its set is the disk of radius 0.45 m
    around the drifted start at 1.5 s (exact). Catches a slow front lost to the grid."""
    box = Box((0.0, 0.0), (10.0, 10.0))
    res = solve_forbidden_region(_drifting_problem(),
                                 _frs(grid_shape=101, dt=0.05))
    err, centre = _disk_error(res.fields["P1"], box)
    assert centre < -0.3 and err < 0.1 * 0.1


def test_level_set_keeps_a_slow_pursuer_drifting_in_a_faster_flow() -> None:
    """The same exact disk through the level-set path (solve_capture_game)."""
    box = Box((0.0, 0.0), (10.0, 10.0))
    with pytest.warns(UserWarning):          # the flow outruns P1 everywhere (it is meant to)
        res = solve_capture_game(_drifting_problem(), LevelSetSettings.default(grid_shape=101),
                                 classify=False, paths=False)
    err, centre = _disk_error(res.fields["P1"], box)
    assert centre < -0.3 and err < 0.25 * 0.1


# --- "undecided at this grid": an eq. (97) capture resting on a sub-cell pocket --------

def _strip_run(pursuer_speed: float):
    """A level-set state at a lattice "capture" with a usable strip 0.2 h wide.

    Still water, 41 x 41 nodes on [-1, 1]^2 (h = 0.05), evader 1 m/s, two pursuers at
    ``pursuer_speed`` (< 1: eq. 97). The evader's set is the disk of radius 0.8; the
    pursuers' sets are the half-planes ``x < x_m - d`` and ``x > x_m + d`` with
    ``d = 0.1 h`` and ``x_m`` a node plus h / 8: the strip between them holds no point of
    the lattice test's h / 4 sub-lattice, so that test sees margin +0.025 h >= 0
    (captured), while the strip is usable (the true margin is -d). The pursuers' fronts
    close it at ``2 * pursuer_speed``. Linear fields: every interpolant is exact."""
    from pe_ros.core.capture_game.propagation import GameRun
    from pe_ros.core.capture_game.usable_set import usable_margin
    from pe_ros.core.level_set.front_propagator import FrontPropagator
    from pe_ros.core.level_set.grid import Grid

    box = Box((-1.0, -1.0), (1.0, 1.0))
    prob = problem_from_arrays(UniformFlow([0.0, 0.0]), box, [(-0.5, 0.0), (0.5, 0.0)],
                               pursuer_speed, (0.0, 0.5), 1.0, horizon=5.0)
    settings = LevelSetSettings.default(grid_shape=41)
    grid = Grid.from_box(prob.domain, 41)
    prop = FrontPropagator(grid, prob.flow, settings, prob.domain.obstacle_distance(grid.points))
    h = grid.min_spacing
    x_m, d = 0.0 + h / 8, 0.1 * h
    X = grid.points
    fields = {"E": np.linalg.norm(X, axis=-1) - 0.8, "P1": X[..., 0] - (x_m - d),
              "P2": (x_m + d) - X[..., 0]}
    m_lattice, _ = usable_margin(grid, fields["E"], [fields["P1"], fields["P2"]], 0.0)
    assert m_lattice >= 0.0            # the lattice test would call this a capture
    run = GameRun("captured", 1.0, np.array([x_m, 0.0]), 0.0, 1.0, 0, fields, None, {},
                  grid, prop)
    return prob, settings, run, h, d


def test_a_persisting_subcell_pocket_is_undecided_at_this_grid() -> None:
    """Pursuers at 0.01 m/s close the 0.2 h strip in 0.5 s = 10 h / v_bar: still open a
    cell-crossing time after T. The check must report the pocket (margin -d) and call
    the capture undecided; catches a check that trusts the lattice (margin >= 0), or that
    only looks at T without asking whether the pocket closes."""
    from pe_ros.core.capture_game.solve import pocket_after_capture

    prob, settings, run, h, d = _strip_run(0.01)
    m_T, m_late = pocket_after_capture(prob, settings, run, 1.0)
    assert m_T == pytest.approx(-d, abs=0.01 * h)
    assert m_late is not None and m_late < 0.0                   # undecided


def test_a_closing_subcell_pocket_is_a_capture() -> None:
    """Pursuers at 0.9 m/s close the same strip in 0.011 s (0.2 h / v_bar): a sub-cell
    pocket at T, but gone within a cell-crossing time: decided. Catches a flag raised on
    every negative margin (every eq. 97 capture would be "undecided")."""
    from pe_ros.core.capture_game.solve import pocket_after_capture

    prob, settings, run, h, d = _strip_run(0.9)
    m_T, m_late = pocket_after_capture(prob, settings, run, 1.0)
    assert m_T == pytest.approx(-d, abs=0.01 * h)
    assert m_late is None                                        # closed: decided


def test_the_solver_reports_the_pocket_check_on_eq_97_games_only() -> None:
    """solve_capture_game fills ``subcell_margin`` / ``undecided_at_grid``: on the
    Apollonius enclosure (a clean capture at a three-pursuer vertex, T exact) the flag is
    not set and the margin at T is within the lattice's sampling error (h / 8); with
    Prop. 4.1 (every pursuer faster) the check does not run. Catches the result fields
    left at their defaults, or a flag set on a clean capture."""
    prob = _enclosure((0.0, 0.0))
    h = 0.1
    res = solve_capture_game(prob, LevelSetSettings.default(grid_shape=_shape(h)),
                             classify=False, paths=False)
    assert res.captured and res.subcell_margin is not None
    assert -h / 8 <= res.subcell_margin <= 0.0 and not res.undecided_at_grid
    fast = problem_from_arrays(UniformFlow([0.0, 0.0]), BOX, [p for p, _ in ENCLOSURE], 1.2,
                               (0.0, 0.0), 1.0, horizon=2.5)
    res = solve_capture_game(fast, LevelSetSettings.default(grid_shape=_shape(h)),
                             classify=False, paths=False)
    assert res.captured and res.subcell_margin is None and not res.undecided_at_grid


# --- the guard role (section 4.4.2) against a closed form and the second method ---------

@pytest.mark.slow
def test_the_guard_of_the_enclosure_is_a_guard_by_closed_form_and_both_methods() -> None:
    """ENCLOSURE: P1, P3 and P4 arrive together at X_f at T (active, closed form); P2
    arrives there later, yet without P2 the evader has a refuge until past the horizon:
    a point X0 reached along a straight segment on which the evader is always first
    (``e < g`` along it, so it can wait at X0 until the remaining pursuers' arrival
    ``g(X0)``). So P2 is a guard (section 4.4.2: not at X_f, but its set bounds the
    usable set). The level-set classification must say so, and the forbidden-region
    method must find escape without P2. Catches guards classified as redundant (a
    sub-game wrongly captured, e.g. a lost front or the eq. 97 slowdown leaking), as
    active (a front tolerance too wide), and a second method that cannot see escape."""
    T, xf, _ = apollonius_capture((0.0, 0.0), 1.0, ENCLOSURE)
    P = np.array([p for p, _ in ENCLOSURE])
    U = np.array([u for _, u in ENCLOSURE])
    arrive = np.linalg.norm(xf - P, axis=-1) / U
    np.testing.assert_allclose(arrive[[0, 2, 3]], T, atol=1e-12)
    h = 0.1
    assert (arrive[1] - T) * U[1] > 2 * h      # P2 is 2.3 cells from X_f at T (tol 0.75 h)
    keep = [0, 2, 3]
    horizon = 2.5
    x0 = np.array([-2.6, 2.6])                                 # towards P2's gap
    seg = np.linspace(0.0, 1.0, 2001)[1:, None] * x0
    e, g = np.linalg.norm(seg, axis=-1), _g(seg, P[keep], U[keep])
    assert np.all(e < g) and _g(x0, P[keep], U[keep]) > horizon + 0.5   # refuge
    assert _g(x0, P, U) < np.linalg.norm(x0)                   # ... that P2 denies
    prob = _enclosure((0.0, 0.0))
    res = solve_capture_game(prob, LevelSetSettings.default(grid_shape=_shape(h)),
                             paths=False)
    assert res.captured
    assert {k: v.value for k, v in res.roles.items()} == {
        "P1": "active", "P2": "guard", "P3": "active", "P4": "active"}
    fr = solve_forbidden_region(prob.with_pursuers(("P1", "P3", "P4")),
                                _frs(grid_shape=_shape(h), dt=0.1))
    assert fr.status == "escaped"


def test_eq_97_start_waits_for_the_slowest_disk_only_while_the_disks_are_apart() -> None:
    """The later start of the eq. (97) fronts (propagation.run_fronts): when the players are
    far apart every front starts once the slowest player's drifted disk is
    ``initial_radius_cells`` across (t_init = t0 + 1.5 h / 0.3 here); when the pursuer's
    disk would then already touch the evader's, the drifted disks are not the reachable
    sets (eq. 97 slows the evader inside them), so the start stays at the fastest
    player's 1.5 cells. Catches a start that loses slow fronts, and one that starts from
    overlapping disks."""
    from pe_ros.core.capture_game.propagation import run_fronts

    s = LevelSetSettings.default(grid_shape=101)
    h = 0.1
    far = _drifting_problem()
    with pytest.warns(UserWarning):
        run = run_fronts(far, s, t_stop=1.0, store_history=False, progress=None, cancel=None)
    assert run.t_init == pytest.approx(1.5 * h / DRIFT["u"], rel=1e-12)
    near = problem_from_arrays(UniformFlow(list(DRIFT["w"])), Box((0.0, 0.0), (10.0, 10.0)),
                               [(4.6, 5.0)], [DRIFT["u"]], (5.0, 5.0), 1.0, horizon=1.0,
                               capture_radius=0.05)
    with pytest.warns(UserWarning):
        run = run_fronts(near, s, t_stop=1.0, store_history=False, progress=None, cancel=None)
    # 0.4 m apart: at 0.5 s the disks (0.15 + 0.5 m) overlap, so the start is 1.5 h / 1.0
    assert run.t_init == pytest.approx(1.5 * h / 1.0, rel=1e-12)
