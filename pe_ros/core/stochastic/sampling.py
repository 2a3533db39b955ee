"""Monte Carlo of eqs. (125)/(127): Euler-Maruyama samples and Clopper-Pearson intervals.

dX = (u + F(X, t)) dt + G(X, t) dw is stepped by Euler-Maruyama,

    X_{k+1} = X_k + (u(t_k, X_k) + F(X_k, t_k)) h + G(X_k, t_k) dW_k,   dW_k ~ N(0, h I_m),

for N independent trajectories at once (numpy, vectorised over N; one generator
``numpy.random.default_rng(seed)``, so a seed fixes every sample). Strong order 1/2, weak
order 1: means and covariances carry an O(h) bias, so the tests pick h small against the
sampling error they resolve. benchmarks/stochastic_sampling.py times 10^5 trajectories of
section 6.4's flow to t = 2 (numpy was fast enough: no compiled kernel).

* :func:`euler_maruyama_step` - one step for given increments (the fleet simulator uses it
  with one noise stream per vehicle).
* :func:`euler_maruyama` - N trajectories from t0 to t_final: :class:`SampleResult`.
* :func:`affine_exact` - N trajectories of an affine drift with constant G and a constant
  control by the exact Gaussian transition (no step error: any step size is exact at the
  sample times), the fast sampler of section 6.4's flow (138).
* :func:`clopper_pearson` - the exact binomial confidence interval of a share k / n.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import linalg, stats

from ..flow.flow_field import FlowField
from ..flow.flow_models import AffineFlow
from ..flow.stochastic_flow import ConstantDiffusion, StochasticFlow

#: trajectories integrated together (see :func:`euler_maruyama`); fixed, part of the seed's
#: meaning
CHUNK = 16384

#: a control: constant ``(d,)`` or ``(N, d)``, or ``u(t, X)`` with X ``(N, d)`` -> ``(N, d)``
#: or ``(d,)``
SampleControl = ArrayLike | Callable[[float, NDArray[np.float64]], ArrayLike]


def euler_maruyama_step(flow: FlowField, x: NDArray[np.float64], u: ArrayLike, t: float,
                        h: float, dw: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """X + (u + F(X, t)) h + G(X, t) dw for points ``x`` ``(N, d)`` and increments ``dw``
    ``(N, m)`` (already scaled: dw ~ N(0, h I)). A deterministic flow (or ``dw`` None)
    gives the explicit Euler step."""
    out = np.asarray(flow.velocity(x, t), dtype=float)   # a fresh array: updated in place
    out += u
    out *= h
    out += x
    if dw is None or not isinstance(flow, StochasticFlow):
        return out
    g = flow.diffusion
    if isinstance(g, ConstantDiffusion):
        return out + dw @ g.B.T
    return out + np.einsum("nij,nj->ni", g.matrix(x, t), dw)


@dataclass(frozen=True)
class SampleResult:
    """N sampled trajectories of eq. (125).

    ``terminal``: ``(N, d)`` states at ``t_final``; ``paths``: ``(K, N, d)`` states at
    ``times`` (every ``stride``-th step and the last) or None; ``dt`` the step used
    (t_final - t0 divided into ``steps`` equal steps); ``seed`` the generator's seed.
    """

    terminal: NDArray[np.float64]
    times: NDArray[np.float64]
    paths: NDArray[np.float64] | None
    dt: float
    steps: int
    seed: int


def _start(name: str, d: int, x0: ArrayLike, n_paths: int, dt: float, t0: float,
           t_final: float) -> tuple[NDArray[np.float64], int, float]:
    """Validated ``(x (N, d), steps, h)`` of a sampler run (ValueError naming ``name``)."""
    n = int(n_paths)
    if n < 1:
        raise ValueError(f"{name}: n_paths must be >= 1, got {n_paths!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"{name}: dt must be > 0, got {dt!r}")
    span = float(t_final) - float(t0)
    if not (np.isfinite(span) and span >= 0):
        raise ValueError(f"{name}: need t_final >= t0, got {t0!r} .. {t_final!r}")
    x = np.array(np.broadcast_to(np.asarray(x0, dtype=float), (n, d)))
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name}: x0 is not finite")
    steps = int(np.ceil(span / dt - 1e-9)) if span > 0 else 0
    return x, steps, (span / steps if steps else 0.0)


def _run(x: NDArray[np.float64], steps: int, h: float, t0: float, stride: int, seed: int,
         width: int, step: Callable[..., NDArray[np.float64]]) -> SampleResult:
    """Advance ``x`` in place by ``step(xc, t, z, s0, s1)`` (``z`` standard normals ``(rows,
    width)``, drawn before each step) and keep the paths every ``stride`` steps.

    Trajectories run in chunks of CHUNK (all steps of one chunk, then the next): the arrays
    stay in cache, ~1.3x faster than one (N, d) array at N = 10^5. CHUNK is fixed, so the
    seed and N fix every sample."""
    n, d = x.shape
    rng = np.random.default_rng(seed)
    keep = stride > 0
    marks = [k for k in range(1, steps + 1) if k % stride == 0 or k == steps] if keep else []
    times = t0 + h * np.array([0] + marks if keep else [steps], dtype=float)
    paths = np.empty((len(marks) + 1, n, d)) if keep else None
    for s0 in range(0, n, CHUNK):
        s1 = min(n, s0 + CHUNK)
        xc = x[s0:s1]
        z = np.empty((s1 - s0, width))
        if paths is not None:
            paths[0, s0:s1] = xc
        j = 1
        for k in range(steps):
            rng.standard_normal(out=z)
            xc = step(xc, t0 + k * h, z, s0, s1)
            if paths is not None and j < len(times) and k + 1 == marks[j - 1]:
                paths[j, s0:s1] = xc
                j += 1
        x[s0:s1] = xc
    return SampleResult(terminal=x, times=times, paths=paths, dt=h, steps=steps,
                        seed=int(seed))


def euler_maruyama(flow: StochasticFlow, x0: ArrayLike, control: SampleControl,
                   t_final: float, *, n_paths: int, dt: float, seed: int,
                   t0: float = 0.0, stride: int = 0) -> SampleResult:
    """``n_paths`` independent Euler-Maruyama trajectories of dX = (u + F) dt + G dw.

    ``x0`` is ``(d,)`` (all start there) or ``(n_paths, d)``; ``control`` a constant or a
    vectorised feedback ``u(t, X)`` acting row by row (it is called on chunks of rows);
    ``dt`` the largest step (the interval is split into ``ceil((t_final - t0) / dt)`` equal
    steps); ``stride > 0`` keeps the paths every ``stride`` steps (and at the end).
    """
    if not isinstance(flow, StochasticFlow):
        raise ValueError("euler_maruyama: the flow must be a StochasticFlow (drift + G)")
    d, m = flow.dimension, flow.noise_dimension
    x, steps, h = _start("euler_maruyama", d, x0, n_paths, dt, t0, t_final)
    n = x.shape[0]
    sqrt_h = np.sqrt(h)
    u_full: NDArray[np.float64] | None = None
    if not callable(control):
        u_const = np.asarray(control, dtype=float)
        if u_const.shape not in ((d,), (n, d)) or not np.all(np.isfinite(u_const)):
            raise ValueError(f"euler_maruyama: control must be ({d},) or ({n}, {d}) finite "
                             f"numbers, got shape {u_const.shape}")
        u_full = np.broadcast_to(u_const, (n, d))

    def step(xc: NDArray[np.float64], t: float, z: NDArray[np.float64], s0: int,
             s1: int) -> NDArray[np.float64]:
        uc = u_full[s0:s1] if u_full is not None else control(t, xc)  # type: ignore[operator]
        z *= sqrt_h
        return euler_maruyama_step(flow, xc, uc, t, h, z)

    return _run(x, steps, h, t0, stride, seed, m, step)


def affine_exact(flow: StochasticFlow, x0: ArrayLike, control: ArrayLike, t_final: float,
                 *, n_paths: int, dt: float, seed: int, t0: float = 0.0,
                 stride: int = 0) -> SampleResult:
    """``n_paths`` trajectories of dX = (A X + gamma + u) dt + B dw (an :class:`AffineFlow`
    drift, a :class:`ConstantDiffusion` B, a constant control u) by its exact transition:

        X_{k+1} = Phi X_k + Gamma (gamma + u) + L z_k,    z_k ~ N(0, I_d),

    Phi = e^{A h}, Gamma = int_0^h e^{A s} ds (one block exponential), L L' = Sigma(h) of
    eq. (132) (:func:`.moments.lyapunov_covariance`). The law of the samples at the step
    times is exact for any ``dt`` (Euler-Maruyama's is O(dt) off), so coarse steps lose
    nothing but path resolution. Same result type and arguments as :func:`euler_maruyama`;
    ValueError for another flow or a non-constant control."""
    from .moments import lyapunov_covariance

    if not (isinstance(flow, StochasticFlow) and isinstance(flow.drift, AffineFlow)
            and isinstance(flow.diffusion, ConstantDiffusion)):
        raise ValueError("affine_exact: needs an affine drift with a constant diffusion")
    d = flow.dimension
    x, steps, h = _start("affine_exact", d, x0, n_paths, dt, t0, t_final)
    if callable(control):
        raise ValueError("affine_exact: the control must be a constant vector (the "
                         "transition is exact for a constant u; use euler_maruyama)")
    u = np.asarray(control, dtype=float)
    if u.shape != (d,) or not np.all(np.isfinite(u)):
        raise ValueError(f"affine_exact: control must be ({d},) finite numbers, got "
                         f"shape {u.shape}")
    A = flow.drift.A
    E = linalg.expm(np.block([[A, np.eye(d)], [np.zeros((d, d)), np.zeros((d, d))]]) * h)
    phi_t, shift = E[:d, :d].T, E[:d, d:] @ (flow.drift.gamma + u)
    B = flow.diffusion.B
    S = lyapunov_covariance(A, B @ B.T, h)
    w, V = np.linalg.eigh(S)                    # L = V sqrt(w): S may be singular (G = 0)
    L_t = (V * np.sqrt(np.clip(w, 0.0, None))).T
    return _run(x, steps, h, t0, stride, seed, d,
                lambda xc, t, z, s0, s1: xc @ phi_t + shift + z @ L_t)


def clopper_pearson(k: int, n: int, level: float) -> tuple[float, float]:
    """The two-sided exact (Clopper-Pearson) ``level`` interval of a binomial share k / n:
    [B^-1((1 - level)/2; k, n - k + 1), B^-1((1 + level)/2; k + 1, n - k)]."""
    if int(n) != n or n < 1 or int(k) != k or not 0 <= k <= n:
        raise ValueError(f"clopper_pearson: need integers 0 <= k <= n, n >= 1; got {k}, {n}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"clopper_pearson: level must lie in (0, 1), got {level!r}")
    a = 0.5 * (1.0 - level)
    lo = 0.0 if k == 0 else float(stats.beta.ppf(a, k, n - k + 1))
    hi = 1.0 if k == n else float(stats.beta.ppf(1.0 - a, k + 1, n - k))
    return lo, hi
