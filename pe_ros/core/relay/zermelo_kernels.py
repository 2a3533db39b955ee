"""Compiled per-pair safeguarded Newton iteration for eq. (7) on a tabulated flow integral.

:func:`pe_ros.core.relay.zermelo.time_to_intercept_batch` calls :func:`newton_on_table` for
time-varying uniform flows. W(T) is the cubic Hermite interpolant of the table
(:class:`pe_ros.core.relay.zermelo.FlowIntegralTable`), its derivative the interpolated w. The
kernel is a numba ``njit`` function; the loops are explicit because each pair is a scalar
problem.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _hermite(C, h, K, T, k):  # pragma: no cover - compiled
    """Component k of W(T) and of w(t0 + T): Horner on the interval's cubic coefficients."""
    x = min(max(T, 0.0), K * h) / h
    i = min(int(x), K - 1)
    s = x - i
    c0 = C[i, k, 0]
    c1 = C[i, k, 1]
    c2 = C[i, k, 2]
    c3 = C[i, k, 3]
    return ((c3 * s + c2) * s + c1) * s + c0, ((3.0 * c3 * s + 2.0 * c2) * s + c1) / h


def hermite_coefficients(W: np.ndarray, w: np.ndarray, h: float) -> np.ndarray:
    """(K, d, 4) coefficients c of W = c0 + c1 s + c2 s^2 + c3 s^3, s in [0, 1] per interval."""
    W0, W1, m0, m1 = W[:-1], W[1:], h * w[:-1], h * w[1:]
    return np.ascontiguousarray(np.stack(
        [W0, m0, 3 * (W1 - W0) - 2 * m0 - m1, 2 * (W0 - W1) + m0 + m1], axis=-1))


def _newton_on_table(Y, u, C, h, w_bar, T0, xtol, max_iter):  # pragma: no cover - compiled
    """Roots of g(T) = u T - |Y - W(T)| (eq. 7) for every pair.

    Y: (p, d) target minus pursuer, d in {2, 3}; u: (p,) max speeds; C (K, d, 4): the
    table of W with node spacing h as :func:`hermite_coefficients`; T0: (p,) initial
    guesses. Returns T (p,), U = (Y - W(T)) / T (p, d) (eq. 20), the largest iteration
    count, the largest residual |g(T)| and the largest T at which the table was read (a
    table longer than that gives the same results bit for bit: pair_pruning.py).
    """
    p, d = Y.shape
    K = C.shape[0]
    T_out = np.empty(p)
    U_out = np.zeros((p, d))
    its = np.zeros(p, dtype=np.int64)
    ress = np.zeros(p)
    reach = np.zeros(p)
    for q in prange(p):
        y0 = Y[q, 0]
        y1 = Y[q, 1]
        y2 = Y[q, 2] if d == 3 else 0.0
        r = np.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
        if r == 0.0:
            T_out[q] = 0.0
            continue
        uq = u[q]
        lo = r / (uq + w_bar)
        hi = r / (uq - w_bar)
        T = min(max(T0[q], lo), hi)
        far = T
        # one average-wind step: solve |Y - wa T| = u T with wa = W(T0) / T0 (exact if w const)
        A0, _ = _hermite(C, h, K, T, 0)
        A1, _ = _hermite(C, h, K, T, 1)
        A2, _ = _hermite(C, h, K, T, 2) if d == 3 else (0.0, 0.0)
        a0, a1, a2 = A0 / T, A1 / T, A2 / T
        b = 2.0 * (y0 * a0 + y1 * a1 + y2 * a2)
        den = b + np.sqrt(b * b + 4.0 * (uq * uq - a0 * a0 - a1 * a1 - a2 * a2) * r * r)
        if den > 0.0:
            T = min(max(2.0 * r * r / den, lo), hi)
        tol = xtol * (uq - w_bar)
        it = 0
        while True:
            far = max(far, T)
            W0, w0 = _hermite(C, h, K, T, 0)
            W1, w1 = _hermite(C, h, K, T, 1)
            W2, w2 = _hermite(C, h, K, T, 2) if d == 3 else (0.0, 0.0)
            z0 = y0 - W0
            z1 = y1 - W1
            z2 = y2 - W2
            z = np.sqrt(z0 * z0 + z1 * z1 + z2 * z2)
            g = uq * T - z
            # |g| / (u - w_bar) bounds the distance to the root since g' >= u - w_bar
            if abs(g) <= tol * (1.0 + T) or it >= max_iter:
                break
            it += 1
            if g < 0.0:
                lo = T
            else:
                hi = T
            gp = uq + ((z0 * w0 + z1 * w1 + z2 * w2) / z if z > 0.0 else 0.0)
            Tn = T - g / gp
            if not (lo < Tn < hi):
                Tn = 0.5 * (lo + hi)
            if Tn == T:
                break
            T = Tn
        ress[q] = abs(g)
        reach[q] = far
        its[q] = it
        T_out[q] = T
        U_out[q, 0] = z0 / T
        U_out[q, 1] = z1 / T
        if d == 3:
            U_out[q, 2] = z2 / T
    return T_out, U_out, its.max(), ress.max(), reach.max()


_serial = njit(cache=True)(_newton_on_table)
_parallel = njit(cache=True, parallel=True)(_newton_on_table)
#: below this many pairs thread start-up costs more than it saves
PARALLEL_PAIRS = 20_000


def newton_on_table(Y, u, C, h, w_bar, T0, xtol, max_iter):  # type: ignore[no-untyped-def]
    """See :func:`_newton_on_table`; runs the pairs in parallel threads for large batches."""
    kernel = _parallel if len(Y) >= PARALLEL_PAIRS else _serial
    return kernel(Y, u, C, h, w_bar, T0, xtol, max_iter)
