"""Re-initialisation to a signed distance function in 3D (Definition 4.4, eq. 93).

The compiled 3D version of :func:`.reinitialization.reinitialize` (read its docstring for
the scheme: Godunov pseudo-time steps of ``phi_tau + sign(phi_0) (|grad phi| - 1) = 0``
with the Russo-Smereka sub-cell fix next to the front). As :func:`.reinitialization.
reinit_2d`, only the bounding box of the nodes with ``|phi| < band`` is visited and its
work arrays are that box's size, so a narrow band costs its own box.

Within the box only the nodes with ``|phi_0| < band`` change (issue 13, goal b: the live
3D replan re-initialises every front). They are classified once, row by row: those next to
the front (a sign change to a neighbour) are listed with their sign and sub-cell distance
``phi_0 / |grad phi_0|``; the others are marked by the sign of ``phi_0`` and covered by flat
ranges of the box's padded copy. A pseudo-step (:func:`_pseudo_step`) works in place on
that copy plane by plane with two planes of work space (Jacobi: every node reads the last
step's values), runs branch-free and vectorised over the ranges, and computes each
one-sided difference once per grid edge. Between steps only what the wall ghosts read goes
back to ``phi``, and at the end only the rows' moving nodes. Per node the arithmetic is
that of the box-wide loop it replaced, in the same order (``_pseudo_step`` says why its
two rewritings give the same values), so the result is the same bit for bit:
tests/core/level_set/test_reinitialization_3d_exact.py pins it against a frozen copy of
that loop.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .kernels_3d import ghost_3d

#: two flat ranges of nodes off the front closer than this are visited as one (the nodes
#: between them are computed and discarded: cheaper than a range's start-up)
SPAN_GAP = 16


@nb.njit(inline="always")
def _sq2(p, q):  # pragma: no cover - compiled
    """``max(p^2, q^2)``, one term of the Godunov |grad phi| (faster to compile than
    ``max(p ** 2, q ** 2)``)."""
    return max(p * p, q * q)


@nb.njit(inline="always")
def _slope(fm, f, fp):  # pragma: no cover - compiled
    """Russo-Smereka's slope bound ``max(|fp - fm| / 2, |fp - f|, |f - fm|, 1e-12)``."""
    return max(max(abs(fp - fm) / 2, abs(fp - f)), max(abs(f - fm), 1e-12))


@nb.njit(cache=True, nogil=True)
def _union(r0, r1, ia, ja, sha, ib, jb, shb, u0, u1, n):  # pragma: no cover - compiled
    """Appends to ``u0, u1`` from position ``n`` the union of the flat ranges ``[r0[i] +
    sha, r1[i] + sha)``, ``ia <= i < ja``, and ``[r0[i] + shb, r1[i] + shb)``, ``ib <= i <
    jb`` (each list ascending and disjoint), ascending and disjoint; returns the new
    ``n``."""
    i, j = ia, ib
    lo = hi = -1
    while i < ja or j < jb:
        if j >= jb or (i < ja and np.int64(r0[i]) + sha <= np.int64(r0[j]) + shb):
            s, e = np.int64(r0[i]) + sha, np.int64(r1[i]) + sha
            i += 1
        else:
            s, e = np.int64(r0[j]) + shb, np.int64(r1[j]) + shb
            j += 1
        if hi >= 0 and s <= hi:
            hi = max(hi, e)
        else:
            if hi >= 0:
                u0[n], u1[n] = lo, hi
                n += 1
            lo, hi = s, e
    if hi >= 0:
        u0[n], u1[n] = lo, hi
        n += 1
    return n


@nb.njit(cache=True, nogil=True)
def _pseudo_step(cur, tmp, ed, sg, q0, q1, sp_lo, x0, x1, x_lo, y0, y1, y_lo, near_p,
                 near_s, near_d, nr_lo, na, sa, sb, hx, hy, hz, dtau,
                 dth):  # pragma: no cover - compiled
    """One pseudo-step of eq. (93) in place on the padded box ``cur`` (flat, strides
    ``sa``, ``sb``, 1; uint64 indices), plane ``a = 1 .. na`` after plane: its new values
    go to ``tmp`` (two planes, ``a`` even / odd), and plane ``a - 1``'s are copied into
    ``cur`` once plane ``a`` is done (the last plane that reads them), so every node reads
    the last step's values (Jacobi) with two planes of work space.

    The one-sided differences are computed once per edge of the grid and shared by its
    two nodes (``D^+`` of a node is ``D^-`` of the next one: the same operands, the same
    value): in ``ed`` (four planes, index ``q - a sa`` in each), ``(phi_q - phi_{q - sa})
    / hx`` of planes ``a`` and ``a + 1`` (alternating halves) on the ranges ``x0, x1`` of
    plane ``a + 1`` (``x_lo``: the union of plane ``a``'s ranges shifted by a plane and
    plane ``a + 1``'s), ``(phi_q - phi_{q - sb}) / hy`` on ``y0, y1`` (plane ``a``'s ranges
    and the same shifted by a row) and ``(phi_q - phi_{q - 1}) / hz`` per range.

    Off the front, on plane ``a``'s flat ranges ``q0[r] <= q < q1[r]`` (``sp_lo[a] <= r <
    sp_lo[a + 1]``): where ``sg[q]`` is ``s = sign(phi_0)`` (1, -1 or 0), ``f - dtau s
    (|grad f|_Godunov - 1)`` with the upwind side of ``s`` (``s > 0``: the outward
    differences, else the inward ones); where it is 2 (next to the front, off the band,
    padding), ``f`` itself. The inward differences' term ``max(min(D^-, 0)^2, max(D^+,
    0)^2)`` is computed as the outward one of ``-D^-, -D^+`` (``t = -1``): ``max(-d, 0)^2 =
    min(d, 0)^2`` and ``min(-d, 0)^2 = max(d, 0)^2`` bit for bit (a square drops the sign;
    -0 and NaN included), so one formula serves both signs without a branch; indexed by
    unsigned integers (no wrap-around test of a negative index), the loop vectorises.
    Next to the front (``nr_lo[a] <= n < nr_lo[a + 1]``): the Russo-Smereka step
    ``f - dtau / h_min (s |f| - d)``, ``d = phi_0 / |grad phi_0|``."""
    one = nb.uint64(1)
    oy, oz = nb.uint64(2) * sa, nb.uint64(3) * sa
    for a in range(1, na + 2):
        if a <= na:
            base = nb.uint64(a) * sa
            off = nb.uint64(a - (a & 1)) * sa     # tmp[q - off]: plane a's half
            oc = nb.uint64(a & 1) * sa            # ed[oc + i]: D^-_x of plane a
            on = nb.uint64((a + 1) & 1) * sa      # ed[on + i]: D^-_x of plane a + 1
            if a == 1:
                for r in range(x_lo[0], x_lo[1]):
                    for q in range(x0[r], x1[r]):
                        ed[oc + q - base] = (cur[q] - cur[q - sa]) / hx
            for r in range(x_lo[a], x_lo[a + 1]):
                for q in range(x0[r], x1[r]):
                    ed[on + q - base - sa] = (cur[q] - cur[q - sa]) / hx
            for r in range(y_lo[a], y_lo[a + 1]):
                for q in range(y0[r], y1[r]):
                    ed[oy + q - base] = (cur[q] - cur[q - sb]) / hy
            for r in range(sp_lo[a], sp_lo[a + 1]):
                for q in range(q0[r], q1[r] + one):
                    ed[oz + q - base] = (cur[q] - cur[q - one]) / hz
                for q in range(q0[r], q1[r]):
                    i = q - base
                    s = np.float64(sg[q])
                    f = cur[q]
                    dxm = ed[oc + i]
                    dxp = ed[on + i]
                    dym = ed[oy + i]
                    dyp = ed[oy + i + sb]
                    dzm = ed[oz + i]
                    dzp = ed[oz + i + one]
                    t = 1.0 if s > 0 else -1.0
                    g2 = (_sq2(max(t * dxm, 0.0), min(t * dxp, 0.0))
                          + _sq2(max(t * dym, 0.0), min(t * dyp, 0.0))
                          + _sq2(max(t * dzm, 0.0), min(t * dzp, 0.0)))
                    v = f - dtau * s * (np.sqrt(g2) - 1.0)
                    tmp[q - off] = f if s > 1.5 else v
            for n in range(nr_lo[a], nr_lo[a + 1]):
                q = near_p[n]
                f = cur[q]
                tmp[q - off] = f - dth * (near_s[n] * abs(f) - near_d[n])
        if a > 1:                                   # plane a - 1 is read by no one now
            off = nb.uint64(a - 1 - ((a - 1) & 1)) * sa
            for r in range(sp_lo[a - 1], sp_lo[a]):
                for q in range(q0[r], q1[r]):
                    cur[q] = tmp[q - off]
            for n in range(nr_lo[a - 1], nr_lo[a]):
                q = near_p[n]
                cur[q] = tmp[q - off]


@nb.njit(cache=True, nogil=True)
def _bounding_box(phi, band):  # pragma: no cover - compiled
    """``(i0, i1, j0, j1, k0, k1)``: the half-open bounding box of the nodes with
    ``|phi| < band`` (``i1 <= i0`` if there is none). Per row a branch-free count of
    them (vectorised), and in a row that has some, its first and last one from either
    end."""
    nx, ny, nz = phi.shape
    i0, i1, j0, j1, k0, k1 = nx, 0, ny, 0, nz, 0
    for i in range(nx):
        for j in range(ny):
            n = 0
            for k in range(nz):
                n += 1 if abs(phi[i, j, k]) < band else 0
            if n == 0:
                continue
            i0, i1 = min(i0, i), max(i1, i + 1)
            j0, j1 = min(j0, j), max(j1, j + 1)
            if k0 > 0:
                k = 0
                while not abs(phi[i, j, k]) < band:
                    k += 1
                k0 = min(k0, k)
            if k1 < nz:
                k = nz - 1
                while not abs(phi[i, j, k]) < band:
                    k -= 1
                k1 = max(k1, k + 1)
    return i0, i1, j0, j1, k0, k1


@nb.njit(inline="always")
def _fill_node(phi, i0, j0, k0, buf, a, b, c):  # pragma: no cover - compiled
    """``buf[a, b, c] = phi[i0 - 1 + a, j0 - 1 + b, k0 - 1 + c]``, the state-constraint
    ghost (:func:`.boundary.pad`, one node) where one index is beyond a wall; nodes beyond
    two walls are never read by the axis-aligned stencils and are left alone."""
    nx, ny, nz = phi.shape
    i, j, k = i0 - 1 + a, j0 - 1 + b, k0 - 1 + c
    oi = i < 0 or i >= nx
    oj = j < 0 or j >= ny
    ok = k < 0 or k >= nz
    if not (oi or oj or ok):
        buf[a, b, c] = phi[i, j, k]
    elif oi and not (oj or ok):
        buf[a, b, c] = ghost_3d(phi, i, j, k, 0, 0)
    elif oj and not (oi or ok):
        buf[a, b, c] = ghost_3d(phi, i, j, k, 1, 0)
    elif ok and not (oi or oj):
        buf[a, b, c] = ghost_3d(phi, i, j, k, 2, 0)


@nb.njit(cache=True, nogil=True)
def _fill_ghosts(phi, i0, j0, k0, buf):  # pragma: no cover - compiled
    """The layers of the padded box ``buf`` beyond a wall (:func:`_fill_node` there: the
    ghosts of the current ``phi``); nothing if the box touches no wall."""
    nx, ny, nz = phi.shape
    ba, bb, bc = buf.shape
    for a in (0, ba - 1):
        if i0 - 1 + a < 0 or i0 - 1 + a >= nx:
            for b in range(bb):
                for c in range(bc):
                    _fill_node(phi, i0, j0, k0, buf, a, b, c)
    for b in (0, bb - 1):
        if j0 - 1 + b < 0 or j0 - 1 + b >= ny:
            for a in range(ba):
                for c in range(bc):
                    _fill_node(phi, i0, j0, k0, buf, a, b, c)
    for c in (0, bc - 1):
        if k0 - 1 + c < 0 or k0 - 1 + c >= nz:
            for a in range(ba):
                for b in range(bb):
                    _fill_node(phi, i0, j0, k0, buf, a, b, c)


@nb.njit(cache=True, nogil=True)
def _fill_box(phi, i0, j0, k0, buf):  # pragma: no cover - compiled
    """``buf[a, b, c] = phi[i0 - 1 + a, j0 - 1 + b, k0 - 1 + c]`` with the ghosts beyond
    the walls (:func:`_fill_node` for every node; the nodes inside the grid copied row by
    row without the tests)."""
    nx, ny, nz = phi.shape
    ba, bb, bc = buf.shape
    ia, ib = max(i0 - 1, 0), min(i0 - 1 + ba, nx)
    ja, jb = max(j0 - 1, 0), min(j0 - 1 + bb, ny)
    ka, kb = max(k0 - 1, 0), min(k0 - 1 + bc, nz)
    for i in range(ia, ib):
        for j in range(ja, jb):
            for k in range(ka, kb):
                buf[i - i0 + 1, j - j0 + 1, k - k0 + 1] = phi[i, j, k]
    _fill_ghosts(phi, i0, j0, k0, buf)


@nb.njit(cache=True, nogil=True)
def _write_rows(cur3, i0, j0, k0, nb_, rlo, rhi, phi):  # pragma: no cover - compiled
    """``phi[i0 + a, j0 + b, k] = cur3[a + 1, b + 1, k - k0 + 1]`` for ``rlo[r] <= k <
    rhi[r]``, ``r = a nb_ + b``: each row of the box from its first to its last moving
    node (the others hold ``phi``'s values)."""
    for r in range(rlo.size):
        a, b = r // nb_, r % nb_
        for k in range(rlo[r], rhi[r]):
            phi[i0 + a, j0 + b, k] = cur3[a + 1, b + 1, k - k0 + 1]


@nb.njit(cache=True, nogil=True)
def _write_sub(cur3, i0, j0, k0, ia, ib, ja, jb, ka, kb, phi):  # pragma: no cover - compiled
    """``phi[i, j, k] = cur3[i - i0 + 1, j - j0 + 1, k - k0 + 1]`` on ``[ia, ib) x [ja, jb)
    x [ka, kb)`` (grid indices, inside the box)."""
    for i in range(ia, ib):
        for j in range(ja, jb):
            for k in range(ka, kb):
                phi[i, j, k] = cur3[i - i0 + 1, j - j0 + 1, k - k0 + 1]


@nb.njit(cache=True, nogil=True)
def _write_wall_layers(cur3, i0, i1, j0, j1, k0, k1, phi):  # pragma: no cover - compiled
    """The box's nodes in the two layers next to each wall it touches into ``phi``: all
    that :func:`_fill_ghosts` reads (``ghost_3d``'s ``p[0], p[1]`` / ``p[n - 1], p[n -
    2]`` along the axis; the other nodes it reads are off the box, unchanged)."""
    nx, ny, nz = phi.shape
    if i0 == 0:
        _write_sub(cur3, i0, j0, k0, 0, min(2, i1), j0, j1, k0, k1, phi)
    if i1 == nx:
        _write_sub(cur3, i0, j0, k0, max(nx - 2, i0), nx, j0, j1, k0, k1, phi)
    if j0 == 0:
        _write_sub(cur3, i0, j0, k0, i0, i1, 0, min(2, j1), k0, k1, phi)
    if j1 == ny:
        _write_sub(cur3, i0, j0, k0, i0, i1, max(ny - 2, j0), ny, k0, k1, phi)
    if k0 == 0:
        _write_sub(cur3, i0, j0, k0, i0, i1, j0, j1, 0, min(2, k1), phi)
    if k1 == nz:
        _write_sub(cur3, i0, j0, k0, i0, i1, j0, j1, max(nz - 2, k0), nz, phi)


@nb.njit(cache=True, nogil=True)
def reinit_3d(phi, h, iterations, band):  # pragma: no cover - compiled
    """In place: ``iterations`` pseudo-time steps on the nodes with ``|phi_0| < band``
    (the others are left alone, as in the reference); ``h``: spacing per axis (3,).
    Returns ``phi``."""
    nx, ny, nz = phi.shape
    hx, hy, hz = h[0], h[1], h[2]
    hmin = min(hx, hy, hz)
    dtau = 0.45 / (1.0 / hx + 1.0 / hy + 1.0 / hz)
    dth = dtau / hmin
    i0, i1, j0, j1, k0, k1 = _bounding_box(phi, band)
    if i1 <= i0:
        return phi
    # the box and one node around it (neighbours, or ghosts beyond a wall): index a of the
    # padded box is node i0 - 1 + a; two copies, flat (C order), strides sa, sb, 1
    na, nb_, nc = i1 - i0, j1 - j0, k1 - k0
    ba, bb, bc = na + 2, nb_ + 2, nc + 2
    sa, sb = bb * bc, bc
    cur = np.zeros(ba * bb * bc)
    cur3 = cur.reshape((ba, bb, bc))
    _fill_box(phi, i0, j0, k0, cur3)
    walls = i0 == 0 or i1 == nx or j0 == 0 or j1 == ny or k0 == 0 or k1 == nz
    # the nodes that move (|phi_0| < band, NaN included as in the box-wide loop): those
    # next to the front (a sign change to a neighbour) listed with sign and sub-cell
    # distance; the others marked by s = sign(phi_0) in sg (2 elsewhere) and covered by
    # flat ranges, one per row of the box from its first to its last such node, a range
    # joined to the previous one of its plane across a gap of at most SPAN_GAP nodes
    m = na * nb_ * nc
    near_p = np.empty(m, np.uint64)
    near_s = np.empty(m)
    near_d = np.empty(m)
    sg = np.full(ba * bb * bc, 2, np.int8)
    q0 = np.empty(na * nb_, np.uint64)
    q1 = np.empty(na * nb_, np.uint64)
    sp_lo = np.zeros(na + 3, np.int64)
    rlo = np.zeros(na * nb_, np.int64)        # row a nb_ + b: its moving nodes' k range
    rhi = np.zeros(na * nb_, np.int64)
    nr_lo = np.zeros(na + 2, np.int64)
    n_near = n_span = 0
    usa, usb, one = nb.uint64(sa), nb.uint64(sb), nb.uint64(1)
    for a in range(1, na + 1):
        sp_lo[a], nr_lo[a] = n_span, n_near
        end = -SPAN_GAP - 1
        for b in range(1, nb_ + 1):
            p = a * sa + b * sb
            # the row's codes, branch-free (vectorised): 2 off the band, 3 next to the
            # front, else sign(phi_0) as 1, -1, 0
            pu = nb.uint64(p)
            for q in range(pu + one, pu + nb.uint64(nc) + one):
                f = cur[q]
                nr = ((f * cur[q - usa] < 0) | (f * cur[q + usa] < 0)
                      | (f * cur[q - usb] < 0) | (f * cur[q + usb] < 0)
                      | (f * cur[q - one] < 0) | (f * cur[q + one] < 0))
                sc = 1 if f > 0 else (-1 if f < 0 else 0)
                sg[q] = 2 if abs(f) >= band else (3 if nr else sc)
            first = last = -1
            r = (a - 1) * nb_ + b - 1
            for c in range(1, nc + 1):
                q = p + c
                code = sg[q]
                if code == 2:
                    continue
                if rhi[r] == 0:
                    rlo[r] = k0 - 1 + c
                rhi[r] = k0 + c
                if code == 3:
                    f = cur[q]
                    fxm, fxp = cur[q - sa], cur[q + sa]
                    fym, fyp = cur[q - sb], cur[q + sb]
                    fzm, fzp = cur[q - 1], cur[q + 1]
                    dx = _slope(fxm, f, fxp) / hx
                    dy = _slope(fym, f, fyp) / hy
                    dz = _slope(fzm, f, fzp) / hz
                    near_p[n_near] = q
                    near_s[n_near] = 1.0 if f > 0 else (-1.0 if f < 0 else 0.0)
                    near_d[n_near] = f / np.sqrt(dx * dx + dy * dy + dz * dz)
                    n_near += 1
                    sg[q] = 2
                else:
                    if first < 0:
                        first = q
                    last = q
            if first < 0:
                continue
            if first - end <= SPAN_GAP:
                q1[n_span - 1] = last + 1
            else:
                q0[n_span], q1[n_span] = first, last + 1
                n_span += 1
            end = last + 1
    sp_lo[na + 1], nr_lo[na + 1] = n_span, n_near
    sp_lo[na + 2] = n_span
    # the ranges of the shared differences (_pseudo_step): along x for plane a + 1
    # (x_lo[a] ..; x_lo[0] .. x_lo[1]: plane 1's own), along y for plane a
    x0 = np.empty(2 * n_span + 1, np.uint64)
    x1 = np.empty(2 * n_span + 1, np.uint64)
    y0 = np.empty(2 * n_span + 1, np.uint64)
    y1 = np.empty(2 * n_span + 1, np.uint64)
    x_lo = np.zeros(na + 2, np.int64)
    y_lo = np.zeros(na + 2, np.int64)
    nx_ = _union(q0, q1, sp_lo[1], sp_lo[2], 0, 0, 0, 0, x0, x1, 0)
    ny_ = 0
    for a in range(1, na + 1):
        x_lo[a] = nx_
        nx_ = _union(q0, q1, sp_lo[a], sp_lo[a + 1], sa, sp_lo[a + 1], sp_lo[a + 2], 0,
                     x0, x1, nx_)
        y_lo[a] = ny_
        ny_ = _union(q0, q1, sp_lo[a], sp_lo[a + 1], 0, sp_lo[a], sp_lo[a + 1], sb,
                     y0, y1, ny_)
    x_lo[na + 1], y_lo[na + 1] = nx_, ny_
    tmp = np.empty(2 * sa)
    ed = np.empty(4 * sa + 1)
    for it in range(iterations):
        if it > 0 and walls:
            # the ghosts of the wall layers from the last step's phi, as the box-wide loop
            # refilled them
            _write_wall_layers(cur3, i0, i1, j0, j1, k0, k1, phi)
            _fill_ghosts(phi, i0, j0, k0, cur3)
        _pseudo_step(cur, tmp, ed, sg, q0, q1, sp_lo, x0, x1, x_lo, y0, y1, y_lo, near_p,
                     near_s, near_d, nr_lo, na, usa, usb, hx, hy, hz, dtau, dth)
    if iterations > 0:
        _write_rows(cur3, i0, j0, k0, nb_, rlo, rhi, phi)
    return phi
