"""Pursuit-evasion in a spatially affine flow: problem data, usable part, retrogressive paths.

Chapter 3 of the dissertation (sections 3.2-3.3, eqs. 33-79). In the reduced frame centred
on the pursuer the relative position ``x = x_E - x_P`` obeys (eq. 41)

    dx/dt = v_E v - v_P u + A x,        |u| = |v| = 1,

because the constant part ``gamma`` of the flow ``w(x) = A x + gamma`` (eq. 42) cancels.
Capture is ``|x| <= l``. This module holds the closed-form game of kind on the terminal circle
(eqs. 50-55) and the retrogressive path equations (RPE) shared by the barriers (eq. 60) and the
optimal trajectories of the game of degree (eqs. 72-79): both integrate

    dx/dtau = (v_P - v_E) nu / |nu| - A x,      dnu/dtau = A^T nu,

from a point ``l (cos s, sin s)`` of the circle with ``nu(0) = (cos s, sin s)``; only the
direction of ``nu`` enters, so the barrier costate ``nu`` and the value gradient ``V_x``
(which differ by the factor ``delta`` of eq. 77) give the same path. Along a game-of-degree
path the value (time to capture) is the retrograde time ``tau``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.linalg import expm

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class LinearGameProblem:
    """Data of the game (eqs. 33-43): flow ``w(x) = A x + gamma``, speeds and capture radius.

    ``A`` is the 2x2 flow Jacobian [1/s] (eq. 43), ``gamma`` the constant flow [m/s],
    ``v_P > v_E > 0`` the pursuer and evader speeds [m/s] and ``l > 0`` the capture radius [m].
    """

    A: NDArray[np.float64]
    gamma: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    v_P: float = 1.0
    v_E: float = 0.9
    l: float = 0.1  # noqa: E741 - the paper's symbol for the capture radius

    def __post_init__(self) -> None:
        A = np.array(self.A, dtype=float)
        gamma = np.array(self.gamma, dtype=float).reshape(-1)
        if A.shape != (2, 2):
            raise ValueError(f"A must be a 2x2 matrix, got shape {A.shape}")
        if not np.all(np.isfinite(A)):
            raise ValueError("A must be finite")
        if abs(np.linalg.det(A)) <= 1e-12 * max(1.0, float(np.abs(A).max()) ** 2):
            raise ValueError("A must be non-singular (det(A) = 0)")
        if gamma.shape != (2,) or not np.all(np.isfinite(gamma)):
            raise ValueError("gamma must be a finite 2-vector")
        for name in ("v_P", "v_E", "l"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite")
        if self.v_E <= 0.0:
            raise ValueError(f"v_E must be positive, got {self.v_E}")
        if self.v_E >= self.v_P:
            raise ValueError(f"need v_E < v_P (eq. 33-36 setup), got v_E={self.v_E}, "
                             f"v_P={self.v_P}")
        if self.l <= 0.0:
            raise ValueError(f"capture radius l must be positive, got {self.l}")
        A.setflags(write=False)
        gamma.setflags(write=False)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "gamma", gamma)

    @property
    def k(self) -> float:
        """Net closing speed ``v_P - v_E`` [m/s]."""
        return self.v_P - self.v_E

    def flow(self, x: ArrayLike) -> NDArray[np.float64]:
        """Inertial flow ``w(x) = A x + gamma`` (eq. 42) at positions of shape ``(..., 2)``."""
        p = np.asarray(x, dtype=float)
        return p @ self.A.T + self.gamma

    def rotated(self, angle: float) -> LinearGameProblem:
        """The same game seen in a frame rotated by ``angle``: ``A' = R A R^T``."""
        c, s = math.cos(angle), math.sin(angle)
        R = np.array([[c, -s], [s, c]])
        return LinearGameProblem(R @ self.A @ R.T, R @ self.gamma, self.v_P, self.v_E, self.l)


@dataclass(frozen=True)
class UsablePart:
    """Usable part of the terminal circle (eqs. 48-55, Prop. 3.1, Cor. 3.1).

    ``kind`` is ``"none"`` (no capture possible), ``"whole"`` (whole circle usable) or
    ``"arcs"`` (four BUP points ``bup = (s_1, s_2, s_3, s_4)`` in [0, 2 pi) and the two open
    usable arcs ``(s_2, s_3)`` and ``(s_4, s_1)``, counter-clockwise). ``sigma`` and ``zeta``
    follow eqs. (51) and (55); for ``sigma = 0``, ``zeta`` is ``+inf``, ``-inf`` or ``nan``
    by the sign of its numerator and ``theta`` is ``nan``.
    """

    sigma: float
    zeta: float
    theta: float
    kind: str
    bup: tuple[float, ...]
    arcs: tuple[tuple[float, float], ...]

    def is_usable(self, s: ArrayLike) -> NDArray[np.bool_]:
        """True where ``min_phi max_psi dr/dt < 0`` (eq. 48) at circle angle(s) ``s``."""
        ang = np.mod(np.asarray(s, dtype=float), TWO_PI)
        out = np.zeros(ang.shape, dtype=bool)
        if self.kind == "whole":
            return np.ones(ang.shape, dtype=bool)
        for a, b in self.arcs:
            out |= np.mod(ang - a, TWO_PI) < np.mod(b - a, TWO_PI)
        out &= ~np.isin(ang, self.bup)
        return out


def sigma_zeta_theta(problem: LinearGameProblem) -> tuple[float, float, float]:
    """``sigma`` (eq. 51), ``zeta`` (eq. 55) and ``theta`` (eq. 52, in (-pi, pi])."""
    (a1, b1), (a2, b2) = problem.A
    sigma = math.hypot(a1 - b2, b1 + a2)
    num = 2.0 * problem.k - problem.l * (a1 + b2)
    if sigma == 0.0:
        zeta = math.copysign(math.inf, num) if num != 0.0 else math.nan
        return 0.0, zeta, math.nan
    return sigma, num / (problem.l * sigma), math.atan2(a1 - b2, b1 + a2)


def min_max_rdot(problem: LinearGameProblem, s: ArrayLike) -> NDArray[np.float64]:
    """``min_phi max_psi dr/dt`` on the circle at angle ``s`` (eq. 49) [m/s]."""
    s = np.asarray(s, dtype=float)
    c = np.stack([np.cos(s), np.sin(s)], axis=-1)
    return -problem.k + problem.l * np.einsum("...i,ij,...j->...", c, problem.A, c)


def usable_part(problem: LinearGameProblem) -> UsablePart:
    """Usable part and its boundary from ``sin(theta + 2 s) < zeta`` (eqs. 51-55).

    ``s_1 = (asin zeta - theta) / 2`` and ``s_2 = (pi - asin zeta - theta) / 2`` (mod 2 pi),
    ``s_3 = s_1 + pi``, ``s_4 = s_2 + pi``: the labelling that reproduces section 3.4.
    ``zeta <= -1`` gives no usable part (at ``zeta = -1`` the circle is touched at two neutral
    points only); ``zeta >= 1`` the whole circle (Cor. 3.1, up to two neutral points at 1).
    """
    sigma, zeta, theta = sigma_zeta_theta(problem)
    if not (zeta > -1.0):  # also catches nan (sigma = 0 with neutral circle)
        return UsablePart(sigma, zeta, theta, "none", (), ())
    if zeta >= 1.0:
        return UsablePart(sigma, zeta, theta, "whole", (), ((0.0, TWO_PI),))
    a = math.asin(zeta)
    s1 = ((a - theta) / 2.0) % TWO_PI
    s2 = ((math.pi - a - theta) / 2.0) % TWO_PI
    s3 = (s1 + math.pi) % TWO_PI
    s4 = (s2 + math.pi) % TWO_PI
    # round-off can put an angle that is 0 on paper (case 4) just below 2 pi
    s1, s2, s3, s4 = (0.0 if TWO_PI - v < 1e-12 else v for v in (s1, s2, s3, s4))
    return UsablePart(sigma, zeta, theta, "arcs", (s1, s2, s3, s4), ((s2, s3), (s4, s1)))


def delta(problem: LinearGameProblem, s: ArrayLike) -> NDArray[np.float64]:
    """Scale of the terminal value gradient ``V_x = delta (cos s, sin s)`` (eqs. 76-77) [s/m].

    Positive exactly on the usable part; ``inf`` at the BUP.
    """
    with np.errstate(divide="ignore"):
        return 1.0 / -min_max_rdot(problem, s)


def optimal_headings(grad_V: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Optimal headings ``(phi*, psi*)`` [rad] from ``V_x`` (eq. 70; eq. 58 with ``nu``).

    Both players head along the value gradient, so ``phi* = psi* = atan2(V_y, V_x)``.
    """
    g = np.asarray(grad_V, dtype=float)
    phi = np.arctan2(g[..., 1], g[..., 0])
    return phi, phi.copy()


def optimal_hamiltonian(problem: LinearGameProblem, x: ArrayLike,
                        grad_V: ArrayLike) -> NDArray[np.float64]:
    """``H* = 1 + (v_E - v_P) mu + V_x . A x`` (eq. 71); zero along optimal play."""
    x = np.asarray(x, dtype=float)
    g = np.asarray(grad_V, dtype=float)
    return (1.0 - problem.k * np.linalg.norm(g, axis=-1)
            + np.einsum("...i,ij,...j->...", g, problem.A, x))


@dataclass(frozen=True)
class RetrogressivePaths:
    """Solutions of the RPE (eq. 60 / eqs. 72-75) on a common retrograde-time grid.

    ``tau`` has shape ``(n,)`` [s]; ``x`` and ``nu`` have shape ``(m, n, 2)`` for the ``m``
    start angles ``s`` [rad]; ``nu`` is the unit costate direction ``nu / |nu|``.
    """

    s: NDArray[np.float64]
    tau: NDArray[np.float64]
    x: NDArray[np.float64]
    nu: NDArray[np.float64]
    method: str


def _gauss_step_tables(A: NDArray[np.float64], k: float, h: float, order: int):
    """Matrices of one exponential-integrator step of length ``h`` (variation of constants)."""
    nodes, weights = np.polynomial.legendre.leggauss(order)
    xi = 0.5 * h * (nodes + 1.0)
    w = 0.5 * h * weights
    E = expm(-A * h)
    F = np.stack([expm(-A * (h - q)) for q in xi]) * (k * w)[:, None, None]
    G = np.stack([expm(A.T * q) for q in xi])
    return E, F, G, expm(A.T * h)


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def retrogressive_paths(problem: LinearGameProblem, s: ArrayLike, tau_max: float, *,
                        dtau: float = 0.01, method: str = "exponential",
                        order: int = 4, rtol: float = 1e-10) -> RetrogressivePaths:
    """Integrate the RPE from ``x(0) = l (cos s, sin s)``, ``nu(0) = (cos s, sin s)`` (eq. 61).

    ``method="exponential"`` uses the closed form (62) for ``nu`` and the exact
    variation-of-constants formula (63)-(64), evaluated step by step as
    ``x(tau + h) = e^{-A h} x(tau) + (v_P - v_E) int_0^h e^{-A (h - q)} nu(tau + q) dq``
    with Gauss-Legendre quadrature; stepping keeps it free of the overflow and cancellation
    of the one-shot formula when ``A`` has eigenvalues of both signs. (The printed eq. (65)
    merges ``e^{A xi} e^{A^T xi}`` into ``e^{(A + A^T) xi}``, valid only for normal ``A``.)
    ``method="radau"`` integrates eq. (60) with the stiff solver Radau, for cross-checks.
    """
    s = np.atleast_1d(np.asarray(s, dtype=float))
    n_steps = max(1, int(math.ceil(tau_max / dtau)))
    tau = np.linspace(0.0, tau_max, n_steps + 1)
    h = tau[1] - tau[0]
    A, k = problem.A, problem.k
    c = np.stack([np.cos(s), np.sin(s)], axis=-1)
    x = np.empty((s.size, tau.size, 2))
    nu = np.empty_like(x)
    x[:, 0], nu[:, 0] = problem.l * c, c
    if method == "exponential":
        E, F, G, EnuT = _gauss_step_tables(A, k, h, order)
        for j in range(n_steps):
            nq = _unit(np.einsum("qab,mb->mqa", G, nu[:, j]))
            x[:, j + 1] = x[:, j] @ E.T + np.einsum("qab,mqb->ma", F, nq)
            nu[:, j + 1] = _unit(nu[:, j] @ EnuT.T)
    elif method == "radau":
        def rhs(_t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
            n = y[2:] / math.hypot(y[2], y[3])
            return np.concatenate([k * n - A @ y[:2], A.T @ y[2:] - (n @ A.T @ n) * y[2:]])

        for i in range(s.size):
            sol = solve_ivp(rhs, (0.0, tau[-1]), np.concatenate([x[i, 0], c[i]]),
                            method="Radau", t_eval=tau, rtol=rtol, atol=rtol * problem.l)
            if not sol.success:
                raise RuntimeError(f"Radau failed on the RPE: {sol.message}")
            x[i], nu[i] = sol.y[:2].T, _unit(sol.y[2:].T)
    else:
        raise ValueError(f"unknown method {method!r}; use 'exponential' or 'radau'")
    return RetrogressivePaths(s, tau, x, nu, method)


def rpe_closed_form(problem: LinearGameProblem, s: float, tau: ArrayLike, *,
                    n_quad: int = 2001) -> NDArray[np.float64]:
    """``x(tau)`` from the one-shot closed form (63)-(64) by composite Simpson quadrature.

    Reference implementation for tests; accurate while ``e^{A tau}`` stays moderate. For
    normal ``A`` (``A A^T = A^T A``) it coincides with the printed eq. (65).
    """
    from scipy.integrate import simpson

    c = np.array([math.cos(s), math.sin(s)])
    out = []
    for t in np.atleast_1d(np.asarray(tau, dtype=float)):
        xi = np.linspace(0.0, t, n_quad)
        eA = expm(problem.A[None] * xi[:, None, None])
        nu = np.swapaxes(eA, 1, 2) @ c
        integrand = np.einsum("qab,qb->qa", eA, _unit(nu))
        integral = simpson(integrand, x=xi, axis=0) if t > 0 else np.zeros(2)
        out.append(expm(-problem.A * t) @ (problem.l * c + problem.k * integral))
    return np.array(out)


def boundary_curvature(problem: LinearGameProblem, s: float) -> float:
    """``(1/2) d^2 |x|^2 / dtau^2`` at ``tau = 0`` for the RPE leaving a BUP point ``s``.

    At a BUP ``d|x|^2/dtau = 0``; differentiating eq. (60) once more gives
    ``l^2 [ (c_perp . A c)^2 + c . A^2 c - (c . A c)^2 ]``: negative means the path enters the
    capture ball (discarded barrier), positive that it leaves into the state space.
    """
    c = np.array([math.cos(s), math.sin(s)])
    cp = np.array([-c[1], c[0]])
    A = problem.A
    return problem.l ** 2 * float((cp @ A @ c) ** 2 + c @ A @ A @ c - (c @ A @ c) ** 2)
