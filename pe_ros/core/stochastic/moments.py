"""The moment expansion of chapter 6 (eqs. 129-135) and the confidence ellipse.

Write X = X_bar + xi (eq. 129). The mean follows the deterministic flow,
dX_bar/dt = F(X_bar, t) + u (eqs. 130, 134), and the linearised fluctuation
d xi = D(X_bar) xi dt + G(X_bar) dw (eq. 131), D = dF/dX, is Gaussian with covariance

    dS/dt = D S + S D' + G G',   S(t0) = 0            (eqs. 132, 135).

For an affine drift with a constant G this is exact: X(t) ~ N(X_bar(t), S(t)). Otherwise it
is the first-order (linear-noise) approximation; the tests measure how far it is off.

* :func:`covariance_rate` - the right-hand side of eq. (132).
* :func:`propagate_moments` - X_bar and S together along given times (scipy ``solve_ivp``,
  DOP853 at rtol 1e-10, atol 1e-12, evaluated exactly at the requested times).
* :func:`lyapunov_covariance` - the closed form S(t) = int_0^t e^{Ds} G G' e^{D's} ds for a
  constant D (Van Loan's block exponential): the independent reference for the ODE.
* :func:`chi2_radius` - alpha with P(chi2_d <= alpha) = confidence (5.991 for 95 % in 2D).
* :func:`mahalanobis_squared`, :func:`ellipse_support`, :func:`ellipse_points` - the
  confidence ellipse {Y : (Y - X)' S^-1 (Y - X) <= alpha} of Def. 6.3: membership, its
  support function sqrt(alpha l' S l), and its boundary.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import linalg, stats
from scipy.integrate import solve_ivp

from ..flow.stochastic_flow import StochasticFlow

#: a control: a constant vector (d,) or u(t, x_mean) -> (d,)
Control = ArrayLike | Callable[[float, NDArray[np.float64]], ArrayLike]


def covariance_rate(D: ArrayLike, S: ArrayLike, GGt: ArrayLike) -> NDArray[np.float64]:
    """dS/dt = D S + S D' + G G' (eq. 132); broadcasts over leading axes of ``(..., d, d)``."""
    D_, S_ = np.asarray(D, dtype=float), np.asarray(S, dtype=float)
    DS = D_ @ S_
    return DS + np.swapaxes(DS, -1, -2) + np.asarray(GGt, dtype=float)


@dataclass(frozen=True)
class MomentTrajectory:
    """Mean and covariance of eqs. (130)-(132) at ``times``.

    ``times``: ``(N,)`` [s]; ``mean``: ``(N, d)`` [m]; ``cov``: ``(N, d, d)`` [m^2],
    symmetric positive semi-definite (symmetrised after integration).
    """

    times: NDArray[np.float64]
    mean: NDArray[np.float64]
    cov: NDArray[np.float64]
    success: bool = True
    message: str = ""


def _control_function(control: Control, d: int) -> Callable[[float, NDArray[np.float64]],
                                                            NDArray[np.float64]]:
    if callable(control):
        fn = control

        def call(t: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
            u = np.asarray(fn(t, x), dtype=float)
            if u.shape != (d,):
                raise ValueError(f"control: u(t, x) must return shape ({d},), got {u.shape}")
            return u

        return call
    u0 = np.asarray(control, dtype=float)
    if u0.shape != (d,) or not np.all(np.isfinite(u0)):
        raise ValueError(f"control: a constant control must be {d} finite numbers, got "
                         f"shape {u0.shape}")
    return lambda t, x: u0


def propagate_moments(flow: StochasticFlow, x0: ArrayLike, control: Control,
                      times: ArrayLike, *, t0: float = 0.0) -> MomentTrajectory:
    """Mean X_bar and covariance S of eqs. (130)-(132) from X_bar(t0) = x0, S(t0) = 0.

    ``control`` is a constant ``(d,)`` or a callable ``u(t, x_mean) -> (d,)`` (an open-loop
    or mean-feedback control); ``times`` are non-decreasing and >= ``t0``. Mean and
    covariance are integrated together by DOP853 (rtol 1e-10, atol 1e-12) with dense
    evaluation at ``times``.
    """
    d = flow.dimension
    x = np.asarray(x0, dtype=float)
    if x.shape != (d,) or not np.all(np.isfinite(x)):
        raise ValueError(f"propagate_moments: x0 must be {d} finite numbers, got {x.shape}")
    ts = np.atleast_1d(np.asarray(times, dtype=float))
    if ts.ndim != 1 or ts.size == 0 or not np.all(np.isfinite(ts)):
        raise ValueError("propagate_moments: times must be a non-empty 1D array of numbers")
    if np.any(np.diff(ts) < 0) or ts[0] < t0:
        raise ValueError("propagate_moments: times must be non-decreasing and >= t0")
    u = _control_function(control, d)
    G = flow.diffusion

    def rhs(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
        m, S = y[:d], y[d:].reshape(d, d)
        dm = flow.velocity(m, t) + u(t, m)
        dS = covariance_rate(flow.jacobian(m, t), S, G.covariance_rate(m, t))
        return np.concatenate([dm, dS.ravel()])

    y0 = np.concatenate([x, np.zeros(d * d)])
    if ts[-1] == t0:
        return MomentTrajectory(ts, np.tile(x, (ts.size, 1)), np.zeros((ts.size, d, d)))
    sol = solve_ivp(rhs, (t0, float(ts[-1])), y0, method="DOP853", t_eval=ts,
                    rtol=1e-10, atol=1e-12)
    mean = sol.y[:d].T.copy()
    cov = sol.y[d:].T.reshape(-1, d, d)
    cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))
    if not sol.success:
        n = mean.shape[0]
        pad = ts.size - n
        mean = np.vstack([mean, np.full((pad, d), np.nan)])
        cov = np.concatenate([cov, np.full((pad, d, d), np.nan)])
    return MomentTrajectory(ts, mean, cov, bool(sol.success), str(sol.message))


def lyapunov_covariance(D: ArrayLike, GGt: ArrayLike, t: float | ArrayLike
                        ) -> NDArray[np.float64]:
    """S(t) = int_0^t e^{D s} G G' e^{D' s} ds: eq. (132) solved in closed form, constant D.

    Van Loan (1978): exp([[-D, GG'], [0, D']] t) = [[., F12], [0, F22]] with
    F22 = e^{D' t} and S(t) = F22' F12. ``t`` a number gives ``(d, d)``; an array of
    times gives ``(n, d, d)``.
    """
    D_ = np.asarray(D, dtype=float)
    Q = np.asarray(GGt, dtype=float)
    d = D_.shape[0]
    if D_.shape != (d, d) or Q.shape != (d, d):
        raise ValueError(f"lyapunov_covariance: D and GG' must be square of one size, got "
                         f"{D_.shape} and {Q.shape}")
    M = np.block([[-D_, Q], [np.zeros((d, d)), D_.T]])
    ts = np.asarray(t, dtype=float)
    out = np.empty(ts.shape + (d, d))
    for idx in np.ndindex(ts.shape):
        E = linalg.expm(M * ts[idx])
        S = E[d:, d:].T @ E[:d, d:]
        out[idx] = 0.5 * (S + S.T)
    return out


def chi2_radius(confidence: float, dim: int) -> float:
    """alpha with P(chi2_dim <= alpha) = confidence: the squared Mahalanobis radius of the
    confidence ellipse (Def. 6.3; 5.991 for 0.95 in 2D). ValueError outside (0, 1)."""
    c = float(confidence)
    if not 0.0 < c < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")
    if int(dim) != dim or dim < 1:
        raise ValueError(f"dimension must be a positive integer, got {dim!r}")
    return float(stats.chi2.ppf(c, int(dim)))


def mahalanobis_squared(S: ArrayLike, offsets: ArrayLike) -> NDArray[np.float64]:
    """(Y - X)' S^-1 (Y - X) for ``offsets`` Y - X of shape ``(..., d)``; S ``(d, d)``
    positive definite. A point is in the confidence ellipse when this is <= alpha."""
    S_ = np.asarray(S, dtype=float)
    off = np.asarray(offsets, dtype=float)
    c = linalg.cho_factor(S_)
    flat = off.reshape(-1, S_.shape[0])
    sol = linalg.cho_solve(c, flat.T).T
    return np.sum(flat * sol, axis=-1).reshape(off.shape[:-1])


def ellipse_support(S: ArrayLike, L: ArrayLike, alpha: float) -> NDArray[np.float64]:
    """sqrt(alpha l' S l) for each direction l (rows of ``L``, shape ``(n, d)`` or ``(d,)``):
    the support function h(l) = max {l'(Y - X) : (Y - X)' S^-1 (Y - X) <= alpha} of the
    confidence ellipse (valid for singular S too, e.g. S(0) = 0). ``S`` may be
    ``(..., d, d)``; the result is ``(..., n)`` (or ``(...)`` for one direction)."""
    S_ = np.asarray(S, dtype=float)
    L_ = np.asarray(L, dtype=float)
    if L_.ndim not in (1, 2) or L_.shape[-1] != S_.shape[-1]:
        raise ValueError(f"ellipse_support: directions must be (n, {S_.shape[-1]}), got "
                         f"{L_.shape}")
    L2 = np.atleast_2d(L_)
    q = np.einsum("ni,...ij,nj->...n", L2, S_, L2)
    h = np.sqrt(alpha * np.clip(q, 0.0, None))
    return h[..., 0] if L_.ndim == 1 else h


def ellipse_points(S: ArrayLike, alpha: float, n: int = 64, *,
                   center: ArrayLike | None = None) -> NDArray[np.float64]:
    """``n`` points on the boundary of {Y : (Y - X)' S^-1 (Y - X) = alpha}, 2D, shape
    ``(n, 2)``, counter-clockwise, the first on the major axis.

    Y = X + R(A) [sqrt(alpha l1) cos th, sqrt(alpha l2) sin th]' with l1 >= l2 the
    eigenvalues of S, A the angle of the major eigenvector and R(A) = [[c, -s], [s, c]] a
    proper rotation. The text's g_P after Def. 6.3 has (x sin A + y cos A) in its second
    row, i.e. the matrix [[c, s], [s, c]], which is not a rotation (det = cos 2A) unless
    A = 0 mod pi/2: for any other A the set {g_P <= alpha} is not the chi-squared ellipse of
    S (tests/core/stochastic/test_moments.py shows it). We use the rotation.
    """
    S_ = np.asarray(S, dtype=float)
    if S_.shape != (2, 2) or not np.all(np.isfinite(S_)):
        raise ValueError(f"ellipse_points: S must be a finite 2x2 matrix, got {S_.shape}")
    lam, V = np.linalg.eigh(0.5 * (S_ + S_.T))
    lam = np.clip(lam[::-1], 0.0, None)      # l1 >= l2
    v = V[:, 1]
    A = np.arctan2(v[1], v[0])
    c, s = np.cos(A), np.sin(A)
    R = np.array([[c, -s], [s, c]])
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    local = np.stack([np.sqrt(alpha * lam[0]) * np.cos(th),
                      np.sqrt(alpha * lam[1]) * np.sin(th)], axis=-1)
    pts = local @ R.T
    if center is not None:
        pts = pts + np.asarray(center, dtype=float)
    return pts
