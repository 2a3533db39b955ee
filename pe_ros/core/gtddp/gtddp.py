"""Game-theoretic continuous-time DDP: GT-DDP (chapter 7) and SGT-DDP (chapter 8).

One iteration of Algorithm 2 (Algorithm 3 when the game has noise and ``stochastic``):

1. linearise dynamics and costs along the nominal ``(x_bar, u_bar, v_bar)`` (eqs. 146, 153);
2. integrate the value-function ODEs (169) -- (170) when ``L_uv = 0`` -- backward from the
   terminal conditions (172) with classical RK4, the Q-terms (158) and, with noise, the extra
   terms of (197)-(198); the gains (162)-(165) are evaluated on the way;
3. forward pass: either the full nonlinear dynamics under
   ``u = u_bar + gamma l_u + L_u (x - x_bar)`` (``forward="nonlinear"``, default) or the
   linearised dynamics (146) under ``du = l_u + L_u dx`` followed by
   ``u = u_bar + gamma du`` (``forward="linearized"``, literally Algorithm 2);
4. roll the new open-loop controls out through the full dynamics; the result is the next
   nominal and its cost.

Discretisation. Controls are first-order holds on ``n_steps + 1`` nodes. Everything else
lives on the fine grid of ``2 n_steps + 1`` samples (nodes and midpoints) that RK4 needs;
nominal midpoint states come from cubic Hermite interpolation (fourth-order accurate), so
both sweeps are fourth-order in ``dt``. The cost is integrated with Simpson's rule on the
same samples.

Departures from the printed equations (see ``docs/gtddp.md``): ``2 V_xx F_x`` in ``Q_xx`` and
``2 L_u^T Q_ux`` etc. in ``-dV_xx/dt`` are used through their symmetric parts, which is all
a quadratic form sees and keeps ``V_xx`` symmetric.

Saddle points. ``Q_uu = L_uu`` must be positive definite and ``Q_vv = L_vv`` negative
definite along the nominal (eqs. 166-167), and ``V_xx`` must stay bounded on the horizon --
for linear-quadratic games this is exactly the absence of a finite escape (conjugate point)
of the game Riccati equation. Violations give ``status = "no_saddle_point"`` and no cost.

Receding horizon. Call :func:`solve_gtddp` at the current ``(x, t)`` with
``u_init, v_init = warm_start(previous_result, t, t + horizon, settings.n_steps)`` and apply
``result.policy(t, x)`` (eq. 161) until the next solve.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pe_ros.core.gtddp import gtddp_kernels as kernels
from pe_ros.core.gtddp.differential_game import DifferentialGame, FloatArray

_STATUSES = ("converged", "max_iterations", "diverged", "no_saddle_point")


@dataclass(frozen=True)
class GTDDPSettings:
    """Tuning of GT-DDP / SGT-DDP.

    ``gamma`` is the multiplier of Algorithm 2; convergence needs both the relative change
    of the cost below ``tolerance`` and the largest control update below
    ``control_tolerance * (1 + max |u|, |v|)``. ``hessian_bound_ratio`` times
    ``1 + |phi_xx| + (t_f - t0) |L_xx|`` bounds ``|V_xx|`` before declaring a finite escape.
    ``stochastic`` switches on the noise terms of eq. (198) for games with ``n_w > 0``.
    """

    n_steps: int = 500
    max_iterations: int = 50
    gamma: float = 0.8
    tolerance: float = 1e-6
    control_tolerance: float = 1e-5
    forward: str = "nonlinear"
    stochastic: bool = True
    hessian_bound_ratio: float = 1e6
    divergence_threshold: float = 1e10
    use_jit: bool = True

    def __post_init__(self) -> None:
        if self.n_steps < 2:
            raise ValueError("n_steps must be at least 2")
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError("gamma must lie in (0, 1]")
        if self.forward not in ("nonlinear", "linearized"):
            raise ValueError("forward must be 'nonlinear' or 'linearized'")


@dataclass(frozen=True)
class GTDDPResult:
    """Solution of one GT-DDP / SGT-DDP solve.

    Shapes (``N = n_steps``): ``t (N+1,)``, ``x (N+1, n_x)`` nominal (mean) states,
    ``u (N+1, n_u)``, ``v (N+1, n_v)`` node controls (first-order hold), gains of eq. (161)
    ``l_u (N+1, n_u)``, ``L_u (N+1, n_u, n_x)``, ``l_v``, ``L_v`` from the backward pass about
    the returned nominal, and ``V (N+1,)``, ``V_x``, ``V_xx`` of eq. (169)/(197).
    ``cost_history[k]`` is the cost of the nominal after ``k`` updates.
    """

    t: FloatArray
    x: FloatArray
    u: FloatArray
    v: FloatArray
    l_u: FloatArray
    L_u: FloatArray
    l_v: FloatArray
    L_v: FloatArray
    V: FloatArray
    V_x: FloatArray
    V_xx: FloatArray
    cost: float
    cost_history: FloatArray
    status: str
    message: str
    iterations: int
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status in ("converged", "max_iterations")

    def policy(self, t: float, x: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Feedback law (161) ``u = u*(t) + L_u(t)(x - x*(t))`` and likewise ``v``."""
        x = np.asarray(x, dtype=float)
        xs = _interp(self.t, self.x, t)
        dx = x - xs
        u = _interp(self.t, self.u, t) + _interp(self.t, self.L_u, t) @ dx
        v = _interp(self.t, self.v, t) + _interp(self.t, self.L_v, t) @ dx
        return u, v


def _interp(grid: FloatArray, values: FloatArray, t: float) -> FloatArray:
    k = int(np.clip(np.searchsorted(grid, t) - 1, 0, grid.size - 2))
    s = float(np.clip((t - grid[k]) / (grid[k + 1] - grid[k]), 0.0, 1.0))
    return (1.0 - s) * values[k] + s * values[k + 1]


def warm_start(
    previous: GTDDPResult, t0: float, t_f: float, n_steps: int
) -> tuple[FloatArray, FloatArray]:
    """Controls of ``previous`` resampled on a new horizon (held constant past its end)."""
    t = np.linspace(t0, t_f, n_steps + 1)
    tt = np.clip(t, previous.t[0], previous.t[-1])
    u = np.stack([np.interp(tt, previous.t, c) for c in previous.u.T], axis=-1)
    v = np.stack([np.interp(tt, previous.t, c) for c in previous.v.T], axis=-1)
    return u.reshape(n_steps + 1, previous.u.shape[1]), v.reshape(n_steps + 1, previous.v.shape[1])


def _initial_controls(value: ArrayLike | None, n_nodes: int, dim: int, name: str) -> FloatArray:
    if value is None:
        return np.zeros((n_nodes, dim))
    arr = np.asarray(value, dtype=float)
    if arr.ndim <= 1:
        return np.broadcast_to(arr.reshape(-1)[:dim] if arr.size else arr, (n_nodes, dim)).copy()
    if arr.shape != (n_nodes, dim):
        raise ValueError(f"{name} must have shape ({n_nodes}, {dim}) or ({dim},)")
    return arr.copy()


def _to_fine(nodes: FloatArray) -> FloatArray:
    fine = np.empty((2 * nodes.shape[0] - 1,) + nodes.shape[1:])
    fine[0::2] = nodes
    fine[1::2] = 0.5 * (nodes[:-1] + nodes[1:])
    return fine


def _inv(A: FloatArray) -> NDArray[np.floating[Any]]:
    """``np.linalg.inv`` of a stack ``(T, k, k)``; for ``k = 1`` the reciprocal, which is what
    LAPACK's LU solve returns for a 1 x 1 matrix (bit for bit) at a tenth of the cost."""
    if A.shape[-1] == 1:
        return 1.0 / A
    return np.linalg.inv(A)


def _eigvalsh(A: FloatArray) -> NDArray[np.floating[Any]]:
    """``np.linalg.eigvalsh`` of a symmetric stack ``(T, k, k)``; a 1 x 1 matrix is its own
    eigenvalue."""
    if A.shape[-1] == 1:
        return A[..., 0]
    return np.linalg.eigvalsh(A)


@dataclass(frozen=True)
class _Linearization:
    coeffs: tuple[FloatArray, ...]
    x_fine: FloatArray
    u_fine: FloatArray
    v_fine: FloatArray
    cost: float
    phi_x: FloatArray
    phi_xx: FloatArray
    phi: float
    has_uv: bool
    bound: float
    saddle_error: str


def _linearize(
    game: DifferentialGame,
    t: FloatArray,
    t_fine: FloatArray,
    x: FloatArray,
    u: FloatArray,
    v: FloatArray,
    stochastic: bool,
    ratio: float,
) -> _Linearization:
    """Coefficients of eqs. (158)/(198) on the fine grid, cost of the nominal (Simpson)."""
    dt = t[1] - t[0]
    f_nodes = game.dynamics(x, u, v, t)
    x_fine = np.empty((t_fine.size, x.shape[1]))
    x_fine[0::2] = x
    x_fine[1::2] = 0.5 * (x[:-1] + x[1:]) + dt / 8.0 * (f_nodes[:-1] - f_nodes[1:])
    u_fine, v_fine = _to_fine(u), _to_fine(v)
    Fx, Fu, Fv = game.dynamics_jacobians(x_fine, u_fine, v_fine, t_fine)
    d = game.running_cost_derivatives(x_fine, u_fine, v_fine, t_fine)
    phi = float(game.terminal_cost(x[-1], t[-1]))
    phi_x, phi_xx = game.terminal_cost_derivatives(x[-1], t[-1])
    L = np.broadcast_to(d.L, t_fine.shape)
    cost = phi + dt / 6.0 * float(np.sum(L[0:-1:2] + 4.0 * L[1::2] + L[2::2]))
    T, n, m, q = t_fine.size, game.n_x, game.n_u, game.n_v

    def full(a: Any, shape: tuple[int, ...]) -> FloatArray:
        # always a fresh writable C-ordered copy: the compiled sweeps are specialised on the
        # arrays' flags, so a read-only view here and a copy there would compile twice
        out = np.empty((T,) + shape)
        out[...] = a
        return out

    Quu, Qvv, Quv = full(d.L_uu, (m, m)), full(d.L_vv, (q, q)), full(d.L_uv, (m, q))
    saddle_error = ""
    if m and np.min(_eigvalsh(0.5 * (Quu + np.swapaxes(Quu, 1, 2)))) <= 0.0:
        saddle_error = "Q_uu = L_uu is not positive definite along the nominal (eq. 166)"
    if q and np.max(_eigvalsh(0.5 * (Qvv + np.swapaxes(Qvv, 1, 2)))) >= 0.0:
        saddle_error = "Q_vv = L_vv is not negative definite along the nominal (eq. 167)"
    Kvv: NDArray[np.floating[Any]]   # np.linalg.inv is typed floating, not float64
    if saddle_error or q == 0:
        Su_inv = _inv(Quu) if not saddle_error else np.zeros_like(Quu)
        Kuu, Kuv = -Su_inv, np.zeros((T, m, q))
        Kvv, Kvu = np.zeros((T, q, q)), np.zeros((T, q, m))
    else:
        Quu_inv, Qvv_inv = _inv(Quu), _inv(Qvv)
        Qvu = np.swapaxes(Quv, 1, 2)
        Su_inv = _inv(Quu - Quv @ Qvv_inv @ Qvu)
        Sv_inv = _inv(Qvv - Qvu @ Quu_inv @ Quv)
        Kuu, Kuv = -Su_inv, Su_inv @ Quv @ Qvv_inv
        Kvv, Kvu = -Sv_inv, Sv_inv @ Qvu @ Quu_inv
    w = game.n_w if stochastic else 0
    if w:
        G = full(game.diffusion(x_fine, t_fine), (n, w))
        Gx = full(game.diffusion_jacobian(x_fine, t_fine), (n, w, n))
    else:
        G, Gx = np.zeros((T, n, 0)), np.zeros((T, n, 0, n))
    Lxx = full(d.L_xx, (n, n))
    coeffs = (
        full(Fx, (n, n)), full(Fu, (n, m)), full(Fv, (n, q)), full(L, ()),
        full(d.L_x, (n,)), full(d.L_u, (m,)), full(d.L_v, (q,)), Lxx,
        full(d.L_ux, (m, n)), full(d.L_vx, (q, n)), Quu, Qvv, Quv,
        full(Kuu, (m, m)), full(Kuv, (m, q)), full(Kvv, (q, q)), full(Kvu, (q, m)), G, Gx,
    )  # fmt: skip
    phi_xx = np.asarray(phi_xx, dtype=float).reshape(n, n)
    scale = 1.0 + np.max(np.abs(phi_xx)) + (t[-1] - t[0]) * np.max(np.abs(Lxx))
    return _Linearization(
        coeffs=coeffs, x_fine=x_fine, u_fine=u_fine, v_fine=v_fine, cost=cost,
        phi_x=np.asarray(phi_x, dtype=float).reshape(n), phi_xx=0.5 * (phi_xx + phi_xx.T),
        phi=phi, has_uv=bool(np.any(Quv != 0.0)), bound=float(ratio * scale),
        saddle_error=saddle_error,
    )  # fmt: skip


class _Rollout:
    """Full-dynamics RK4 rollouts, compiled when the game offers :meth:`jit_dynamics`."""

    def __init__(self, game: DifferentialGame, use_jit: bool) -> None:
        jit = game.jit_dynamics() if use_jit else None
        # kernels._rollout itself, compiled (a numba dispatcher) or as plain Python
        self._kernel: Callable[..., Any]
        if jit is not None:
            self._f, self._params = jit
            self._kernel = kernels.rollout_jit
        else:

            def f(x: FloatArray, u: FloatArray, v: FloatArray, t: float, p: Any, out: FloatArray):
                out[:] = game.dynamics(x, u, v, t)

            self._f, self._params = f, np.zeros(0)
            self._kernel = kernels.rollout_python
        self.n_x, self.n_u, self.n_v = game.n_x, game.n_u, game.n_v

    def __call__(
        self, t_fine: FloatArray, x0: FloatArray, u_ref: FloatArray, v_ref: FloatArray,
        x_ref: FloatArray, gains: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
        gamma: float,
    ) -> tuple[FloatArray, FloatArray, FloatArray, bool]:  # fmt: skip
        n_nodes = (t_fine.size + 1) // 2
        x = np.empty((n_nodes, self.n_x))
        u = np.empty((n_nodes, self.n_u))
        v = np.empty((n_nodes, self.n_v))
        # overflow is expected when a rollout escapes; it is detected and reported as
        # status "diverged" instead of a floating-point warning
        with np.errstate(over="ignore", invalid="ignore"):
            ok = self._kernel(
                self._f, self._params, t_fine, x0, u_ref, v_ref, x_ref, *gains, gamma, x, u, v
            )
        return x, u, v, bool(ok)

    def open_loop(
        self, t_fine: FloatArray, x0: FloatArray, u: FloatArray, v: FloatArray
    ) -> tuple[FloatArray, bool]:
        T = t_fine.size
        zero = (
            np.zeros((T, self.n_u)), np.zeros((T, self.n_u, self.n_x)),
            np.zeros((T, self.n_v)), np.zeros((T, self.n_v, self.n_x)),
        )  # fmt: skip
        x_ref = np.zeros((T, self.n_x))
        x, _, _, ok = self(t_fine, x0, _to_fine(u), _to_fine(v), x_ref, zero, 0.0)
        return x, ok


def solve_gtddp(
    game: DifferentialGame,
    x0: ArrayLike,
    t0: float,
    t_f: float,
    *,
    u_init: ArrayLike | None = None,
    v_init: ArrayLike | None = None,
    settings: GTDDPSettings | None = None,
) -> GTDDPResult:
    """Run GT-DDP (Algorithm 2) or, for games with noise, SGT-DDP (Algorithm 3).

    ``x0 (n_x,)`` at time ``t0``; horizon ``[t0, t_f]`` split into ``settings.n_steps``
    steps. ``u_init``/``v_init`` are node controls ``(n_steps + 1, n_u)`` or constants
    ``(n_u,)`` (zeros if omitted). Returns a :class:`GTDDPResult`; its ``status`` is
    ``"converged"``, ``"max_iterations"``, ``"diverged"`` or ``"no_saddle_point"``.
    """
    start = time.perf_counter()
    s = settings if settings is not None else GTDDPSettings()
    N = s.n_steps
    t = np.linspace(t0, t_f, N + 1)
    t_fine = np.linspace(t0, t_f, 2 * N + 1)
    dt = t[1] - t[0]
    x0 = np.asarray(x0, dtype=float).reshape(game.n_x)
    u = _initial_controls(u_init, N + 1, game.n_u, "u_init")
    v = _initial_controls(v_init, N + 1, game.n_v, "v_init")
    n, m, q = game.n_x, game.n_u, game.n_v
    rollout = _Rollout(game, s.use_jit)
    timings = {"linearize_s": 0.0, "backward_s": 0.0, "forward_s": 0.0}

    x, ok = rollout.open_loop(t_fine, x0, u, v)
    V, Vx, Vxx = np.zeros(N + 1), np.zeros((N + 1, n)), np.zeros((N + 1, n, n))
    lu, Lu = np.zeros((N + 1, m)), np.zeros((N + 1, m, n))
    lv, Lv = np.zeros((N + 1, q)), np.zeros((N + 1, q, n))
    history: list[float] = []
    status, message, iterations = "max_iterations", "", 0
    step = np.inf
    while True:
        if not ok or not np.all(np.abs(x) < s.divergence_threshold):
            status, message = "diverged", "the rollout left the finite range"
            break
        tic = time.perf_counter()
        lin = _linearize(game, t, t_fine, x, u, v, s.stochastic, s.hessian_bound_ratio)
        timings["linearize_s"] += time.perf_counter() - tic
        if not np.isfinite(lin.cost) or abs(lin.cost) > s.divergence_threshold:
            status, message = "diverged", f"cost {lin.cost} is not finite or too large"
            break
        history.append(lin.cost)
        if lin.saddle_error:
            status, message = "no_saddle_point", lin.saddle_error
            break
        tic = time.perf_counter()
        escape = kernels.backward_rk4(
            lin.coeffs, dt, lin.phi, lin.phi_x, lin.phi_xx, lin.bound, lin.has_uv,
            V, Vx, Vxx, lu, Lu, lv, Lv,
        )  # fmt: skip
        timings["backward_s"] += time.perf_counter() - tic
        if escape >= 0:
            status = "no_saddle_point"
            message = (
                f"V_xx escaped (|V_xx| > {lin.bound:.3g}) at t = {t[escape]:.6g}: "
                "the game Riccati equation has a conjugate point on the horizon"
            )
            break
        if len(history) > 1:
            change = abs(history[-1] - history[-2]) / (1.0 + abs(history[-1]))
            scale = 1.0 + max(np.max(np.abs(u), initial=0.0), np.max(np.abs(v), initial=0.0))
            if change <= s.tolerance and step <= s.control_tolerance * scale:
                status, message = "converged", f"converged after {iterations} iterations"
                break
        if iterations >= s.max_iterations:
            status, message = "max_iterations", f"stopped after {iterations} iterations"
            break
        tic = time.perf_counter()
        u_new, v_new, ok = _forward(rollout, s, t_fine, x0, x, lin, u, v, lu, Lu, lv, Lv)
        if ok:
            x, ok = rollout.open_loop(t_fine, x0, u_new, v_new)
        timings["forward_s"] += time.perf_counter() - tic
        step = max(
            np.max(np.abs(u_new - u), initial=0.0), np.max(np.abs(v_new - v), initial=0.0)
        )
        u, v = u_new, v_new
        iterations += 1
    timings["total_s"] = time.perf_counter() - start
    timings["per_iteration_s"] = timings["total_s"] / max(iterations, 1)
    cost = history[-1] if (history and status in ("converged", "max_iterations")) else np.nan
    return GTDDPResult(
        t=t, x=x, u=u, v=v, l_u=lu, L_u=Lu, l_v=lv, L_v=Lv, V=V, V_x=Vx, V_xx=Vxx,
        cost=float(cost), cost_history=np.asarray(history), status=status,
        message=message, iterations=iterations, timings_s=timings,
    )  # fmt: skip


def _forward(
    rollout: _Rollout, s: GTDDPSettings, t_fine: FloatArray, x0: FloatArray, x: FloatArray,
    lin: _Linearization, u: FloatArray, v: FloatArray,
    lu: FloatArray, Lu: FloatArray, lv: FloatArray, Lv: FloatArray,
) -> tuple[FloatArray, FloatArray, bool]:  # fmt: skip
    """Forward pass of Algorithm 2: new node controls from the gains (161)."""
    gains = (_to_fine(lu), _to_fine(Lu), _to_fine(lv), _to_fine(Lv))
    if s.forward == "nonlinear":
        _, u_new, v_new, ok = rollout(
            t_fine, x0, lin.u_fine, lin.v_fine, lin.x_fine, gains, s.gamma
        )
        return u_new, v_new, ok
    Fx, Fu, Fv = lin.coeffs[:3]
    dx = np.empty_like(x)
    du, dv = np.empty_like(u), np.empty_like(v)
    kernels.linear_rollout(Fx, Fu, Fv, *gains, t_fine[2] - t_fine[0], dx, du, dv)
    return u + s.gamma * du, v + s.gamma * dv, bool(np.all(np.isfinite(dx)))
