"""The least value of ``max_j f_j(X)`` over smooth interpolants of grid fields, below the
grid scale: the kernel of the sub-cell capture test (:func:`.usable_set.usable_margin_subcell`).

The fields are read by the tensor-product Catmull-Rom interpolant (Keys' cubic
convolution, ``a = -1/2``): C1, exact for quadratics, so a front's curvature inside a cell
is kept (the multilinear interpolant flattens it to O(h^2 kappa)) and a descent meets no
kink on the grid lines. ``f_0 = phi_E``, ``f_i = r - phi_P^i``.

The minimum of a max of C1 functions is found by a trust-region sequential linear
programme: the model ``min_s max_j f_j + g_j . s`` over ``|s|_inf <= Delta`` is solved
exactly (a convex piecewise-linear function attains its minimum over a box at a vertex of
the arrangement of the box faces and the break planes ``(g_i - g_j) . s = f_j - f_i``; all
d-subsets of those planes are tried), a step is kept when the true maximum decreases, and
``Delta`` doubles on good agreement and shrinks fourfold on poor. Its limits are the
stationary points of the minimax: a vertex where d + 1 fronts meet (linear convergence
rate 0: the model is exact to first order there), a bisector of two fronts (the model is
flat along it, the trust region shrinks to the curvature's scale), or the minimum of one
field. The kernels work on a patch of the grid (shape ``(n_fields, nodes)``), so one
compiled signature serves any number of pursuers and dimensions 1-3.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from ..level_set.grid import cell_scratch, corner_weights, strides, weighted


def polish_patch(fields: NDArray[np.float64], shape: NDArray[np.int64],
                 lower: NDArray[np.float64], spacing: NDArray[np.float64], r: float,
                 node: NDArray[np.float64], offs: NDArray[np.float64], h: float
                 ) -> tuple[float, NDArray[np.float64]]:
    """Minimise ``max(f_0, r - f_1, ..., r - f_n)`` on a patch from a node's best point.

    ``fields``: ``(n + 1, prod(shape))`` C-order node values of the patch, evader first;
    ``shape``, ``lower``, ``spacing``: the patch grid; ``node`` (shape ``(d,)``): where to
    start, refined first to the best of ``node + offs`` (the h/4 sub-lattice) by the
    multilinear values; ``h``: the largest trust region. Returns the value and the point.
    """
    x = np.empty(len(shape))
    upper = lower + (shape - 1) * spacing
    # a writable copy: the offsets come read-only (the cached sub-lattice) or fresh, and
    # each flag combination would compile the kernel again
    offs = np.array(offs, dtype=float, order="C")
    v = _polish_from_node(fields, float(r), node, shape, lower, upper, spacing, offs,
                          float(h), x)
    return float(v), x


@nb.njit(cache=True, nogil=True)
def _axis_weights(x, lower, spacing, n, w, dw, ii):  # pragma: no cover - compiled
    """Catmull-Rom weights ``w`` and their x-derivatives ``dw`` on the 4 nodes ``ii``
    around ``x`` on one axis; a stencil node beyond the patch is the linear extrapolation
    ``2 v[0] - v[1]`` (so a boundary cell stays exact for lines)."""
    s = min(max((x - lower) / spacing, 0.0), n - 1.0)
    i0 = min(np.int64(np.floor(s)), n - 2)
    f = s - i0
    c0 = -0.5 * f ** 3 + f ** 2 - 0.5 * f
    c1 = 1.5 * f ** 3 - 2.5 * f ** 2 + 1.0
    c2 = -1.5 * f ** 3 + 2.0 * f ** 2 + 0.5 * f
    c3 = 0.5 * f ** 3 - 0.5 * f ** 2
    d0 = (-1.5 * f ** 2 + 2.0 * f - 0.5) / spacing
    d1 = (4.5 * f ** 2 - 5.0 * f) / spacing
    d2 = (-4.5 * f ** 2 + 4.0 * f + 0.5) / spacing
    d3 = (1.5 * f ** 2 - f) / spacing
    w[0], w[1], w[2], w[3] = c0, c1, c2, c3
    dw[0], dw[1], dw[2], dw[3] = d0, d1, d2, d3
    for j in range(4):
        ii[j] = i0 - 1 + j
    if ii[0] < 0:                      # ghost below: 2 v[0] - v[1]
        ii[0] = 0
        w[1] += 2.0 * w[0]
        w[2] -= w[0]
        dw[1] += 2.0 * dw[0]
        dw[2] -= dw[0]
        w[0] = 0.0
        dw[0] = 0.0
    if ii[3] > n - 1:                  # ghost above: 2 v[n-1] - v[n-2]
        ii[3] = n - 1
        w[2] += 2.0 * w[3]
        w[1] -= w[3]
        dw[2] += 2.0 * dw[3]
        dw[1] -= dw[3]
        w[3] = 0.0
        dw[3] = 0.0


@nb.njit(cache=True, nogil=True)
def _values_grads(F, r, x, shape, lower, spacing, stride, W, DW, II, fv,
                  gv):  # pragma: no cover - compiled
    """``fv[0] = F[0](x)``, ``fv[m] = r - F[m](x)`` on the Catmull-Rom interpolant and
    their gradients ``gv``. ``W``, ``DW``, ``II``: scratch of shape ``(d, 4)``."""
    d = len(shape)
    n = F.shape[0]
    for k in range(d):
        _axis_weights(x[k], lower[k], spacing[k], shape[k], W[k], DW[k], II[k])
    for m in range(n):
        fv[m] = 0.0
        for k in range(d):
            gv[m, k] = 0.0
    for code in range(4 ** d):
        rem = code
        flat = 0
        wprod = 1.0
        for k in range(d):
            j = rem % 4
            rem //= 4
            flat += II[k, j] * stride[k]
            wprod *= W[k, j]
        for m in range(n):
            fv[m] += wprod * F[m, flat]
        for k in range(d):
            rem = code
            g = 1.0
            for ax in range(d):
                j = rem % 4
                rem //= 4
                g *= DW[ax, j] if ax == k else W[ax, j]
            if g != 0.0:
                for m in range(n):
                    gv[m, k] += g * F[m, flat]
    for m in range(1, n):
        fv[m] = r - fv[m]
        for k in range(d):
            gv[m, k] = -gv[m, k]


@nb.njit(cache=True, nogil=True)
def value_at(F, r, x, shape, lower, spacing):  # pragma: no cover - compiled
    """``max(f_0, r - f_1, ..., r - f_n)`` at ``x`` on the patch's Catmull-Rom
    interpolants (:func:`_values_grads`, the function :func:`_polish` minimises)."""
    d = len(shape)
    n = F.shape[0]
    W = np.empty((d, 4))
    DW = np.empty((d, 4))
    II = np.empty((d, 4), np.int64)
    fv = np.empty(n)
    gv = np.empty((n, d))
    _values_grads(F, r, x, shape, lower, spacing, strides(shape), W, DW, II, fv, gv)
    return fv.max()


@nb.njit(cache=True, nogil=True)
def _solve_small(A, b, d, out):  # pragma: no cover - compiled
    """Solve the d x d system ``A out = b`` by Gaussian elimination with partial
    pivoting; False if (nearly) singular."""
    M = np.empty((d, d + 1))
    for i in range(d):
        for j in range(d):
            M[i, j] = A[i, j]
        M[i, d] = b[i]
    for col in range(d):
        piv = col
        for i in range(col + 1, d):
            if abs(M[i, col]) > abs(M[piv, col]):
                piv = i
        if abs(M[piv, col]) < 1e-14:
            return False
        if piv != col:
            for j in range(d + 1):
                M[col, j], M[piv, j] = M[piv, j], M[col, j]
        for i in range(col + 1, d):
            fac = M[i, col] / M[col, col]
            for j in range(col, d + 1):
                M[i, j] -= fac * M[col, j]
    for i in range(d - 1, -1, -1):
        acc = M[i, d]
        for j in range(i + 1, d):
            acc -= M[i, j] * out[j]
        out[i] = acc / M[i, i]
    return True


@nb.njit(cache=True, nogil=True)
def _lp_step(fv, gv, act, n_act, delta, d, s_out):  # pragma: no cover - compiled
    """``min max_j fv[j] + gv[j] . s`` over ``|s|_inf <= delta`` (the ``act`` functions):
    every d-subset of the box faces and break planes is solved, the best feasible vertex
    kept (writes the step to ``s_out``, returns the model's value there)."""
    n_pl = 2 * d + n_act * (n_act - 1) // 2
    P = np.zeros((n_pl, d))
    q = np.empty(n_pl)
    k = 0
    for a in range(d):
        P[k, a] = 1.0
        q[k] = delta
        P[k + 1, a] = 1.0
        q[k + 1] = -delta
        k += 2
    for a in range(n_act):
        for b in range(a + 1, n_act):
            i, j = act[a], act[b]
            for c in range(d):
                P[k, c] = gv[i, c] - gv[j, c]
            q[k] = fv[j] - fv[i]
            k += 1
    best = -np.inf                      # the model at s = 0
    for a in range(n_act):
        best = max(best, fv[act[a]])
    for c in range(d):
        s_out[c] = 0.0
    A = np.empty((d, d))
    bb = np.empty(d)
    s = np.empty(d)
    sel = np.arange(d)
    while True:
        for row in range(d):
            for c in range(d):
                A[row, c] = P[sel[row], c]
            bb[row] = q[sel[row]]
        if _solve_small(A, bb, d, s):
            ok = True
            for c in range(d):
                if abs(s[c]) > delta * (1.0 + 1e-12):
                    ok = False
            if ok:
                val = -np.inf
                for a in range(n_act):
                    m = act[a]
                    v = fv[m]
                    for c in range(d):
                        v += gv[m, c] * s[c]
                    val = max(val, v)
                if val < best:
                    best = val
                    for c in range(d):
                        s_out[c] = s[c]
        pos = d - 1                     # next d-subset in lexicographic order
        while pos >= 0 and sel[pos] == n_pl - d + pos:
            pos -= 1
        if pos < 0:
            break
        sel[pos] += 1
        for c in range(pos + 1, d):
            sel[c] = sel[c - 1] + 1
    return best


@nb.njit(cache=True, nogil=True)
def _polish(F, r, x, shape, lower, upper, spacing, h, max_iter):  # pragma: no cover
    """Trust-region SLP for ``min_X max_j f_j(X)`` from ``x`` (updated in place, kept in
    the patch); returns the value at the final ``x``."""
    d = len(shape)
    stride = strides(shape)
    W = np.empty((d, 4))
    DW = np.empty((d, 4))
    II = np.empty((d, 4), np.int64)
    n = F.shape[0]
    fv, fv2 = np.empty(n), np.empty(n)
    gv, gv2 = np.empty((n, d)), np.empty((n, d))
    act = np.empty(n, np.int64)
    s = np.empty(d)
    xn = np.empty(d)
    _values_grads(F, r, x, shape, lower, spacing, stride, W, DW, II, fv, gv)
    F_x = fv.max()
    delta = 0.25 * h
    for _ in range(max_iter):
        gmax = 0.0
        for m in range(n):
            gmax = max(gmax, np.sqrt(np.sum(gv[m] ** 2)))
        # a function below the model's floor everywhere in the box cannot be active
        n_act = 0
        for m in range(n):
            reach = np.sqrt(d) * delta
            if fv[m] + reach * np.sqrt(np.sum(gv[m] ** 2)) >= F_x - reach * gmax:
                act[n_act] = m
                n_act += 1
        pred = _lp_step(fv, gv, act, n_act, delta, d, s)
        if F_x - pred <= 1e-15 * (1.0 + abs(F_x)):
            break
        for c in range(d):
            xn[c] = min(max(x[c] + s[c], lower[c]), upper[c])
        _values_grads(F, r, xn, shape, lower, spacing, stride, W, DW, II, fv2, gv2)
        F_new = fv2.max()
        rho = (F_x - F_new) / (F_x - pred)
        if rho > 0.0:
            x[:] = xn
            fv[:] = fv2
            gv[:, :] = gv2
            F_x = F_new
        if rho > 0.75:
            delta = min(2.0 * delta, h)
        elif rho < 0.25:
            delta *= 0.25
        if delta < 1e-9 * h:
            break
    return F_x


@nb.njit(cache=True, nogil=True)
def _polish_from_node(F, r, node, shape, lower, upper, spacing, offs, h,
                      x_out):  # pragma: no cover - compiled
    """Best multilinear point of ``node + offs`` inside the patch, then :func:`_polish`
    from it; the value, the point in ``x_out``."""
    d = len(shape)
    stride = strides(shape)
    i0, f, w, idx = cell_scratch(d)
    x = np.empty(d)
    best = np.inf
    for q in range(offs.shape[0]):
        inside = True
        for k in range(d):
            x[k] = node[k] + offs[q, k]
            if not (x[k] >= lower[k] - 1e-12 and x[k] <= upper[k] + 1e-12):
                inside = False
        if not inside:
            continue
        corner_weights(x, shape, lower, spacing, stride, i0, f, w, idx)
        v = weighted(F[0], w, idx)
        for m in range(1, F.shape[0]):
            v = max(v, r - weighted(F[m], w, idx))
        if v < best:
            best = v
            x_out[:] = x
    return _polish(F, r, x_out, shape, lower, upper, spacing, h, 200)
