"""The compiled snapshot store of :class:`.optimal_paths.Snapshots` against the numpy one.

``Snapshots.append`` keeps the box of the nodes below the float32 field's maximum, the
box's values and that maximum (the path snapshots of eqs. 99-102). It is computed by one
compiled pass; :func:`_reference` below is the numpy code it replaced (cast, max,
``nonzero`` over the grid). Every stored box, part and top must be the reference's bit for
bit, and ``snaps[k]`` the float32 field.
"""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.capture_game import optimal_paths as op
from pe_ros.core.capture_game.optimal_paths import FieldHistory, Snapshots
from pe_ros.core.level_set.grid import Grid


def _reference(values: np.ndarray) -> tuple[tuple[slice, ...], np.ndarray, np.float32]:
    """The store as it was (numpy): the reference."""
    v = np.asarray(values).astype(np.float32)
    top = v.max() if v.size else np.float32(0.0)
    below = np.nonzero(v < top)
    if not np.isfinite(top):
        box = tuple(slice(0, n) for n in v.shape)
    elif below[0].size == 0:
        box = tuple(slice(0, 0) for _ in v.shape)
    else:
        box = tuple(slice(int(ix.min()), int(ix.max()) + 1) for ix in below)
    return box, np.ascontiguousarray(v[box]), top


def _assert_stored_like_reference(f: np.ndarray) -> None:
    snaps = Snapshots(np.shape(f))
    snaps.append(f)
    (box, part, top), = snaps._boxes
    rbox, rpart, rtop = _reference(f)
    assert box == rbox
    assert part.dtype == rpart.dtype == np.float32
    assert part.shape == rpart.shape and part.flags.c_contiguous
    assert part.tobytes() == rpart.tobytes()
    assert type(top) is type(rtop) and top.tobytes() == rtop.tobytes()
    full = np.asarray(f).astype(np.float32)
    assert snaps[0].shape == full.shape and snaps[0].tobytes() == full.tobytes()


def _sphere(n: int, r: float, clamp: float) -> np.ndarray:
    x = np.linspace(-1.0, 1.0, n)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    d = np.sqrt((X - 0.1) ** 2 + (Y + 0.05) ** 2 + Z ** 2) - r
    return np.clip(d, -clamp * (x[1] - x[0]), clamp * (x[1] - x[0]))


@pytest.mark.parametrize("shape", [(13,), (9, 14), (7, 8, 9), (1, 1, 1), (1, 12), (5, 1, 6)])
def test_random_fields_are_stored_as_the_reference(shape: tuple[int, ...]) -> None:
    """Random fields clamped at a random level (a box anywhere, often a few nodes), in
    float64 and float32, with +inf, -inf and NaN sprinkled in, and constant fields."""
    rng = np.random.default_rng(7)
    for _ in range(150):
        f = np.minimum(rng.normal(size=shape), rng.uniform(-1.0, 2.5))
        for g in (f, f.astype(np.float32)):
            _assert_stored_like_reference(g)
        mask = rng.random(shape) < 0.04
        for bad in (np.inf, -np.inf, np.nan):
            g = f.copy()
            g[mask] = bad
            _assert_stored_like_reference(g)
        g = f.copy()
        g[mask] = np.inf
        g[rng.random(shape) < 0.04] = np.nan
        _assert_stored_like_reference(g)
    for c in (0.3, -2.0, np.inf, -np.inf, np.nan, 0.0, -0.0):
        _assert_stored_like_reference(np.full(shape, c))


def test_clamped_and_dense_sphere_fields_in_3d() -> None:
    """The band's field (a clamped signed distance: small, half and most of the grid) and
    a dense one (no clamp: the box is the whole grid)."""
    for r in (0.05, 0.4, 0.9):
        f = _sphere(41, r, 5.0)
        _assert_stored_like_reference(f)
        _assert_stored_like_reference(-f)          # the inside clamped, the outside flat
    _assert_stored_like_reference(_sphere(41, 0.4, 1e9))
    f = _sphere(41, 0.4, 5.0)
    snaps = Snapshots(f.shape)
    snaps.append(f)
    assert snaps._boxes[0][1].nbytes < 0.5 * f.astype(np.float32).nbytes


def test_the_maximum_rising_during_the_scan_resets_the_box_to_the_prefix() -> None:
    """A new maximum at any node (every node before it is then below): rising ramps, one
    peak at each position, in 1D, 2D and 3D (the prefix box of the compiled pass)."""
    for shape in ((6,), (4, 5), (3, 4, 5)):
        size = int(np.prod(shape))
        _assert_stored_like_reference(np.arange(size, dtype=float).reshape(shape))
        for q in range(size):
            f = np.zeros(size)
            f[q] = 1.0
            _assert_stored_like_reference(f.reshape(shape))
            f[: q + 1] = np.linspace(-1.0, 1.0, q + 1)
            _assert_stored_like_reference(f.reshape(shape))
            g = np.full(size, 2.0)
            g[q] = 1.0                                  # one node below, the rest the top
            _assert_stored_like_reference(g.reshape(shape))


def test_float32_rounding_and_overflow_are_the_casts() -> None:
    """Values that differ in float64 but not in float32 are the top alike; values beyond
    float32's range become inf (the whole grid is kept; numpy's cast warns, the compiled
    one does not)."""
    top = 1.0 + 2.0 ** -30                       # rounds to 1.0f
    f = np.full((5, 6, 7), 1.0)
    f[2, 3, 4] = top
    f[1, 1, 1] = 1.0 - 2.0 ** -20                # below in float32 too
    _assert_stored_like_reference(f)
    with np.errstate(over="ignore"):    # numpy's cast warns of it, the compiled one not
        f[4, 0, 6] = 1e39
        _assert_stored_like_reference(f)
        f[4, 0, 6] = -1e39
        _assert_stored_like_reference(f)


def test_other_layouts_dtypes_and_dimensions_take_the_reference() -> None:
    rng = np.random.default_rng(2)
    f = np.minimum(rng.normal(size=(6, 7, 8)), 0.5)
    for g in (np.asfortranarray(f), f[:, ::2], f.astype(np.float16), (f * 10).astype(int),
              f.reshape(2, 3, 7, 8), np.zeros((0, 4)), f.astype(">f8")):
        _assert_stored_like_reference(g)


def test_the_compiled_pass_stores_the_band_field_without_the_numpy_reference(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The 2D and 3D float fields of a solve take the compiled pass (the numpy store is
    not called), NaN and a zero maximum the reference."""
    calls = []
    crop = Snapshots._crop

    def counted(values: np.ndarray) -> tuple:
        calls.append(1)
        return crop(values)

    monkeypatch.setattr(Snapshots, "_crop", staticmethod(counted))
    f = _sphere(33, 0.3, 5.0)
    for g in (f, f.astype(np.float32), f[10], f[:, 10].copy()):
        Snapshots(g.shape).append(g)
    assert not calls
    nan = f.copy()
    nan[3, 3, 3] = np.nan
    Snapshots(f.shape).append(nan)
    Snapshots(f.shape).append(np.minimum(f, 0.0))
    assert len(calls) == 2
    lim = np.empty(6, dtype=np.int64)
    assert op._scan_box(f, lim) == np.float32(f.max())


def test_histories_of_one_round_share_the_stored_boxes() -> None:
    """``shared``: the same field array stored in two histories at one time is scanned
    once and its box shared; every snapshot is the one stored without the memo."""
    rng = np.random.default_rng(5)
    g = Grid((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (9, 10, 11))
    a, b, plain_a, plain_b = (FieldHistory(g) for _ in range(4))
    for t in (0.0, 0.5, 1.0):
        p1, p2 = (np.minimum(rng.normal(size=g.shape), 0.8) for _ in range(2))
        e1, e2 = (np.minimum(rng.normal(size=g.shape), 0.3) for _ in range(2))
        shared: dict = {}
        a.append(t, {"P1": p1, "P2": p2, "E1": e1}, shared)
        b.append(t, {"P1": p1, "P2": p2, "E2": e2}, shared)
        plain_a.append(t, {"P1": p1, "P2": p2, "E1": e1})
        plain_b.append(t, {"P1": p1, "P2": p2, "E2": e2})
        assert len(shared) == 4
    for h, plain in ((a, plain_a), (b, plain_b)):
        for k, snaps in h.fields.items():
            for q in range(3):
                assert snaps[q].tobytes() == plain.fields[k][q].tobytes()
                assert snaps._boxes[q][0] == plain.fields[k]._boxes[q][0]
    assert a.fields["P1"]._boxes[1][1] is b.fields["P1"]._boxes[1][1]
    assert a.fields["E1"]._boxes[1][1] is not b.fields["E2"]._boxes[1][1]
    other = p1.copy()        # a memo entry under its id but for another object: unused
    fake = (object(), a.fields["E1"]._boxes[0])
    h = FieldHistory(g)
    h.append(2.0, {"P1": other}, {id(other): fake})
    assert h.fields["P1"]._boxes[0] is not fake[1]
    assert h.fields["P1"][0].tobytes() == p1.astype(np.float32).tobytes()
