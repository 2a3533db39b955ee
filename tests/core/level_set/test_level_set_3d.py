"""The compiled 3D level set (eqs. 114-117, section 5.4.1) against independent references:
the exact sphere of a uniform flow (with the scheme's order), the numpy reference path
(kernel by kernel and a whole solve in the hurricane flow, eqs. 123-124), a brute-force
Chebyshev dilation for the band, and the dense compiled solve for the narrow band."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from pe_ros.core.capture_game.arrival import arrival_step
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import HurricaneFlow, UniformFlow, build_flow
from pe_ros.core.level_set import FrontPropagator, LevelSetSettings, propagate
from pe_ros.core.level_set.accuracy import front_error
from pe_ros.core.level_set.boundary import BC_CODE, BOUNDARY_CONDITIONS, pad
from pe_ros.core.level_set.grid import Grid
from pe_ros.core.level_set.hamiltonian import (
    HAMILTONIAN_CODE,
    HAMILTONIANS,
    cfl_rate,
    numerical_hamiltonian,
)
from pe_ros.core.level_set.kernels_3d import UNCLAMPED, rate_3d, stage_3d
from pe_ros.core.level_set.narrow_band_3d import build_band_3d
from pe_ros.core.level_set.reinitialization import reinitialize
from pe_ros.core.level_set.reinitialization_3d import reinit_3d
from pe_ros.core.level_set.upwind import SCHEME_CODE, SCHEMES, one_sided

CUBE = Box((-1.0,) * 3, (1.0,) * 3)
W = np.array([0.3, -0.2, 0.1])
X0 = np.array([-0.1, 0.05, 0.0])
#: eqs. (123)-(124): the hurricane of section 5.5 on D = [0, 128]^3
HURRICANE = HurricaneFlow([[0.2, 0.3, 0.0], [-0.15, 0.1, 0.0], [0.0, 0.0, 0.0]],
                          [55.0, 40.0, 0.0], 128.0)
D128 = Box((0.0,) * 3, (128.0,) * 3)


def brute_force_band(phi: np.ndarray, k: int) -> np.ndarray:
    """Nodes within Chebyshev distance ``k`` of a node whose sign differs from one of its 6
    neighbours: numpy shifts and ``k`` dilations by the 3x3x3 cube (scipy)."""
    pos = phi > 0.0
    iface = np.zeros(phi.shape, bool)
    for ax in range(3):
        diff = np.diff(pos, axis=ax)
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[ax], hi[ax] = slice(0, -1), slice(1, None)
        iface[tuple(lo)] |= diff
        iface[tuple(hi)] |= diff
    if not iface.any():
        return iface
    return ndimage.binary_dilation(iface, np.ones((3, 3, 3), bool), iterations=k)


# --- the exact sphere of a uniform flow --------------------------------------------------
# e(h) of the band path (measured, m; cells in brackets) at 21 / 31 / 41 nodes:
#   ENO2 + RK2:  3.03e-2 (0.30), 1.31e-2 (0.20), 7.01e-3 (0.14): orders 2.08, 2.16
#   WENO5 + RK3: 1.27e-2 (0.13), 4.18e-3 (0.06), 1.79e-3 (0.04): orders 2.73, 2.95
#   (first order + RK1, not asserted: 1.35, 1.20)
@pytest.mark.parametrize("scheme, rk, nominal, band", [("eno2", 2, 2, 6.0),
                                                       ("weno5", 3, 3, 8.0)])
def test_uniform_flow_front_is_the_drifted_sphere_at_the_scheme_order(scheme, rk, nominal,
                                                                      band) -> None:
    """Eq. (114) with w constant: the set at t is the ball of radius u (t - t0) about
    X0 + w t. Every grid starts from the same exact ball at t_init (in seconds), so the
    error is the propagation's. The order is asserted above ``nominal - 0.5``, halfway
    between the scheme's order (min of space and time) and the next lower one: a stencil,
    flux or RK stage one order too low (e.g. a first-order z derivative, or Euler stages)
    fails it, as does a front that stalls on a band not rebuilt as it moves."""
    sizes = (21, 31, 41)
    errs = []
    for n in sizes:
        g = Grid.from_box(CUBE, n)
        s = LevelSetSettings(grid_shape=n, scheme=scheme, rk_order=rk, reinit_every=0,
                             band_cells=band)
        phi, _ = propagate(UniformFlow(W), g, X0, 1.0, 0.6, s, t_init=0.15)
        errs.append(front_error(g, phi, X0 + W * 0.6, 0.6))
    hs = [2.0 / (n - 1) for n in sizes]
    orders = [math.log(a / b) / math.log(c / d) for a, b, c, d in
              zip(errs, errs[1:], hs, hs[1:])]
    assert all(o > nominal - 0.5 for o in orders), (errs, orders)
    assert errs[-1] < 0.25 * hs[-1], errs     # within a quarter cell on the finest grid


# --- one compiled stage against the numpy reference --------------------------------------
@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("ham", HAMILTONIANS)
@pytest.mark.parametrize("bc", BOUNDARY_CONDITIONS)
def test_compiled_stage_is_the_numpy_scheme_at_every_node_and_wall(scheme, ham, bc) -> None:
    """On a random field of 11 x 9 x 10 nodes (every node within 3 of some wall): the
    fused stage equals ``a base + (1 - a) (phi - dt H)`` of :func:`.one_sided` and
    :func:`.numerical_hamiltonian` on the padded array, and the CFL rate the numpy one.
    Catches a swapped axis or flow component, a wrong ghost rule or offset at a wall, a
    wrong flux term, a wrong Shu-Osher combination or a flat index decoded wrongly."""
    rng = np.random.default_rng(11)
    shape = (11, 9, 10)
    phi = rng.normal(size=shape).cumsum(axis=0)
    base = rng.normal(size=shape)
    w = rng.normal(size=shape + (3,))
    speed = rng.uniform(0.2, 2.0, size=shape)
    h = np.array([0.3, 0.2, 0.25])
    p = pad(phi, bc)
    dm, dp = zip(*[one_sided(p, ax, h[ax], scheme) for ax in range(3)])
    ref_l = -numerical_hamiltonian(list(dm), list(dp), speed, w, ham)
    dt, a = 0.07, 0.75
    ref = a * base + (1.0 - a) * (phi + dt * ref_l)
    out = np.empty(shape)
    stage_3d(phi, base, a, dt, speed, w, h, SCHEME_CODE[scheme], HAMILTONIAN_CODE[ham],
             BC_CODE[bc], UNCLAMPED, np.empty(0, np.int64), 0, phi.size, out)
    np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-10)
    # any split of the nodes (as the threads run them) writes the same bits
    split = np.empty(shape)
    for m0, m1 in ((0, 37), (37, 500), (500, phi.size)):
        stage_3d(phi, base, a, dt, speed, w, h, SCHEME_CODE[scheme], HAMILTONIAN_CODE[ham],
                 BC_CODE[bc], UNCLAMPED, np.empty(0, np.int64), m0, m1, split)
    np.testing.assert_array_equal(split, out)
    # a subset of nodes by flat index: only those are written, each with its own value
    idx = np.sort(rng.choice(phi.size, 200, replace=False)).astype(np.int64)
    sub = np.full(shape, 7.0)
    stage_3d(phi, base, a, dt, speed, w, h, SCHEME_CODE[scheme], HAMILTONIAN_CODE[ham],
             BC_CODE[bc], UNCLAMPED, idx, 0, len(idx), sub)
    np.testing.assert_array_equal(sub.reshape(-1)[idx], out.reshape(-1)[idx])
    stage_3d(phi, base, a, dt, speed, w, h, SCHEME_CODE[scheme], HAMILTONIAN_CODE[ham],
             BC_CODE[bc], UNCLAMPED, idx, 0, 0, sub)                 # an empty range
    np.testing.assert_array_equal(sub.reshape(-1)[idx], out.reshape(-1)[idx])
    rest = np.ones(phi.size, bool)
    rest[idx] = False
    assert np.all(sub.reshape(-1)[rest] == 7.0)
    assert rate_3d(speed, w, h, np.empty(0, np.int64), 0) == pytest.approx(
        cfl_rate(speed, w, h), rel=1e-14)
    sel = np.zeros(phi.size, bool)
    sel[idx] = True
    rate_sub = np.where(sel.reshape(shape), sum((speed + np.abs(w[..., i])) / h[i]
                                                for i in range(3)), 0.0).max()
    assert rate_3d(speed, w, h, idx, 0) == pytest.approx(rate_sub, rel=1e-14)


def test_compiled_stage_clamps_to_the_band_level() -> None:
    """The band's stage clamps to +-beta (flat off the band, section 5.4.1): values beyond
    it never leave the kernel."""
    rng = np.random.default_rng(2)
    phi = 5.0 * rng.normal(size=(9, 9, 9))
    out = np.empty_like(phi)
    stage_3d(phi, phi, 0.0, 0.01, np.ones(phi.shape), np.zeros(phi.shape + (3,)),
             np.ones(3), 2, 0, 0, 1.5, np.empty(0, np.int64), 0, phi.size, out)
    assert out.max() == 1.5 and out.min() == -1.5


@pytest.mark.parametrize("bc", BOUNDARY_CONDITIONS)
def test_wall_nodes_take_the_chunk_on_their_ghost_filled_stencils(bc) -> None:
    """WENO5 + upwind: a node within 3 of a wall is updated by the SIMD chunk on its
    stencil through the ghost rule, bit for bit what :func:`._chunk_stage` gives on the
    stencil read by :func:`.ghost_3d`; and within 1e-12 of the field's scale of the scalar
    wall path it took before (that one's fastmath contracts to FMA, the chunk does not)."""
    from pe_ros.core.level_set.kernels_3d import CHUNK, _chunk_stage, _wall_stage, ghost_3d

    rng = np.random.default_rng(5)
    shape = (11, 9, 10)
    nx, ny, nz = shape
    phi = rng.normal(size=shape).cumsum(axis=0)
    base = rng.normal(size=shape)
    w = rng.normal(size=shape + (3,))
    speed = rng.uniform(0.2, 2.0, size=shape)
    h = np.array([0.3, 0.2, 0.25])
    mode, dt, a = BC_CODE[bc], 0.07, 0.75
    out = np.empty(shape)
    stage_3d(phi, base, a, dt, speed, w, h, 2, 0, mode, UNCLAMPED, np.empty(0, np.int64), 0,
             phi.size, out)
    ii, jj, kk = np.indices(shape)
    wall = ((np.minimum(ii, nx - 1 - ii) < 3) | (np.minimum(jj, ny - 1 - jj) < 3)
            | (np.minimum(kk, nz - 1 - kk) < 3))
    nodes = np.argwhere(wall)
    S = np.empty((24, len(nodes)))
    for t, (i, j, k) in enumerate(nodes):
        for s in range(3):
            S[s, t] = ghost_3d(phi, i - 3 + s, j, k, 0, mode)
            S[3 + s, t] = ghost_3d(phi, i + 1 + s, j, k, 0, mode)
            S[6 + s, t] = ghost_3d(phi, i, j - 3 + s, k, 1, mode)
            S[9 + s, t] = ghost_3d(phi, i, j + 1 + s, k, 1, mode)
            S[12 + s, t] = ghost_3d(phi, i, j, k - 3 + s, 2, mode)
            S[15 + s, t] = ghost_3d(phi, i, j, k + 1 + s, 2, mode)
        S[18:24, t] = phi[i, j, k], *w[i, j, k], speed[i, j, k], base[i, j, k]
    direct = np.empty(len(nodes))
    for t0 in range(0, len(nodes), CHUNK):
        n = min(CHUNK, len(nodes) - t0)
        R = np.empty(CHUNK)
        _chunk_stage(np.ascontiguousarray(S[:, t0:t0 + n]), n, a, dt, h, UNCLAMPED,
                     np.empty((6, CHUNK)), R)
        direct[t0:t0 + n] = R[:n]
    np.testing.assert_array_equal(out[wall], direct)
    old = np.empty(shape)
    for i in range(nx):
        for j in range(ny):
            _wall_stage(phi, base, a, dt, speed, w, h, 2, 0, mode, UNCLAMPED, i, j, 0, nz, old)
    assert np.max(np.abs(out - old)[wall]) <= 1e-12 * np.max(np.abs(old))


# --- the band ------------------------------------------------------------------------------
@pytest.mark.parametrize("k", [5, 6, 8])
def test_band_is_the_chebyshev_dilation_of_the_interface(k) -> None:
    """:func:`build_band_3d` (three separable 1D passes in the interface's box) against
    the brute-force dilation: the same node set, in ascending flat order, its bounding box,
    and the same set again from a search box grown from it (how each step rebuilds it).
    Catches a dropped pass, an off-by-one in the window, stale flags read outside the box,
    and a search box that misses part of the front."""
    rng = np.random.default_rng(k)
    shape = (30, 26, 28)
    g = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1)
    phi = np.linalg.norm(g - [12.0, 11.0, 15.0], axis=-1) - 7.3
    phi += 0.8 * ndimage.gaussian_filter(rng.normal(size=shape), 2.0)  # a wrinkled front
    phi = np.minimum(phi, np.linalg.norm(g - [24.0, 5.0, 4.0], axis=-1) - 2.2)  # at walls
    flags = np.full(shape, 0xFF, np.uint8)       # stale scratch
    box = np.array([0, shape[0], 0, shape[1], 0, shape[2]], np.int64)
    idx = build_band_3d(phi, k, box, flags)
    ref = brute_force_band(phi, k)
    np.testing.assert_array_equal(idx, np.flatnonzero(ref))
    nz = np.nonzero(ref)
    np.testing.assert_array_equal(box, [nz[0].min(), nz[0].max() + 1, nz[1].min(),
                                        nz[1].max() + 1, nz[2].min(), nz[2].max() + 1])
    box[0::2] -= 2
    box[1::2] += 2
    np.testing.assert_array_equal(build_band_3d(phi, k, box, flags), idx)
    empty = build_band_3d(np.ones(shape), k, box, flags)
    assert len(empty) == 0 and not box.any()


@pytest.mark.parametrize("k, centre", [(2, (15.0, 13.0, 16.0)), (5, (15.0, 13.0, 16.0)),
                                       (5, (1.5, 28.5, 0.5))])
def test_band_found_from_the_last_band_is_the_box_scans_band(k, centre) -> None:
    """:func:`build_band_3d_next` (the interface found from the last band's nodes, after a
    step that wrote only them) against the brute-force dilation and the box scan of
    :func:`build_band_3d`: the same nodes and box, from stale flags. The written nodes
    here change sign anywhere in the last band - at its outer edge too, a jump no front
    makes in one step but the proof of the search covers - and a second front appears
    inside the last band. Catches interface nodes missed off the last band (the
    6-neighbour of an edge node that changed sign), stale interface bits read in the
    passes, and a candidate box that is not grown by the neighbours; the front at a corner
    of the grid catches a neighbour test across a wall (the interface found from flat
    offsets)."""
    from pe_ros.core.level_set.narrow_band_3d import build_band_3d_next

    rng = np.random.default_rng(3 + k)
    shape = (34, 30, 31)
    g = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1)
    phi = np.linalg.norm(g - list(centre), axis=-1) - 8.3
    phi += 0.8 * ndimage.gaussian_filter(rng.normal(size=shape), 2.0)
    flags = np.full(shape, 0xFF, np.uint8)
    box = np.array([0, shape[0], 0, shape[1], 0, shape[2]], np.int64)
    prev = build_band_3d(phi, k, box, flags)
    new = phi.copy().reshape(-1)
    flip = rng.choice(prev, size=len(prev) // 50, replace=False)   # anywhere in the band
    edge = prev[np.argmax(np.abs(phi.reshape(-1)[prev]))]          # its outermost node
    new[np.append(flip, edge)] *= -1.0
    new = new.reshape(shape)
    ref = brute_force_band(new, k)
    assert ref.sum() > len(prev) // 2 and (ref & ~brute_force_band(phi, k)).any()
    flags[...] = 0xFF
    got = build_band_3d_next(new, k, prev, box, flags)
    np.testing.assert_array_equal(got, np.flatnonzero(ref))
    full_box = np.array([0, shape[0], 0, shape[1], 0, shape[2]], np.int64)
    np.testing.assert_array_equal(build_band_3d(new, k, full_box, flags), got)
    np.testing.assert_array_equal(box, full_box)
    assert len(build_band_3d_next(np.ones(shape), k, got, box, flags)) == 0
    assert not box.any()


def test_a_band_taken_over_by_another_front_finds_all_of_it() -> None:
    """A propagator hands its bands to its fronts by position, so when its list of fronts
    changes (Prop. 5.1's fronts stop one by one; chapter 5's sweep resumes a team's game
    on the same propagator) a band is rebuilt for a front that is not the one it followed.
    Its band must then be that front's whole band (the brute-force dilation), not the part
    inside the previous front's search box. Catches the stale search box: here the second
    front lies half outside the first one's box grown by 2 cells, and its band lost that
    half (the nodes there were never advanced)."""
    from pe_ros.core.level_set.narrow_band_3d import Band3D

    shape = (40, 30, 30)
    g = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), -1)
    a = np.linalg.norm(g - [10.0, 15.0, 15.0], axis=-1) - 4.3
    b = np.linalg.norm(g - [22.0, 15.0, 15.0], axis=-1) - 6.3
    band = Band3D(shape, 5)
    band.rebuild(a)
    band.last = a
    assert band.box[1] < 22 + 6          # the first front's box does not hold the second
    band.rebuild(b)
    np.testing.assert_array_equal(band.idx[:band.n], np.flatnonzero(brute_force_band(b, 5)))


def test_band_step_equals_the_dense_step_where_the_band_holds_its_stencils() -> None:
    """One RK3 step (the same dt) from the same clamped field: within 3 cells of the
    interface of a 12-cell band the band's result is the dense one, bit for bit, and off
    the band phi is untouched. There the three stages read only band nodes (3 stencil
    cells per stage: stage-1 values from within 3 + 6 <= 12 cells) whose phi stays below
    the clamp (|phi| <= (3 sqrt 3 + 3 sqrt 2) h < 12 h). This is the band's 'equal within
    rounding' in the form in which it holds (over many steps the clamp at +-beta enters
    through the stencils' downwind nodes; the solve below measures that). Catches band
    nodes missing near the front, stale scratch read by a later stage, and stage buffers
    swapped wrongly."""
    g = Grid.from_box(D128, 33)
    k = 12
    beta = k * g.min_spacing
    out = {}
    for band in (float("inf"), float(k)):
        s = LevelSetSettings(grid_shape=33, band_cells=band, reinit_every=0)
        prop = FrontPropagator(g, HURRICANE, s)
        phi = np.clip(prop.initial(np.array([64.0, 60.0, 70.0]), 22.0), -beta, beta)
        (out[band],), dt = prop.step([phi], [prop.speed_field(30.0)], 0.2, 0.205)
        assert dt == pytest.approx(0.005, rel=1e-12)   # below both CFL steps (~0.01 s)
    dense, banded = out[float("inf")], out[float(k)]
    band = brute_force_band(phi, k)
    inner = brute_force_band(phi, 3)
    assert inner.sum() > 1000
    np.testing.assert_array_equal(banded[inner], dense[inner])
    np.testing.assert_array_equal(banded[~band], phi[~band])


def test_band_time_step_is_the_cfl_step_of_the_band_nodes_only() -> None:
    """Section 5.4.1: the step adapts to the flow inside the band. In the hurricane the
    flow grows with height and with the distance from X_s, so a front near X_s steps
    with cfl / (max over its band of sum_i (u + |w_i|) / h_i), computed here in numpy on
    the brute-force band, not with the grid's fastest node (the dense step). Catches a
    rate taken over the grid or over stale nodes."""
    g = Grid.from_box(D128, 33)
    s = LevelSetSettings(grid_shape=33, band_cells=6.0, reinit_every=0, cfl=0.5)
    prop = FrontPropagator(g, HURRICANE, s)
    phi = prop.initial(np.array([55.0, 40.0, 20.0]), 12.0)
    u = prop.speed_field(10.0)
    (_,), dt = prop.step([phi], [u], 0.1, 9.0)
    w = HURRICANE.velocity(g.points, 0.0)
    rate = sum((u + np.abs(w[..., i])) / g.spacing[i] for i in range(3))
    band = brute_force_band(np.clip(phi, -6 * g.min_spacing, 6 * g.min_spacing), 6)
    assert dt == pytest.approx(0.5 / rate[band].max(), rel=1e-12)
    assert dt > 1.5 * 0.5 / rate.max()                  # the dense step is much smaller


def test_band_front_stays_on_the_dense_front_over_a_solve() -> None:
    """A whole solve (WENO5 + RK3, uniform flow so that both take the same steps): at
    the dense front (|phi| < h) the band's phi is within 0.02 h of the dense one; signs
    agree away from it. Measured 0.0026 h (band 8) and 0.0083 h (band 6, WENO5) at 31
    nodes, where the scheme's own front error is 0.063 h. Not rounding: the clamp at
    +-beta and the flat interior (no cone tip at X0) reach the front through the WENO5
    weights of the downwind nodes. A band rebuilt from a stale box, or scratch out of
    step with the returned field, moves the front by O(h) (:mod:`.narrow_band`)."""
    g = Grid.from_box(CUBE, 31)
    h = g.min_spacing
    res = {}
    for band in (float("inf"), 8.0):
        s = LevelSetSettings(grid_shape=31, band_cells=band, reinit_every=0)
        res[band] = propagate(UniformFlow(W), g, X0, 1.0, 0.6, s, t_init=0.15)
    (dense, n_d), (banded, n_b) = res[float("inf")], res[8.0]
    assert n_d == n_b
    near = np.abs(dense) < h
    assert near.sum() > 500
    assert np.max(np.abs(banded[near] - dense[near])) < 0.02 * h
    far = np.abs(dense) > 2 * h
    assert np.all(np.sign(banded[far]) == np.sign(dense[far]))


def _band_run(settings: LevelSetSettings, keep: bool) -> tuple[list, list, int]:
    """Two fronts in the hurricane on the band (re-initialised steps: the resynchronised
    steps too): the fields after every step (copies), the arrays returned (if ``keep``:
    all of them held, else only the current ones) and how many outputs were recycled
    arrays."""
    g = Grid.from_box(D128, 25)
    prop = FrontPropagator(g, HURRICANE, settings)
    phis = [prop.initial(np.array([60.0, 20.0, 30.0]), 9.0),
            prop.initial(np.array([50.0, 50.0, 40.0]), 7.0)]
    speeds = [prop.speed_field(30.0), prop.speed_field(20.0)]
    fields, held = [], []
    t = 0.1
    for _ in range(14):
        phis, dt = prop.step(phis, speeds, t, 2.0)
        t += dt
        fields.append([p.copy() for p in phis])
        if keep:
            held.append(phis)
    return fields, held, sum(b.recycled for b in prop._bands3)


@pytest.mark.parametrize("rk", [2, 3])
def test_recycled_band_outputs_equal_fresh_copies_every_step(rk, monkeypatch) -> None:
    """A band step writes into the array it returned three steps before (brought up to
    date on the two bands written since) instead of a copy of the whole grid: every step's
    fields equal those of the copying step bit for bit (RK2 and RK3, with re-initialised
    steps in between), and arrays are reused. Catches a recycled array left stale on a
    node that an earlier band wrote and the present band does not (a front out of step by
    a cell there), and a swap of the RK3 buffers that breaks ``scratch == last``."""
    from pe_ros.core.level_set.narrow_band_3d import Band3D

    s = LevelSetSettings(grid_shape=25, band_cells=5.0, rk_order=rk, reinit_every=6)
    recycled, _, n_recycled = _band_run(s, keep=False)
    monkeypatch.setattr(Band3D, "RECYCLE_AFTER", 10 ** 9)
    copied, _, n_copied = _band_run(s, keep=False)
    assert n_recycled >= 10 and n_copied == 0
    for a, b in zip(recycled, copied):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)


def test_band_outputs_a_caller_holds_are_never_reused() -> None:
    """A caller that keeps every returned field (as a game keeps ``prev``, a history or a
    plan) must find them unchanged: the band reuses an array only when nobody else refers
    to it. Catches recycling by age alone, which would overwrite the fields of three steps
    before under the caller."""
    s = LevelSetSettings(grid_shape=25, band_cells=5.0, reinit_every=0)
    fields, held, n_recycled = _band_run(s, keep=True)
    assert n_recycled == 0
    assert len({id(p) for arrays in held for p in arrays}) == 2 * len(held)
    for snap, arrays in zip(fields, held):
        for x, y in zip(snap, arrays):
            np.testing.assert_array_equal(x, y)


def test_sign_change_box_keeps_arrival_times_exact() -> None:
    """The capture game records first-arrival times only inside
    :meth:`~FrontPropagator.sign_change_box`, or at the band's nodes
    (:meth:`~FrontPropagator.sign_change_nodes`): in 3D both must equal the times recorded
    on the whole grid (a box or node list that missed a node, or a box view that
    ``arrival_step`` cannot write through, would lose arrivals). The re-initialisation
    steps (every 4th) keep the node list when they change no sign off the band."""
    g = Grid.from_box(D128, 29)
    prop = FrontPropagator(g, HURRICANE, LevelSetSettings(grid_shape=29, band_cells=6.0,
                                                          reinit_every=4))
    phi = prop.initial(np.array([60.0, 20.0, 30.0]), 8.0)
    u = prop.speed_field(30.0)
    boxed = np.where(phi <= 0, 0.0, np.inf)
    whole, noded = boxed.copy(), boxed.copy()
    t, boxes, lists, reinit_lists = 0.1, 0, 0, 0
    while t < 0.9:
        (new,), dt = prop.step([phi], [u], t, 0.9)
        box, nodes = prop.sign_change_box(0), prop.sign_change_nodes(0)
        boxes += box is not None
        lists += nodes is not None
        reinit_lists += nodes is not None and prop.steps % 4 == 0
        if nodes is not None:
            assert len(nodes) < 0.8 * g.points[..., 0].size
        arrival_step(boxed, phi, new, t, dt, box)
        arrival_step(noded, phi, new, t, dt, box, nodes)
        arrival_step(whole, phi, new, t, dt, None)
        phi, t = new, t + dt
    assert boxes > 5 and lists > boxes and reinit_lists >= 2
    assert np.isfinite(whole).sum() > 200
    np.testing.assert_array_equal(boxed, whole)
    np.testing.assert_array_equal(noded, whole)


def test_unsteady_flow_sampled_on_the_band_only_gives_the_same_fronts() -> None:
    """``flow_on_band``: a time-varying flow is evaluated at the band's nodes only; the
    kernels read nothing else, so the fronts equal those with the flow on the whole grid,
    bit for bit. Catches band nodes left out of the sampled set (stale w)."""
    flow = build_flow("uniform_time_varying", {"velocity": ["0.4*cos(t)", "0.2", "-0.2*t"]})
    g = Grid.from_box(CUBE, 25)
    a, b = (propagate(flow, g, X0, 1.0, 0.5, LevelSetSettings(
        grid_shape=25, band_cells=6.0, flow_on_band=on), t_init=0.15)[0]
        for on in (True, False))
    np.testing.assert_array_equal(a, b)


def test_threads_split_the_nodes_without_changing_a_bit(monkeypatch) -> None:
    """``threads=2`` runs each stage's nodes in two threads at once (dense and band): the
    fronts equal the one-thread fronts bit for bit. Catches overlapping or missing parts of
    the split, and a kernel whose threads share state."""
    from pe_ros.core.level_set import front_propagator

    monkeypatch.setattr(front_propagator, "MIN_NODES_PER_THREAD", 500)
    g = Grid.from_box(D128, 21)
    for band in (float("inf"), 6.0):
        a, b = (propagate(HURRICANE, g, np.array([60.0, 20.0, 30.0]), 30.0, 0.6,
                          LevelSetSettings(grid_shape=21, band_cells=band, threads=threads))[0]
                for threads in (1, 2))
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("rk, band", [(1, 6.0), (2, 6.0), (3, 6.0), (2, float("inf")),
                                       (3, float("inf"))])
def test_stages_of_all_fronts_shared_by_the_threads_equal_one_thread(monkeypatch, rk,
                                                                     band) -> None:
    """Several fronts of very different sizes in one propagator: each RK stage lays every
    front's nodes end to end and cuts them into equal shares (a share starts and ends
    inside fronts), and the per-front work (clip, band rebuild, CFL rate, output array,
    re-initialisation every 3 steps) is dealt by the bands' sizes. With 2 and 3 threads
    the fields and time steps equal the one-thread run bit for bit at every step. Catches
    a share that skips or repeats nodes at a front's boundary, a stage that reads another
    front's scratch, and per-front work mixed up between fronts."""
    from pe_ros.core.level_set import front_propagator

    monkeypatch.setattr(front_propagator, "MIN_NODES_PER_THREAD", 200)
    g = Grid.from_box(D128, 21)
    starts = [([60.0, 20.0, 30.0], 18.0), ([70.0, 60.0, 50.0], 6.0), ([25.0, 70.0, 45.0], 30.0)]

    def run(threads: int) -> list:
        s = LevelSetSettings(grid_shape=21, rk_order=rk, band_cells=band, reinit_every=3,
                             threads=threads)
        prop = FrontPropagator(g, HURRICANE, s)
        phis = [prop.initial(np.array(x), r) for x, r in starts]
        speeds = [prop.speed_field(u) for u in (30.0, 15.0, 40.0)]
        out, t = [], 0.0
        for _ in range(8):
            phis, dt = prop.step(phis, speeds, t, 1.0)
            t += dt
            out.append((dt, [p.copy() for p in phis]))
        return out

    one = run(1)
    for threads in (2, 3):
        for (dt1, f1), (dt2, f2) in zip(one, run(threads)):
            assert dt1 == dt2
            for a, b in zip(f1, f2):
                np.testing.assert_array_equal(a, b)


def test_one_compiled_specialisation_serves_every_configuration() -> None:
    """Dense and band, RK1/2/3, ENO2/WENO5, upwind/LF, a steady and an unsteady flow, an
    obstacle, eq. (117)'s speed field per node and the re-initialisation all run the same
    machine code: each 3D kernel holds one signature (a second one means a cold compile of
    seconds more, e.g. a non-contiguous or float32 array, or an int where a float goes)."""
    from pe_ros.core.domain import DiskObstacle, obstacle_distance
    from pe_ros.core.level_set import kernels_3d, narrow_band_3d, reinitialization_3d

    g = Grid.from_box(CUBE, 17)
    od = obstacle_distance((DiskObstacle((0.5, 0.0, 0.0), 0.2),), g.points)
    unsteady = build_flow("uniform_time_varying", {"velocity": ["0.4*cos(t)", "0.2", "0"]})
    for band in (float("inf"), 6.0):
        for flow, obstacle in ((UniformFlow(W), None), (unsteady, od), (HURRICANE, None)):
            for scheme, rk, ham in (("eno2", 2, "upwind"), ("weno5", 3, "lax_friedrichs"),
                                    ("first", 1, "upwind")):
                s = LevelSetSettings(grid_shape=17, scheme=scheme, rk_order=rk, hamiltonian=ham,
                                     band_cells=band, reinit_every=2)
                prop = FrontPropagator(g, flow, s, obstacle)
                phi = prop.initial(X0, 0.3)
                u = np.where(phi < 0.1, 0.5, prop.speed_field(1.0))   # eq. (117)-like field
                for _ in range(3):
                    (phi,), _ = prop.step([phi], [u], 0.1, 0.5)
    # the entry points called from Python (the helpers they call are linked into them)
    kernels = (kernels_3d.stage_3d, kernels_3d.rate_3d, narrow_band_3d.build_band_3d,
               narrow_band_3d.build_band_3d_next, reinitialization_3d.reinit_3d)
    assert [len(k.signatures) for k in kernels] == [1] * len(kernels)


# --- the compiled path against the numpy path --------------------------------------------
def test_compiled_solve_equals_the_numpy_solve_in_the_hurricane() -> None:
    """Dense WENO5 + RK3 in the hurricane (eqs. 123-124) with re-initialisation every 10
    steps: the compiled path and the numpy reference take the same steps and agree within
    1e-11 of the field's scale (measured 2.8e-15 at 33^3: fastmath reassociation and the
    order of the sums differ in the last bits, and WENO5's weights are smooth in the data,
    so those bits do not grow). A difference of the scheme itself (a term, a wall ghost,
    a stage) is O(h^p) of the field, ~1e-3 here."""
    g = Grid.from_box(D128, 25)
    x0 = np.array([60.0, 20.0, 30.0])
    runs = [propagate(HURRICANE, g, x0, 30.0, 0.7, LevelSetSettings(
        grid_shape=25, use_numba=numba)) for numba in (True, False)]
    (fast, n_fast), (ref, n_ref) = runs
    assert n_fast == n_ref > 20
    assert np.max(np.abs(fast - ref)) < 1e-11 * np.max(np.abs(ref))


@pytest.mark.parametrize("band", [np.inf, 0.3])
def test_reinit_3d_is_the_numpy_reinitialisation(band) -> None:
    """Eq. (93): the compiled 3D re-initialisation equals the numpy reference (whole grid
    and on a band, whose outside it leaves alone) and restores the distance to the
    sphere. Catches a wrong ghost at a wall, a wrong sub-cell distance or pseudo-step."""
    g = Grid.from_box(Box((-1.5,) * 3, (1.5,) * 3), 23)
    r = np.linalg.norm(g.points - [0.4, 0.0, 0.0], axis=-1)
    phi = (r - 1.0) * (1.0 + 0.5 * g.points[..., 0] ** 2)   # same zero set, |grad| != 1
    out = reinit_3d(phi.copy(), g.spacing.copy(), 20, band)
    np.testing.assert_allclose(out, reinitialize(phi.copy(), g.spacing, 20, band),
                               atol=1e-12)
    if np.isfinite(band):
        far = np.abs(phi) >= band
        np.testing.assert_array_equal(out[far], phi[far])
    near = (np.abs(r - 1.0) < 0.2) & (np.abs(phi) < band)     # restored where it runs
    assert np.max(np.abs(out - (r - 1.0))[near]) < 0.5 * np.max(np.abs(phi - (r - 1.0))[near])


@pytest.mark.parametrize("flip, threads", [(False, 1), (True, 1), (False, 2), (True, 2)])
def test_band_after_a_reinitialisation_is_the_whole_grid_search(flip, threads,
                                                                 monkeypatch) -> None:
    """After a re-initialisation (which writes nodes off the band too) the next band is
    found from the last band when no node off it changed sign, else by a whole-grid
    search. Every step's band must be the brute-force dilation of the signs of the field
    it steps (an independent method), and fields and bands must equal bit for bit those
    of the old path (a search after every re-initialisation, forced here). ``flip``: a
    re-initialiser that also turns a far corner node negative (a sign change off the band
    that a re-initialiser moving the zero level would make). ``threads=2`` runs the
    per-front work (clip, CFL rate, re-initialisation, the sign check) two fronts at a
    time; the reference is always the one-thread searching run. Catches continuing from the
    last band after such a change (the new interface off the band is never found: the
    corner is missing from the band) and a resumed band whose recycled arrays or scratch
    are stale after the re-initialisation (fields differ from the searching run), and
    per-front work that mixes up fronts or races in the threads."""
    from pe_ros.core.level_set import front_propagator, narrow_band_3d

    def run(force_search: bool, threads: int) -> tuple[list, list, int]:
        searches = [0]
        build = narrow_band_3d.build_band_3d

        def counting(*args):
            searches[0] += 1
            return build(*args)

        monkeypatch.setattr(narrow_band_3d, "build_band_3d", counting)
        if force_search:
            monkeypatch.setattr(front_propagator, "sign_changes_off_band", lambda *a: 1)
        s = LevelSetSettings(grid_shape=25, band_cells=5.0, rk_order=2, reinit_every=3,
                             threads=threads)
        g = Grid.from_box(D128, 25)
        prop = FrontPropagator(g, HURRICANE, s)
        if flip:
            reinit = prop.reinitialize

            def flipping(phi, iterations=None):
                out = reinit(phi, iterations)
                out[0, 0, 0] = -abs(out[0, 0, 0])
                return out

            monkeypatch.setattr(prop, "reinitialize", flipping)
        phis = [prop.initial(np.array([60.0, 20.0, 30.0]), 9.0),
                prop.initial(np.array([50.0, 50.0, 40.0]), 7.0)]
        speeds = [prop.speed_field(30.0), prop.speed_field(20.0)]
        fields, bands, t = [], [], 0.1
        for _ in range(13):
            before = [p.copy() for p in phis]
            phis, dt = prop.step(phis, speeds, t, 2.0)
            t += dt
            for p, b in zip(before, prop._bands3):
                np.testing.assert_array_equal(b.idx, np.flatnonzero(brute_force_band(p, 5)))
            fields.append([p.copy() for p in phis])
            bands.append([(b.idx.copy(), b.box.copy()) for b in prop._bands3])
        monkeypatch.undo()
        return fields, bands, searches[0]

    fields, bands, searches = run(False, threads)
    ref_fields, ref_bands, ref_searches = run(True, 1)
    # 2 fronts: the first step, then 4 re-initialisations (steps 3, 6, 9, 12)
    assert ref_searches == 2 * 5
    # with ``flip`` only the first re-initialisation changes the corner's sign (it stays
    # negative after), so each front searches once more
    assert searches == (4 if flip else 2)
    if flip:
        assert bands[-1][0][0][0] == 0        # the corner's new interface is in the band
    for a, b in zip(fields, ref_fields):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
    for a, b in zip(bands, ref_bands):
        for (i, bx), (j, by) in zip(a, b):
            np.testing.assert_array_equal(i, j)
            np.testing.assert_array_equal(bx, by)
