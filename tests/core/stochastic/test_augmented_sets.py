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
    augmented_level,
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
