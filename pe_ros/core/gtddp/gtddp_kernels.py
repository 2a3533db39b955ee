"""Compiled sweeps of GT-DDP / SGT-DDP: backward RK4 of eqs. (169)/(197), forward rollouts.

All arrays live on the *fine* grid of ``2 N + 1`` samples: index ``2 k`` is the node
``t_k`` and ``2 k + 1`` the midpoint ``t_k + dt / 2``, which is exactly what classical RK4
needs. The functions are numba ``njit`` kernels (cached). Loops are explicit because the
matrices are tiny
(``n_x <= ~10``) and BLAS call overhead would dominate.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _workspace(n, m, q):  # pragma: no cover - compiled
    """Scratch arrays of :func:`_rhs`, allocated once per sweep instead of once per call
    (the allocations, not the arithmetic, dominated the sweep for small games)."""
    return (
        np.empty(n), np.empty(m), np.empty(q), np.empty((n, n)), np.empty((m, n)),
        np.empty((q, n)), np.empty((n, n)), np.empty(n), np.empty((n, n)), np.empty(m),
        np.empty((m, n)), np.empty(q), np.empty((q, n)), np.empty(m), np.empty((m, n)),
        np.empty(q),
    )


@njit(cache=True)
def _rhs(
    i, Vxx, Vx, c, out_dV, out_dVx, out_dVxx, lu, Lu, lv, Lv, has_uv, ws
):  # pragma: no cover - compiled
    """``-dV/dt, -dV_x/dt, -dV_xx/dt`` of eq. (169) (eq. 170 if ``not has_uv``) at fine ``i``.

    ``c`` is the tuple of coefficient arrays built by :func:`pe_ros.core.gtddp.gtddp`; the
    stochastic Q-terms of eq. (198) enter through ``G`` and ``G_x`` (zero-width if n_w = 0).
    Also writes the gains (162)-(165) into ``lu, Lu, lv, Lv``. ``ws`` is :func:`_workspace`.
    """
    Fx, Fu, Fv, L0, Lx, Lu_, Lv_, Lxx, Lux, Lvx, Quu, Qvv, Quv, Kuu, Kuv, Kvv, Kvu, G, Gx = c
    Qx, Qu, Qv, Qxx, Qux, Qvx, VF, VG, VGx = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6], \
        ws[7], ws[8]
    Quu_lu, Quu_Lu, Qvv_lv, Qvv_Lv, Quv_lv, Quv_Lv, Qvu_lu = ws[9], ws[10], ws[11], ws[12], \
        ws[13], ws[14], ws[15]
    n = Vx.shape[0]
    m = Fu.shape[2]
    q = Fv.shape[2]
    w = G.shape[2]
    # eq. (158) / (198): first-order Q-terms
    for a in range(n):
        s = Lx[i, a]
        for b in range(n):
            s += Fx[i, b, a] * Vx[b]
        Qx[a] = s
    for a in range(m):
        s = Lu_[i, a]
        for b in range(n):
            s += Fu[i, b, a] * Vx[b]
        Qu[a] = s
    for a in range(q):
        s = Lv_[i, a]
        for b in range(n):
            s += Fv[i, b, a] * Vx[b]
        Qv[a] = s
    # Q_xx = L_xx + V_xx F_x + F_x^T V_xx: the symmetric part of "2 V_xx F_x" in eq. (158)
    for a in range(n):
        for b in range(n):
            s = 0.0
            for k in range(n):
                s += Vxx[a, k] * Fx[i, k, b]
            VF[a, b] = s
    for a in range(n):
        for b in range(n):
            Qxx[a, b] = Lxx[i, a, b] + VF[a, b] + VF[b, a]
    for a in range(m):
        for b in range(n):
            s = Lux[i, a, b]
            for k in range(n):
                s += Fu[i, k, a] * Vxx[k, b]
            Qux[a, b] = s
    for a in range(q):
        for b in range(n):
            s = Lvx[i, a, b]
            for k in range(n):
                s += Fv[i, k, a] * Vxx[k, b]
            Qvx[a, b] = s
    # stochastic terms of eq. (198)
    trace_term = 0.0
    for j in range(w):
        # VG = V_xx G^(j)
        for a in range(n):
            s = 0.0
            for b in range(n):
                s += Vxx[a, b] * G[i, b, j]
            VG[a] = s
        for a in range(n):
            trace_term += G[i, a, j] * VG[a]
        for c_ in range(n):
            s = 0.0
            for b in range(n):
                s += VG[b] * Gx[i, b, j, c_]
            Qx[c_] += s
        # VGx = V_xx grad G^(j)
        for a in range(n):
            for b in range(n):
                s = 0.0
                for k in range(n):
                    s += Vxx[a, k] * Gx[i, k, j, b]
                VGx[a, b] = s
        for a in range(n):
            for b in range(n):
                s = 0.0
                for k in range(n):
                    s += Gx[i, k, j, a] * VGx[k, b]
                Qxx[a, b] += s
    # gains (162)-(165) with precomputed Schur-complement factors
    for a in range(m):
        s = 0.0
        for b in range(m):
            s += Kuu[i, a, b] * Qu[b]
        for b in range(q):
            s += Kuv[i, a, b] * Qv[b]
        lu[a] = s
        for c_ in range(n):
            s = 0.0
            for b in range(m):
                s += Kuu[i, a, b] * Qux[b, c_]
            for b in range(q):
                s += Kuv[i, a, b] * Qvx[b, c_]
            Lu[a, c_] = s
    for a in range(q):
        s = 0.0
        for b in range(q):
            s += Kvv[i, a, b] * Qv[b]
        for b in range(m):
            s += Kvu[i, a, b] * Qu[b]
        lv[a] = s
        for c_ in range(n):
            s = 0.0
            for b in range(q):
                s += Kvv[i, a, b] * Qvx[b, c_]
            for b in range(m):
                s += Kvu[i, a, b] * Qux[b, c_]
            Lv[a, c_] = s
    # products with Q_uu, Q_vv, Q_uv
    Quu_lu[:] = 0.0
    Quu_Lu[:, :] = 0.0
    for a in range(m):
        for b in range(m):
            Quu_lu[a] += Quu[i, a, b] * lu[b]
            for c_ in range(n):
                Quu_Lu[a, c_] += Quu[i, a, b] * Lu[b, c_]
    Qvv_lv[:] = 0.0
    Qvv_Lv[:, :] = 0.0
    for a in range(q):
        for b in range(q):
            Qvv_lv[a] += Qvv[i, a, b] * lv[b]
            for c_ in range(n):
                Qvv_Lv[a, c_] += Qvv[i, a, b] * Lv[b, c_]
    Quv_lv[:] = 0.0
    Quv_Lv[:, :] = 0.0
    Qvu_lu[:] = 0.0
    if has_uv:
        for a in range(m):
            for b in range(q):
                Quv_lv[a] += Quv[i, a, b] * lv[b]
                Qvu_lu[b] += Quv[i, a, b] * lu[a]
                for c_ in range(n):
                    Quv_Lv[a, c_] += Quv[i, a, b] * Lv[b, c_]
    # eq. (169), first line
    s = L0[i] + 0.5 * trace_term
    for a in range(m):
        s += lu[a] * Qu[a] + 0.5 * lu[a] * Quu_lu[a] + lu[a] * Quv_lv[a]
    for a in range(q):
        s += lv[a] * Qv[a] + 0.5 * lv[a] * Qvv_lv[a]
    out_dV[0] = s
    # eq. (169), second line
    for c_ in range(n):
        s = Qx[c_]
        for a in range(m):
            s += Lu[a, c_] * (Qu[a] + Quu_lu[a] + Quv_lv[a]) + Qux[a, c_] * lu[a]
        for a in range(q):
            s += Lv[a, c_] * (Qv[a] + Qvv_lv[a] + Qvu_lu[a]) + Qvx[a, c_] * lv[a]
        out_dVx[c_] = s
    # eq. (169), third line, with 2 L^T Q_ux written as its symmetric part
    for r in range(n):
        for c_ in range(r, n):
            s = Qxx[r, c_]
            for a in range(m):
                s += Lu[a, r] * Qux[a, c_] + Qux[a, r] * Lu[a, c_]
                s += Lu[a, r] * Quu_Lu[a, c_]
                s += Lu[a, r] * Quv_Lv[a, c_] + Quv_Lv[a, r] * Lu[a, c_]
            for a in range(q):
                s += Lv[a, r] * Qvx[a, c_] + Qvx[a, r] * Lv[a, c_]
                s += Lv[a, r] * Qvv_Lv[a, c_]
            out_dVxx[r, c_] = s
            out_dVxx[c_, r] = s


@njit(cache=True)
def _substeps(c, i, Lu, Lv, dt):  # pragma: no cover - compiled
    """RK4 substeps for one interval so that ``2 h |A_cl|_inf <= 1`` with the closed-loop
    ``A_cl = F_x + F_u L_u + F_v L_v``, whose doubled spectrum drives ``V_xx``."""
    Fx, Fu, Fv = c[0], c[1], c[2]
    n = Fx.shape[1]
    worst = 0.0
    for a in range(n):
        row = 0.0
        for b in range(n):
            s = Fx[i, a, b]
            for j in range(Fu.shape[2]):
                s += Fu[i, a, j] * Lu[j, b]
            for j in range(Fv.shape[2]):
                s += Fv[i, a, j] * Lv[j, b]
            row += abs(s)
        worst = max(worst, row)
    ratio = dt * 2.0 * worst / 1.0
    if not (ratio < 1e4):
        return 10000
    return max(1, int(np.ceil(ratio)))


@njit(cache=True)
def _lerp(a, i0, sig):  # pragma: no cover - compiled
    lo = min(int(np.floor(sig)), 1)
    s = sig - lo
    return (1.0 - s) * a[i0 + lo : i0 + lo + 1] + s * a[i0 + lo + 1 : i0 + lo + 2]


@njit(cache=True)
def _interp_c(c, i0, sig):  # pragma: no cover - compiled
    """Coefficients at fine position ``i0 + sig`` (``0 <= sig <= 2``) as length-1 arrays."""
    sig = min(max(sig, 0.0), 2.0)
    return (
        _lerp(c[0], i0, sig), _lerp(c[1], i0, sig), _lerp(c[2], i0, sig),
        _lerp(c[3], i0, sig), _lerp(c[4], i0, sig), _lerp(c[5], i0, sig),
        _lerp(c[6], i0, sig), _lerp(c[7], i0, sig), _lerp(c[8], i0, sig),
        _lerp(c[9], i0, sig), _lerp(c[10], i0, sig), _lerp(c[11], i0, sig),
        _lerp(c[12], i0, sig), _lerp(c[13], i0, sig), _lerp(c[14], i0, sig),
        _lerp(c[15], i0, sig), _lerp(c[16], i0, sig), _lerp(c[17], i0, sig),
        _lerp(c[18], i0, sig),
    )


@njit(cache=True)
def _stage(y, y0, a, g):  # pragma: no cover - compiled
    """``y = y0 + a g`` on flat views, without the temporaries of an array expression."""
    for j in range(y.size):
        y[j] = y0[j] + a * g[j]


@njit(cache=True)
def _rk4_step(y, y0, a, g1, g2, g3, g4):  # pragma: no cover - compiled
    """``y = y0 + a (g1 + 2 g2 + 2 g3 + g4)`` on flat views (RK4 update, ``a = h / 6``)."""
    for j in range(y.size):
        y[j] = y0[j] + a * (g1[j] + 2.0 * g2[j] + 2.0 * g3[j] + g4[j])


@njit(cache=True)
def backward_rk4(
    c, dt, V_f, Vx_f, Vxx_f, bound, has_uv, V, Vx, Vxx, lu, Lu, lv, Lv
):  # pragma: no cover - compiled
    """Integrate eq. (169)/(197) from ``t_f`` to ``t0`` with classical RK4 on the nodes.

    Writes ``V (N+1)``, ``Vx (N+1, n)``, ``Vxx (N+1, n, n)`` and the node gains. Returns
    ``-1`` on success or the node index where ``V_xx`` became non-finite or exceeded
    ``bound`` in absolute value (finite escape of the game Riccati equation: no saddle point).
    """
    N = V.shape[0] - 1
    n = Vx_f.shape[0]
    m = lu.shape[1]
    q = lv.shape[1]
    V[N] = V_f
    Vx[N] = Vx_f
    Vxx[N] = Vxx_f
    ws = _workspace(n, m, q)
    k1 = np.empty(1)
    k2 = np.empty(1)
    k3 = np.empty(1)
    k4 = np.empty(1)
    g1 = np.empty(n)
    g2 = np.empty(n)
    g3 = np.empty(n)
    g4 = np.empty(n)
    h1 = np.empty((n, n))
    h2 = np.empty((n, n))
    h3 = np.empty((n, n))
    h4 = np.empty((n, n))
    tl = np.empty(m)
    tL = np.empty((m, n))
    tlv = np.empty(q)
    tLv = np.empty((q, n))
    yx = np.empty(n)
    yxx = np.empty((n, n))
    sVx = np.empty(n)
    sVxx = np.empty((n, n))
    # flat views of the matrices for the elementwise RK4 stages
    nn = n * n
    Vxx_f, yxx_f, sVxx_f = Vxx.reshape((N + 1, nn)), yxx.reshape(nn), sVxx.reshape(nn)
    h1f, h2f, h3f, h4f = h1.reshape(nn), h2.reshape(nn), h3.reshape(nn), h4.reshape(nn)
    # row 0 of the interpolated coefficients, as a typed integer: a literal ``0`` would
    # compile a second specialisation of _rhs (numba types constants as Literal[int])
    row0 = 0 * N
    half, sixth = 0.5 * dt, dt / 6.0
    for k in range(N - 1, -1, -1):
        i1 = 2 * k + 2
        im = 2 * k + 1
        i0 = 2 * k
        _rhs(i1, Vxx[k + 1], Vx[k + 1], c, k1, g1, h1, lu[k + 1], Lu[k + 1], lv[k + 1],
             Lv[k + 1], has_uv, ws)
        nsub = _substeps(c, i1, Lu[k + 1], Lv[k + 1], dt)
        if nsub == 1:
            _stage(yx, Vx[k + 1], half, g1)
            _stage(yxx_f, Vxx_f[k + 1], half, h1f)
            _rhs(im, yxx, yx, c, k2, g2, h2, tl, tL, tlv, tLv, has_uv, ws)
            _stage(yx, Vx[k + 1], half, g2)
            _stage(yxx_f, Vxx_f[k + 1], half, h2f)
            _rhs(im, yxx, yx, c, k3, g3, h3, tl, tL, tlv, tLv, has_uv, ws)
            _stage(yx, Vx[k + 1], dt, g3)
            _stage(yxx_f, Vxx_f[k + 1], dt, h3f)
            _rhs(i0, yxx, yx, c, k4, g4, h4, tl, tL, tlv, tLv, has_uv, ws)
            V[k] = V[k + 1] + sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            _rk4_step(Vx[k], Vx[k + 1], sixth, g1, g2, g3, g4)
            _rk4_step(Vxx_f[k], Vxx_f[k + 1], sixth, h1f, h2f, h3f, h4f)
        else:
            # stiff interval (fast closed loop): RK4 substeps, coefficients interpolated
            # linearly between the fine samples
            h = dt / nsub
            hh, h6 = 0.5 * h, h / 6.0
            sV = V[k + 1]
            sVx[:] = Vx[k + 1]
            sVxx[:, :] = Vxx[k + 1]
            for j in range(nsub):
                sig = 2.0 * (nsub - j) / nsub  # fine-index offset from 2k, running down to 0
                ca = _interp_c(c, i0, sig)
                cb = _interp_c(c, i0, sig - 1.0 / nsub)
                cc = _interp_c(c, i0, sig - 2.0 / nsub)
                _rhs(row0, sVxx, sVx, ca, k1, g1, h1, tl, tL, tlv, tLv, has_uv, ws)
                _stage(yx, sVx, hh, g1)
                _stage(yxx_f, sVxx_f, hh, h1f)
                _rhs(row0, yxx, yx, cb, k2, g2, h2, tl, tL, tlv, tLv, has_uv, ws)
                _stage(yx, sVx, hh, g2)
                _stage(yxx_f, sVxx_f, hh, h2f)
                _rhs(row0, yxx, yx, cb, k3, g3, h3, tl, tL, tlv, tLv, has_uv, ws)
                _stage(yx, sVx, h, g3)
                _stage(yxx_f, sVxx_f, h, h3f)
                _rhs(row0, yxx, yx, cc, k4, g4, h4, tl, tL, tlv, tLv, has_uv, ws)
                sV = sV + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
                _rk4_step(sVx, sVx, h6, g1, g2, g3, g4)
                _rk4_step(sVxx_f, sVxx_f, h6, h1f, h2f, h3f, h4f)
            V[k] = sV
            Vx[k] = sVx
            Vxx[k] = sVxx
        worst = 0.0
        for a in range(n):
            for b in range(n):
                val = abs(Vxx[k, a, b])
                if not (val <= worst):
                    worst = val
        if not (worst <= bound):
            return k
    _rhs(row0, Vxx[0], Vx[0], c, k1, g1, h1, lu[0], Lu[0], lv[0], Lv[0], has_uv, ws)
    return -1


@njit(cache=True)
def linear_rollout(Fx, Fu, Fv, lu, Lu, lv, Lv, dt, dx, du, dv):  # pragma: no cover
    """RK4 of the linearised dynamics (146) under ``du = l_u + L_u dx``, ``dv = l_v + L_v dx``.

    Coefficients on the fine grid, gains on the fine grid; writes node values of
    ``dx (N+1, n)``, ``du (N+1, m)``, ``dv (N+1, q)`` with ``dx[0] = 0``.
    """
    N = dx.shape[0] - 1
    n = dx.shape[1]
    m = du.shape[1]
    q = dv.shape[1]
    y = np.empty(n)
    ks = np.empty((4, n))
    uu = np.empty(m)
    vv = np.empty(q)
    dx[0, :] = 0.0
    for k in range(N + 1):
        for st in range(4):
            if k == N and st > 0:
                break
            i = 2 * k + (0 if st == 0 else (1 if st < 3 else 2))
            for a in range(n):
                y[a] = dx[k, a]
                if st == 1 or st == 2:
                    y[a] += 0.5 * dt * ks[st - 1, a]
                elif st == 3:
                    y[a] += dt * ks[2, a]
            for a in range(m):
                s = lu[i, a]
                for b in range(n):
                    s += Lu[i, a, b] * y[b]
                uu[a] = s
            for a in range(q):
                s = lv[i, a]
                for b in range(n):
                    s += Lv[i, a, b] * y[b]
                vv[a] = s
            if st == 0:
                du[k, :] = uu
                dv[k, :] = vv
                if k == N:
                    break
            for a in range(n):
                s = 0.0
                for b in range(n):
                    s += Fx[i, a, b] * y[b]
                for b in range(m):
                    s += Fu[i, a, b] * uu[b]
                for b in range(q):
                    s += Fv[i, a, b] * vv[b]
                ks[st, a] = s
        if k < N:
            for a in range(n):
                dx[k + 1, a] = dx[k, a] + dt / 6.0 * (
                    ks[0, a] + 2.0 * ks[1, a] + 2.0 * ks[2, a] + ks[3, a]
                )


def _rollout(f, params, t, x0, u_ref, v_ref, x_ref, lu, Lu, lv, Lv, gamma, x, u, v):
    """RK4 of the full dynamics under ``u = u_ref + gamma l_u + L_u (x - x_ref)``.

    Fine-grid inputs (``t``, references, gains); node outputs ``x, u, v``. With zero
    gains this is the open-loop rollout of first-order-hold controls. ``f(x, u, v, t,
    params, out)`` writes the drift. Returns ``False`` when the state became non-finite.
    """
    N = x.shape[0] - 1
    n = x.shape[1]
    m = u.shape[1]
    q = v.shape[1]
    y = np.empty(n)
    ks = np.empty((4, n))
    uu = np.empty(m)
    vv = np.empty(q)
    out = np.empty(n)
    x[0, :] = x0
    for k in range(N + 1):
        for st in range(4):
            i = 2 * k + (0 if st == 0 else (1 if st < 3 else 2))
            for a in range(n):
                y[a] = x[k, a]
                if st == 1 or st == 2:
                    y[a] += 0.5 * (t[2 * k + 2] - t[2 * k]) * ks[st - 1, a]
                elif st == 3:
                    y[a] += (t[2 * k + 2] - t[2 * k]) * ks[2, a]
            for a in range(m):
                s = u_ref[i, a] + gamma * lu[i, a]
                for b in range(n):
                    s += Lu[i, a, b] * (y[b] - x_ref[i, b])
                uu[a] = s
            for a in range(q):
                s = v_ref[i, a] + gamma * lv[i, a]
                for b in range(n):
                    s += Lv[i, a, b] * (y[b] - x_ref[i, b])
                vv[a] = s
            if st == 0:
                u[k, :] = uu
                v[k, :] = vv
                if k == N:
                    break
            f(y, uu, vv, t[i], params, out)
            for a in range(n):
                ks[st, a] = out[a]
        if k < N:
            h = t[2 * k + 2] - t[2 * k]
            ok = True
            for a in range(n):
                val = x[k, a] + h / 6.0 * (ks[0, a] + 2.0 * ks[1, a] + 2.0 * ks[2, a] + ks[3, a])
                x[k + 1, a] = val
                if not np.isfinite(val):
                    ok = False
            if not ok:
                return False
    return True


rollout_python = _rollout
rollout_jit = njit(cache=True)(_rollout)
