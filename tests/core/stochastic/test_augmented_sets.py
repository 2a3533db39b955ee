"""Augmented reachable sets on the grid (Def. 6.3): the dilation by the confidence ellipse
against the exact support function (convex) and a brute-force Minkowski sum (non-convex),
and the covariances carried along the characteristics against the closed form."""

from __future__ import annotations

import numpy as np

from pe_ros.core.capture_game.affine_reach import AffineReachableSet
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_field import FlowField
from pe_ros.core.flow.flow_models import AffineFlow
from pe_ros.core.flow.stochastic_flow import AffineDiffusion, StochasticFlow
from pe_ros.core.level_set.contour import zero_contour
from pe_ros.core.level_set.grid import Grid
from pe_ros.core.stochastic.augmented_sets import (
    CharacteristicCovariance,
    UniformCovariance,
    _contour_kernel,
    _psi_kernel,
    _psi_kernel_all,
    augmented_level,
    ellipse_inverse_maps,
    front_segments,
)
from pe_ros.core.stochastic.sampling import euler_maruyama

ALPHA = 5.991
#: off-diagonal on purpose: an ellipse built with the text's g_P (matrix [[c, s], [s, c]],
#: not a rotation) or with Sigma's inverse in place of Sigma has another support function
SIGMA = np.array([[0.09, 0.05], [0.05, 0.04]])


def _grid(n: int = 101, half: float = 5.0) -> Grid:
    return Grid.from_box(Box((-half, -half), (half, half)), (n, n))


def _support(points: np.ndarray, L: np.ndarray) -> np.ndarray:
    return np.max(L @ points.T, axis=1)


def test_disk_dilated_by_constant_ellipse_has_the_exact_support_function() -> None:
    """The zero set of psi for a disk of radius 2 and one Sigma has support ``2 + sqrt(alpha
    l' Sigma l)`` to within a small fraction of a cell. Catches a wrong ellipse (rotation,
    inverse, a missing sqrt(alpha)) and a wrong metric distance to the segments."""
    g = _grid()
    phi = np.linalg.norm(g.points, axis=-1) - 2.0
    seg = front_segments(g, phi)
    psi = augmented_level(g, phi, seg, SIGMA, ALPHA)
    x, y = g.axes
    pts = zero_contour(x, y, psi).reshape(-1, 2)
    th = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    L = np.stack([np.cos(th), np.sin(th)], -1)
    exact = 2.0 + np.sqrt(ALPHA * np.einsum("ni,ij,nj->n", L, SIGMA, L))
    err = np.abs(_support(pts, L) - exact)
    h = g.min_spacing
    assert err.max() < 0.05 * h, err.max() / h


def test_psi_is_a_signed_distance_near_its_zero_set() -> None:
    """|psi| equals the Euclidean distance to the augmented boundary up to O(h^2 + psi^2):
    nodes within a quarter cell of it, against the distance to a fine polygon of the exact
    boundary (the support points of ``2 + ellipse``); measured 0.011 h on this grid (the
    polygonal front's O(h^2) plus the normalisation's O(psi^2)). Catches a missing gradient
    normalisation: the metric distance d_k - 1 itself is off by the factor |M^-1 n| (1.2 to
    3.6 here), an error of >= 0.05 h a quarter cell out, which would bias the capture
    margin's secant root."""
    g = _grid()
    phi = np.linalg.norm(g.points, axis=-1) - 2.0
    psi = augmented_level(g, phi, front_segments(g, phi), SIGMA, ALPHA)
    th = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    L = np.stack([np.cos(th), np.sin(th)], -1)
    q = np.sqrt(np.einsum("ni,ij,nj->n", L, SIGMA, L))
    boundary = 2.0 * L + np.sqrt(ALPHA) * (L @ SIGMA) / q[:, None]   # support points
    h = g.min_spacing
    near = np.abs(psi) < 0.25 * h
    P = g.points[near]
    dist = np.min(np.linalg.norm(P[:, None, :] - boundary[None, :, :], axis=-1), axis=1)
    inside = psi[near] < 0
    exact = np.where(inside, -dist, dist)
    assert near.sum() > 20
    assert np.max(np.abs(psi[near] - exact)) < 0.03 * h


def test_nonconvex_set_matches_brute_force_minkowski_sum() -> None:
    """Two overlapping disks (a non-convex set with a notch): the sign of psi at every node
    against brute force, ``Y`` inside the mean set or within the ellipse of one of 8000
    boundary points. Nodes within 0.02 h of the brute-force boundary are not judged. Catches a
    dilation by support functions (which would fill the notch) and a wrong inside test."""
    g = _grid(81)
    c1, c2, R = np.array([-1.2, 0.0]), np.array([1.2, 0.0]), 1.5
    P = g.points
    phi = np.minimum(np.linalg.norm(P - c1, axis=-1), np.linalg.norm(P - c2, axis=-1)) - R
    psi = augmented_level(g, phi, front_segments(g, phi), SIGMA, ALPHA)
    th = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
    circle = R * np.stack([np.cos(th), np.sin(th)], -1)
    bnd = np.concatenate([c1 + circle, c2 + circle])
    bnd = bnd[np.minimum(np.linalg.norm(bnd - c1, axis=-1),
                         np.linalg.norm(bnd - c2, axis=-1)) >= R - 1e-9]
    Sinv = np.linalg.inv(SIGMA)
    flat = P.reshape(-1, 2)
    reach = np.sqrt(ALPHA * np.linalg.eigvalsh(SIGMA)[-1])     # largest semi-axis
    far = phi.reshape(-1) > reach + 1e-9
    assert np.all(psi.reshape(-1)[far] > 0)
    outside = (phi.reshape(-1) > 0) & ~far
    sel = flat[outside]
    qmin = np.empty(len(sel))
    for a in range(0, len(sel), 512):
        off = sel[a:a + 512, None, :] - bnd[None]
        qmin[a:a + 512] = np.min(np.einsum("pki,ij,pkj->pk", off, Sinv, off), axis=1)
    # |sqrt(q) - sqrt(alpha)| times the ellipse's smallest semi-axis: a distance lower bound
    gap = np.abs(np.sqrt(qmin) - np.sqrt(ALPHA)) * np.sqrt(np.linalg.eigvalsh(SIGMA)[0])
    judged = gap > 0.02 * g.min_spacing
    brute_in = qmin <= ALPHA
    ours_in = psi.reshape(-1)[outside] <= 0
    assert judged.sum() > 800
    assert np.array_equal(brute_in[judged], ours_in[judged])
    assert np.all(psi[phi <= 0] < 0)


def test_characteristics_reach_the_exact_front_and_carry_the_closed_form_covariance() -> None:
    """In the affine drift of eq. (138) with constant G: every characteristic end point lies
    on the exact mean front (support function of chapter 5's affine reference) and carries
    the Van Loan covariance. Catches a wrong costate equation (e.g. dlambda/dt = +D' lambda
    ends off the front) and a wrong covariance ODE (D S + S D' + G G')."""
    A = np.array([[0.2, 0.3], [-0.15, 0.1]])
    flow = AffineFlow.about(A, [15.0, 15.0])
    GGt = 0.0625 * np.eye(2)
    cc = CharacteristicCovariance(flow, lambda x, t: np.broadcast_to(GGt, x.shape[:-1]
                                                                     + (2, 2)),
                                  [12.0, 12.0], 3.0, 0.0, 2.0, n=64, dt=0.02)
    exact = AffineReachableSet.in_flow(flow, [12.0, 12.0], 3.0)
    X_end = cc.X[-1]
    assert np.max(np.abs(exact.signed_distance(X_end, 2.0))) < 1e-6
    S_exact = UniformCovariance(A, GGt).matrix(2.0)
    assert np.max(np.abs(cc.at(X_end, 2.0) - S_exact)) < 1e-8
    # "nearest characteristic": an interior time, points slightly off the front
    Xm, _ = cc._interp(1.3)
    np.testing.assert_allclose(cc.at(Xm + 0.01, 1.3), UniformCovariance(A, GGt).at(Xm, 1.3),
                               atol=1e-6)


def _dilated_disk_support_error(n: int) -> float:
    g = _grid(n)
    phi = np.linalg.norm(g.points, axis=-1) - 1.7
    psi = augmented_level(g, phi, front_segments(g, phi), SIGMA, ALPHA)
    x, y = g.axes
    pts = zero_contour(x, y, psi).reshape(-1, 2)
    th = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    L = np.stack([np.cos(th), np.sin(th)], -1)
    exact = 1.7 + np.sqrt(ALPHA * np.einsum("ni,ij,nj->n", L, SIGMA, L))
    return float(np.max(np.abs(_support(pts, L) - exact)))


def test_support_error_is_second_order_in_the_cell() -> None:
    """Halving the cell divides the support error of the dilated disk by about 4 (ratio <
    0.4). Catches an error of fixed size in metres (an offset of the contour, a regularised
    covariance too large) that the one-grid test above could pass on a fine enough grid."""
    coarse, fine = _dilated_disk_support_error(61), _dilated_disk_support_error(121)
    assert fine < 0.4 * coarse, (coarse, fine)


class _SwirlDrift(FlowField):
    """A non-affine steady drift, F = (0.4 sin(y / 2), -0.3 sin(x / 2)): D varies along every
    path (the test's own analytic Jacobian)."""

    is_steady = True

    def velocity(self, x, t):  # type: ignore[no-untyped-def]
        p = np.asarray(x, float)
        return np.stack([0.4 * np.sin(p[..., 1] / 2), -0.3 * np.sin(p[..., 0] / 2)], -1)

    def jacobian(self, x, t, *, h: float = 0.0):  # type: ignore[no-untyped-def]
        p = np.asarray(x, float)
        J = np.zeros(p.shape + (2,))
        J[..., 0, 1] = 0.2 * np.cos(p[..., 1] / 2)
        J[..., 1, 0] = -0.15 * np.cos(p[..., 0] / 2)
        return J

    def speed_bound(self, domain):  # type: ignore[no-untyped-def]
        return 0.5


def test_characteristic_covariance_matches_sampled_paths_in_a_nonaffine_flow() -> None:
    """Mode (b) where D and G vary: for three extremals of a non-affine drift with G(X) =
    0.04 (1 + 0.15 x) I, 4000 Euler-Maruyama paths under the extremal's own control end with
    a sample covariance within 12 % (Frobenius, relative) of the Sigma carried along it
    (sampling error ~2 % per standard error, measured 2.8-3.3 %). Catches a covariance ODE
    that uses D or G G' at the start instead of along the path (the start's G with D = 0 is
    35-37 % off here), or a D' transposed."""
    drift = _SwirlDrift()
    G1 = np.zeros((2, 2, 2))
    G1[0, 0, 0] = G1[1, 1, 0] = 0.04 * 0.15
    diffusion = AffineDiffusion(0.04 * np.eye(2), G1)
    flow = StochasticFlow(drift, diffusion)
    cc = CharacteristicCovariance(drift, diffusion.covariance_rate, [1.0, 0.0], 2.0, 0.0, 2.0,
                                  n=8, dt=0.005)
    for j in (0, 1, 3):
        def control(t, X, j=j):  # type: ignore[no-untyped-def]
            i = min(int(round(t / 0.005)), len(cc.times) - 1)
            return 2.0 * cc.L[i, j]

        res = euler_maruyama(flow, [1.0, 0.0], control, 2.0, n_paths=4000, dt=0.005,
                             seed=11 + j)
        S_mc = np.cov(res.terminal.T)
        S_lin = cc.S[-1, j]
        rel = np.linalg.norm(S_mc - S_lin) / np.linalg.norm(S_lin)
        assert rel < 0.12, (j, rel)
        S_start = 2.0 * diffusion.covariance_rate(np.array([1.0, 0.0]), 0.0)   # D=0, G(x0)
        assert np.linalg.norm(S_start - S_lin) / np.linalg.norm(S_lin) > 0.25


def test_compiled_contour_is_zero_contour_bit_for_bit() -> None:
    """The compiled marching squares of front_segments against chapter 4's numpy
    zero_contour (the slow obvious version) on smooth fields, fields with exact zeros and
    ties (rounded), and noise (many saddles): the same segments in the same order, bit for
    bit. Catches a wrong saddle rule, swapped edge ends, an interpolation written another
    way (other bits), a lost zero-length filter, and a window cut of front_segments that
    drops a crossed cell."""
    rng = np.random.default_rng(11)
    x, y = np.linspace(0.0, 3.0, 31), np.linspace(-1.0, 2.0, 41)
    X, Y = np.meshgrid(x, y, indexing="ij")
    h = min(np.diff(x).min(), np.diff(y).min())
    grid = Grid.from_box(Box((0.0, -1.0), (3.0, 2.0)), (31, 41))
    assert np.array_equal(grid.axes[0], x) and np.array_equal(grid.axes[1], y)
    for trial in range(60):
        f = np.sin(rng.uniform(1, 5) * X + rng.uniform()) * np.cos(rng.uniform(1, 5) * Y) \
            + rng.uniform(-0.5, 0.5)
        if trial % 3 == 0:
            f = np.round(f, 1)
        if trial % 4 == 1:
            f = rng.normal(size=f.shape)
        ref = zero_contour(x, y, f)
        got = _contour_kernel(x, y, np.ascontiguousarray(f), 1e-9 * h)
        assert got.shape == ref.shape and np.array_equal(got, ref), trial
        whole = front_segments(grid, f)        # cropped to the crossed cells' box first
        assert np.array_equal(np.sort(whole.reshape(-1)), np.sort(ref.reshape(-1))), trial


def test_warm_started_psi_kernel_is_the_plain_loop_bit_for_bit() -> None:
    """_psi_kernel (each point starts from the previous point's minimiser) against
    _psi_kernel_all (every segment, in order) on random closed fronts with anisotropic or
    isotropic covariances, a few segments, a zero-length one, points in grid order or
    shuffled, and inside/outside cutoffs that differ: the same values bit for bit. Catches
    a warm start that leaks the previous point's value instead of its segment, a cutoff
    swapped between inside and outside points, and bounds without rounding slack (the
    minimum then depends on the visiting order by the last bit: seen with an isotropic
    ellipse whose nearest point is a box corner)."""
    rng = np.random.default_rng(5)
    for trial in range(80):
        K = int(rng.integers(1, 250))
        th = np.sort(rng.uniform(0, 2 * np.pi, K + 1))
        P = rng.uniform(-3, 3, 2) + rng.uniform(1, 5) * np.stack(
            [np.cos(th) * (1 + 0.3 * np.sin(3 * th)), np.sin(th)], -1)
        seg = np.stack([P[:-1], P[1:]], 1)
        if trial % 7 == 0:
            seg = seg[:3]
        if trial % 11 == 0:
            seg[0, 1] = seg[0, 0]
        k = len(seg)
        if trial % 2:
            L = rng.normal(size=(k, 2, 2)) * rng.uniform(0.01, 1)
            S = L @ np.transpose(L, (0, 2, 1))
        else:
            S = np.broadcast_to(rng.uniform(1e-3, 0.5) * np.eye(2), (k, 2, 2))
        Minv = np.ascontiguousarray(ellipse_inverse_maps(S, ALPHA, 0.1))
        sv = np.linalg.svd(Minv, compute_uv=False)
        axes = np.ascontiguousarray(np.stack([1 / sv[:, 1], 1 / sv[:, 0]], -1))
        bbox = np.ascontiguousarray(np.concatenate([seg.min(1), seg.max(1)], -1))
        a = np.ascontiguousarray(np.einsum("kij,kj->ki", Minv, seg[:, 0]))
        b = np.ascontiguousarray(np.einsum("kij,kj->ki", Minv, seg[:, 1]))
        pts = rng.uniform(-12, 12, (1500, 2))
        if trial % 3:
            pts = pts[np.lexsort((pts[:, 1], np.round(pts[:, 0])))]
        inside = rng.uniform(size=len(pts)) < 0.4
        cut = float(rng.choice([0.3, 1.0, 1e9]))
        cut_out = float(rng.choice([0.05, cut]))
        ref, got = np.empty(len(pts)), np.empty(len(pts))
        _psi_kernel_all(pts, inside, Minv, a, b, bbox, axes, cut, cut_out, ref)
        _psi_kernel(pts, inside, Minv, a, b, bbox, axes, cut, cut_out, got)
        assert np.array_equal(got, ref), trial


def test_clip_outside_changes_only_values_beyond_it() -> None:
    """augmented_level's clip_outside (the game's r-pass needs exact values only within a
    cell or two of the zero set outside the mean set): the same sign at every node, the
    same values inside the mean set and wherever |psi| is below the clip, the clip beyond.
    Catches a clip applied inside (it would move the pursuers' -pad region) or one that
    flips a sign."""
    grid = _grid(81)
    P = grid.points
    phi = np.linalg.norm(P - [0.3, -0.2], axis=-1) - 2.0
    segs = front_segments(grid, phi)
    full = augmented_level(grid, phi, segs, SIGMA, ALPHA, fill=3.0)
    clip = 0.25
    cut = augmented_level(grid, phi, segs, SIGMA, ALPHA, fill=3.0, clip_outside=clip)
    assert np.array_equal(np.sign(cut), np.sign(full))
    keep = (phi <= 0) | (full < clip)
    assert np.array_equal(cut[keep], full[keep])
    assert np.all(cut[~keep] == clip) and (~keep).sum() > 100
