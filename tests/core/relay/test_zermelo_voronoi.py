"""ZVD polygons (Prop. 2.1) against an independent grid labelling by least eq. (7) time."""

import numpy as np
import pytest

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import AffineFlow, UniformFlow, UniformTimeVaryingFlow
from pe_ros.core.relay.kinetic_delaunay import KineticDelaunay
from pe_ros.core.relay.zermelo import time_to_intercept_batch
from pe_ros.core.relay.zermelo_voronoi import (
    ZermeloVoronoiDiagram,
    arrival_time_labels,
    polygon_area,
    voronoi_neighbours,
)

CH2_WIND = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"], speed_bound=0.5)
DOMAIN = Box((-2.0, -2.0), (12.0, 12.0))


@pytest.fixture(scope="module")
def generators() -> np.ndarray:
    return np.random.default_rng(11).uniform(0, 10, (9, 2))


def _near_label_change(lab: np.ndarray, k: int) -> np.ndarray:
    near = np.zeros(lab.shape, dtype=bool)
    for dy in range(-k, k + 1):
        for dx in range(-k, k + 1):
            near |= np.roll(np.roll(lab, dy, 0), dx, 1) != lab
    return near


@pytest.mark.parametrize("t_k", [0.0, 2.7])
def test_polygons_agree_with_grid_labelling(generators: np.ndarray, t_k: float) -> None:
    zvd = ZermeloVoronoiDiagram(generators, 1.2, CH2_WIND, t_k, domain=DOMAIN)
    xs = ys = np.linspace(-1.95, 11.95, 70)
    lab, _ = arrival_time_labels(generators, 1.2, CH2_WIND, t_k, xs, ys)
    gx, gy = np.meshgrid(xs, ys)
    loc = zvd.locate(np.stack([gx.ravel(), gy.ravel()], 1)).reshape(lab.shape)
    assert np.all(loc >= 0)
    wrong = loc != lab
    assert not np.any(wrong & ~_near_label_change(lab, 1))
    assert wrong.mean() < 0.002
    # the cells tile the domain
    assert sum(polygon_area(c) for c in zvd.cells) == pytest.approx(14.0 * 14.0, rel=1e-9)


def test_wind_moves_the_cells_away_from_ordinary_voronoi(generators: np.ndarray) -> None:
    zvd = ZermeloVoronoiDiagram(generators, 1.2, UniformFlow([0.45, 0.0]), 0.0,
                                domain=DOMAIN)
    xs = ys = np.linspace(-1.95, 11.95, 50)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], 1)
    euclid = np.argmin(np.linalg.norm(pts[None] - generators[:, None], axis=-1), axis=0)
    assert np.mean(zvd.locate(pts) != euclid) > 0.05      # ordinary VD would be wrong here
    assert np.mean(zvd.locate(pts) != zvd.nearest_generator(pts)) < 0.01


def test_eq_3_normalisation_u_bar_1_t_0() -> None:
    # with u_bar = 1 and t_k = 0 the map is eq. (3) verbatim: X + int_0^{|X - P_i|} w
    P = np.array([[0.0, 0.0], [3.0, 1.0], [1.0, 4.0], [5.0, 5.0]])
    zvd = ZermeloVoronoiDiagram(P, 1.0, CH2_WIND, 0.0)
    X = np.array([2.0, -1.0])
    np.testing.assert_allclose(zvd.transform(1, X),
                               X + CH2_WIND.displacement(0.0, np.linalg.norm(X - P[1])),
                               atol=1e-11)


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="coincident"):
        ZermeloVoronoiDiagram([[0, 0], [1, 1], [0, 0]], 1.2, CH2_WIND, 0.0)
    with pytest.raises(ValueError, match="exceed the flow bound"):
        ZermeloVoronoiDiagram([[0, 0], [1, 1]], 0.5, CH2_WIND, 0.0)
    with pytest.raises(ValueError, match="depends on X"):
        ZermeloVoronoiDiagram([[0, 0], [1, 1]], 1.2, AffineFlow(np.eye(2)), 0.0)


def test_target_outside_the_domain_is_labelled_minus_one(generators: np.ndarray) -> None:
    zvd = ZermeloVoronoiDiagram(generators, 1.2, CH2_WIND, 0.0, domain=DOMAIN)
    out = np.array([[50.0, 50.0]])
    assert zvd.locate(out).tolist() == [-1]
    assert 0 <= zvd.nearest_generator(out)[0] < len(generators)   # eq. (7) works anywhere


def test_few_generators_and_neighbours() -> None:
    nb = voronoi_neighbours([[0, 0], [1, 0], [0, 1]])
    assert [sorted(x.tolist()) for x in nb] == [[1, 2], [0, 2], [0, 1]]
    zvd = ZermeloVoronoiDiagram([[0.0, 0.0], [4.0, 0.0]], 1.2, CH2_WIND, 0.0,
                                domain=Box((-5.0, -5.0), (9.0, 5.0)))
    assert sum(polygon_area(c) for c in zvd.cells) == pytest.approx(140.0, rel=1e-9)


_STENCIL_DIRS = [(1, 0), (2, 1), (1, 1), (1, 2), (0, 1), (-1, 2), (-1, 1), (-2, 1), (-1, 0),
                 (-2, -1), (-1, -1), (-1, -2), (0, -1), (1, -2), (1, -1), (2, -1)]


def stencil_factor(rho: float) -> float:
    """Worst ratio (time along the two stencil directions bracketing e) / (time along e)
    for a vehicle of speed 1 in a uniform flow of speed ``rho`` (any direction): the error
    bound of a graph search on the 16-neighbour stencil, from geometry alone."""
    ang = np.sort(np.arctan2([d[1] for d in _STENCIL_DIRS], [d[0] for d in _STENCIL_DIRS]))
    ang = np.append(ang, ang[0] + 2 * np.pi)

    def speed(e: np.ndarray, w: np.ndarray) -> np.ndarray:      # ground speed along e
        we = e @ w
        return we + np.sqrt(1.0 - w @ w + we * we)

    worst = 1.0
    for phi in np.linspace(0.0, 2 * np.pi, 72, endpoint=False):
        w = rho * np.array([np.cos(phi), np.sin(phi)])
        for a1, a2 in zip(ang[:-1], ang[1:], strict=True):
            e1, e2 = np.array([np.cos(a1), np.sin(a1)]), np.array([np.cos(a2), np.sin(a2)])
            th = np.linspace(a1, a2, 41)
            e = np.stack([np.cos(th), np.sin(th)], -1)
            ab = np.linalg.solve(np.stack([e1, e2], 1), e.T)      # e = a e1 + b e2
            ratio = (ab[0] / speed(e1, w) + ab[1] / speed(e2, w)) * speed(e, w)
            worst = max(worst, float(ratio.max()))
    return worst


def affine_arrival_times(A: np.ndarray, b: np.ndarray, P: np.ndarray, nodes: np.ndarray,
                         u: float, *, t_end: float, n_t: int = 281,
                         n_eta: int = 180) -> np.ndarray:
    """Exact least arrival times (n_generators, n_nodes) in the affine flow w = A x + b.

    An independent method (no graph, no stencil): the reachable set of dx/dt = A x + b + u v,
    |v| <= 1, from p is convex with support function
    eta . (e^{At} p + beta_t) + u int_0^t |e^{A^T q} eta| dq, beta_t = int_0^t e^{Aq} b dq,
    so a node y is reached at the first t with max_eta [eta . y - support(eta)] <= 0
    (scipy's expm of one step and its powers, Simpson in time, the max over an angle grid
    refined by a parabola, the crossing interpolated linearly between time samples)."""
    from scipy.integrate import cumulative_simpson
    from scipy.linalg import expm

    ts = np.linspace(0.0, t_end, n_t)
    ang = np.linspace(0.0, 2 * np.pi, n_eta, endpoint=False)
    eta = np.stack([np.cos(ang), np.sin(ang)], -1)
    fine = np.linspace(0.0, t_end, 4 * (n_t - 1) + 1)
    step = expm(A * (fine[1] - fine[0]))     # e^{A t_k} = (e^{A dt})^k: one expm call
    E = np.empty((fine.size, 2, 2))
    E[0] = np.eye(2)
    for k in range(1, fine.size):
        E[k] = E[k - 1] @ step
    speed = np.linalg.norm(np.einsum("tba,nb->tna", E, eta), axis=-1)
    h = u * cumulative_simpson(speed, x=fine, axis=0, initial=0.0)[::4]
    beta = cumulative_simpson(E @ b, x=fine, axis=0, initial=0.0)[::4]
    E = E[::4]
    base, r = nodes @ eta.T, np.arange(len(nodes))
    out = np.empty((len(P), len(nodes)))
    for g, p in enumerate(P):
        support = (E @ p + beta) @ eta.T + h                        # (n_t, n_eta)
        G = np.empty((len(nodes), n_t))
        for k in range(n_t):
            val = base - support[k]
            i = val.argmax(axis=1)
            lo, mid, hi = val[r, i - 1], val[r, i], val[r, (i + 1) % n_eta]
            den = lo - 2 * mid + hi
            G[:, k] = mid - np.where(den < 0, (lo - hi) ** 2 / (8 * np.where(den < 0, den, -1.0)),
                                     0.0)
        hit = G <= 0.0
        j = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
        jm = np.maximum(j - 1, 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(j > 0, G[r, jm] / (G[r, jm] - G[r, j]), 0.0)
        out[g] = np.where(j < 0, np.inf, ts[jm] + frac * (ts[1] - ts[0]))
    return out


def _check_graph_labels(P: np.ndarray, u: float, w_bar: float, xs: np.ndarray,
                        lab: np.ndarray, T: np.ndarray, T_ref: np.ndarray,
                        tol: float) -> float:
    """Graph times within the scheme's error bound of the reference, and labels equal to
    the reference's wherever its two best times differ by more than that bound (away from
    cell boundaries). Returns the fraction of nodes whose label was checked."""
    F = stencil_factor(w_bar / u)
    h = xs[1] - xs[0]
    # seeds: the 4 corners of each generator's cell; d = distance to the nearest one
    corner = np.floor((P - xs[0]) / h + 1e-9)
    d = np.min([np.linalg.norm(P - (xs[0] + (corner + c) * h), axis=1)
                for c in ((0, 0), (0, 1), (1, 0), (1, 1))], axis=0)
    best, order = T_ref.min(axis=0).reshape(lab.shape), np.sort(T_ref, axis=0)
    seed = float(np.max((1 + F) * d / (u - w_bar)))
    assert np.all(T >= best - tol)                  # a graph path is a feasible path
    assert np.all(T <= F * best + seed + tol)       # the stencil's and the seeds' error
    band = (F - 1) * best + seed + 2 * tol
    away = (order[1] - order[0]).reshape(lab.shape) > band
    np.testing.assert_array_equal(lab[away], T_ref.argmin(axis=0).reshape(lab.shape)[away])
    return float(away.mean())


def test_reachable_set_reference_is_eq_7_in_a_uniform_flow() -> None:
    """The reference of the next tests, validated: with A = 0 it must give eq. (7)'s exact
    times (measured: 1.1e-4 s off; the tolerance 1e-3 s is what the next tests rely on)."""
    P = np.array([[1.0, 1.0], [8.0, 2.0], [4.0, 8.0]])
    xs = np.linspace(0, 10, 21)
    gx, gy = np.meshgrid(xs, xs)
    nodes = np.stack([gx.ravel(), gy.ravel()], 1)
    exact = arrival_time_labels(P, 1.2, UniformFlow([0.3, -0.2]), 0.0, xs, xs)[1].ravel()
    ref = affine_arrival_times(np.zeros((2, 2)), np.array([0.3, -0.2]), P, nodes, 1.2,
                               t_end=14.0)
    np.testing.assert_allclose(ref.min(axis=0), exact, rtol=0, atol=1e-3)


def test_graph_labelling_matches_exact_when_uniform() -> None:
    """The graph search (used for w(X, t)) on a uniform flow declared space-dependent,
    against eq. (7)'s exact times. Bugs caught: a wrong ground speed (sign of <w, e>, |w|
    in the wrong place) makes some moves faster than possible (lower bound) or slower than
    the stencil's bound (upper bound); a mislabelled source or a stale heap entry gives a
    wrong label away from the cell boundaries. The bound is derived, not fitted: the
    stencil factor for |w| / u (3.6 % here) and zero seeding error (generators on nodes)."""
    P = np.array([[1.0, 1.0], [8.0, 2.0], [4.0, 8.0]])
    xs = ys = np.linspace(0, 10, 41)
    flow = UniformFlow([0.3, -0.2])
    _, T_exact = arrival_time_labels(P, 1.2, flow, 0.0, xs, ys)
    gx, gy = np.meshgrid(xs, ys)
    T_all = time_to_intercept_batch(P, np.stack([gx.ravel(), gy.ravel()], 1), 1.2, flow,
                                    0.0).time

    class Wrapped(AffineFlow):          # the same flow, but declared space-dependent
        is_uniform = False

    lab, T = arrival_time_labels(P, 1.2, Wrapped(np.zeros((2, 2)) + 1e-300, [0.3, -0.2]),
                                 0.0, xs, ys)
    checked = _check_graph_labels(P, 1.2, float(np.hypot(0.3, 0.2)), xs, lab, T, T_all, 1e-9)
    assert checked > 0.8
    np.testing.assert_allclose(T_all.min(axis=0).reshape(T.shape), T_exact, atol=1e-12)


def test_graph_labelling_in_a_space_dependent_flow_matches_reachable_sets() -> None:
    """Brute-force fastest-path reference for a flow w(X): a non-normal affine flow
    w = A (X - c), where the exact reachable sets (convex) give every node's least arrival
    time (:func:`affine_arrival_times`, validated above). The graph search's times lie within
    the scheme's derived bound (measured: -1e-4 / +5.7e-2 s, ratio <= 1.032 against a bound
    of 1.044) and its labels equal the exact ones wherever the two best times differ by more
    than that bound. Bug caught: a flow sampled at the wrong place or time along a move
    (the ground speed of a space-dependent flow), on top of those of the uniform test; the
    labels must also differ from the still-air (Euclidean) ones, or this proves nothing."""
    P = np.array([[1.0, 1.0], [8.0, 2.0], [4.0, 8.0]])
    xs = ys = np.linspace(0, 10, 41)
    A, c = np.array([[0.04, -0.06], [0.05, -0.02]]), np.array([5.0, 5.0])
    flow = AffineFlow.about(A, c)
    w_bar = flow.speed_bound(Box((0.0, 0.0), (10.0, 10.0)))
    gx, gy = np.meshgrid(xs, ys)
    nodes = np.stack([gx.ravel(), gy.ravel()], 1)
    T_ref = affine_arrival_times(A, -A @ c, P, nodes, 1.2, t_end=14.0)
    lab, T = arrival_time_labels(P, 1.2, flow, 0.0, xs, ys)
    checked = _check_graph_labels(P, 1.2, w_bar, xs, lab, T, T_ref, 2e-3)
    assert checked > 0.8
    euclid = np.argmin(np.linalg.norm(nodes[None] - P[:, None], axis=-1), axis=0)
    assert np.mean(T_ref.argmin(axis=0) != euclid) > 0.02


def _all_others(n: int) -> list[np.ndarray]:
    return [np.delete(np.arange(n), i) for i in range(n)]


def _same_cells(a: ZermeloVoronoiDiagram, b: ZermeloVoronoiDiagram) -> None:
    """Equal pre-image and ZV cells. With more half-planes a cell can only shrink, so
    ``b`` built from all other generators (the exact intersection) has the smallest cells:
    equal areas mean equal cells, and a missing neighbour shows as a larger one."""
    for va, vb in zip(a.voronoi_cells, b.voronoi_cells, strict=True):
        assert polygon_area(va) == pytest.approx(polygon_area(vb), rel=1e-10, abs=1e-10)
    for za, zb in zip(a.cells, b.cells, strict=True):
        assert polygon_area(za) == pytest.approx(polygon_area(zb), rel=1e-9, abs=1e-9)


def test_cells_from_kinetic_delaunay_neighbours_equal_a_full_recomputation(
        generators: np.ndarray) -> None:
    """The ZVD built from Algorithm 1's neighbours (the kinetic structure kept up to date
    while the pursuers move) against the same diagram with every other generator as a
    candidate neighbour (no triangulation at all), step by step. Bug caught: neighbour
    lists that miss a Voronoi neighbour after an update (stale star, wrong index mapping,
    the ghost vertex leaking in as an index) give a cell too large; the control at the end
    shows that one missing neighbour is seen."""
    rng = np.random.default_rng(5)
    P = generators.copy()
    kd = KineticDelaunay(P)
    t, changed = 0.0, 0
    before = [set(x.tolist()) for x in kd.neighbour_lists()]
    for _ in range(6):
        P = P + rng.normal(0.0, 0.6, P.shape)          # large enough to change neighbours
        t += 0.5
        st = kd.update(P)
        assert not st.rebuilt
        nb = kd.neighbour_lists()
        assert all(len(P) not in x for x in nb)          # no ghost vertex among them
        now = [set(x.tolist()) for x in nb]
        changed += now != before
        before = now
        fast = ZermeloVoronoiDiagram(P, 1.2, CH2_WIND, t, domain=DOMAIN, neighbours=nb)
        full = ZermeloVoronoiDiagram(P, 1.2, CH2_WIND, t, domain=DOMAIN,
                                     neighbours=_all_others(len(P)))
        _same_cells(fast, full)
        xs = np.linspace(-1.9, 11.9, 40)
        gx, gy = np.meshgrid(xs, xs)
        pts = np.stack([gx.ravel(), gy.ravel()], 1)
        np.testing.assert_array_equal(fast.locate(pts), full.locate(pts))
    assert changed >= 3                 # the updates really changed the neighbours
    # control: drop one Delaunay neighbour of generator 0 and its cell grows
    short = [x.copy() for x in kd.neighbour_lists()]
    short[0] = short[0][1:]
    broken = ZermeloVoronoiDiagram(P, 1.2, CH2_WIND, t, domain=DOMAIN, neighbours=short)
    assert polygon_area(broken.voronoi_cells[0]) > polygon_area(full.voronoi_cells[0]) + 1e-6


@pytest.mark.parametrize("kind", ["collinear", "cocircular"])
def test_degenerate_generators(kind: str) -> None:
    """Collinear generators (no Delaunay triangulation: every other generator is a
    neighbour) and cocircular ones (a Voronoi vertex of degree > 3: the Delaunay
    triangulation is not unique, scipy and Algorithm 1 may pick different diagonals).
    Reference: the exact half-plane intersection with all other generators, least-eq. (7)
    membership away from the cell boundaries, and the cells tiling the domain. Bug caught:
    a neighbour list that depends on the diagonal chosen, or a fallback that drops
    generators, gives missing or overlapping cells."""
    if kind == "collinear":
        P = np.stack([np.linspace(1.0, 9.0, 5), np.full(5, 5.0)], axis=1)
        with pytest.raises(ValueError, match="collinear"):
            KineticDelaunay(P)
        candidates = [voronoi_neighbours(P)]
    else:
        ang = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
        ring = np.stack([5 + 4 * np.cos(ang), 5 + 4 * np.sin(ang)], axis=1)
        square = np.array([[4.0, 4.0], [6.0, 4.0], [6.0, 6.0], [4.0, 6.0]])  # cocircular too
        P = np.vstack([ring, square])
        kd = KineticDelaunay(P + np.random.default_rng(2).normal(0, 0.3, P.shape))
        assert not kd.update(P).rebuilt and kd.is_delaunay()
        candidates = [voronoi_neighbours(P), kd.neighbour_lists()]
    full = ZermeloVoronoiDiagram(P, 1.2, CH2_WIND, 1.0, domain=DOMAIN,
                                 neighbours=_all_others(len(P)))
    for nb in candidates:
        _same_cells(ZermeloVoronoiDiagram(P, 1.2, CH2_WIND, 1.0, domain=DOMAIN,
                                          neighbours=nb), full)
    assert sum(polygon_area(c) for c in full.cells) == pytest.approx(14.0 * 14.0, rel=1e-9)
    xs = np.linspace(-1.95, 11.95, 70)
    gx, gy = np.meshgrid(xs, xs)
    pts = np.stack([gx.ravel(), gy.ravel()], 1)
    exact = full.nearest_generator(pts).reshape(gx.shape)
    loc = full.locate(pts).reshape(gx.shape)
    assert np.all(loc >= 0)
    assert not np.any((loc != exact) & ~_near_label_change(exact, 1))
