"""Algorithm 1 (section 2.5): the updated triangulation equals a scipy rebuild."""

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from pe_ros.core.relay.kinetic_delaunay import KineticDelaunay, scipy_triangle_set, triangle_set


@pytest.mark.parametrize("seed", range(6))
def test_random_motions_match_scipy_rebuild(seed: int) -> None:
    """Algorithm 1 itself (not its fallback) equals a scipy rebuild after random motions.

    Bugs caught: a wrong certificate (eq. 30), deletion, flip or insertion leaves a
    triangulation that differs from the rebuild. The step must not have used the scipy
    fallback (``UpdateStats.rebuilt``): a fallback equals the rebuild by construction, so
    an update that always fell back would pass the comparison. Some steps must need the
    removal branch (step 2), or it would go untested here."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 80))
    P = rng.uniform(0, 10, (n, 2))
    kd = KineticDelaunay(P, seed=seed)
    removed = 0
    for _ in range(8):
        k = int(rng.integers(1, n + 1))
        idx = rng.choice(n, k, replace=False)
        P = P.copy()
        P[idx] += rng.normal(0, float(rng.choice([0.02, 0.3, 2.0])), (k, 2))
        st = kd.update(P)
        assert not st.rebuilt and st.moved == k
        removed += st.removed
        assert triangle_set(kd.triangles()) == scipy_triangle_set(P)
        assert kd.is_delaunay()
    assert removed > 0


def test_single_moving_generator_removes_only_itself() -> None:
    rng = np.random.default_rng(42)
    P = rng.uniform(0, 10, (200, 2))
    kd = KineticDelaunay(P)
    removed_total = 0
    for _ in range(30):
        P = P.copy()
        P[17] += rng.normal(0, 0.4, 2)
        st = kd.update(P)
        assert st.moved == 1 and st.removed <= 1 and not st.rebuilt
        removed_total += st.removed
        assert triangle_set(kd.triangles()) == scipy_triangle_set(P)
    assert removed_total > 0            # some steps really needed the removal branch
    nb = kd.neighbours(17)
    from scipy.spatial import Delaunay
    ip, ind = Delaunay(P).vertex_neighbor_vertices
    assert sorted(nb.tolist()) == sorted(ind[ip[17]:ip[18]].tolist())


def test_hull_changes_and_static_step() -> None:
    P = np.array([[0, 0], [4, 0], [4, 4], [0, 4], [2, 2.1], [1, 3]], dtype=float)
    kd = KineticDelaunay(P)
    assert kd.update(P).moved == 0
    P2 = P.copy()
    P2[4] = [9.0, 2.0]                  # an interior point jumps outside the hull
    kd.update(P2)
    assert triangle_set(kd.triangles()) == scipy_triangle_set(P2)
    P3 = P2.copy()
    P3[1] = [2.0, 1.0]                  # a hull vertex moves inside
    kd.update(P3)
    assert triangle_set(kd.triangles()) == scipy_triangle_set(P3)


def test_coincident_and_degenerate_inputs() -> None:
    with pytest.raises(ValueError, match="coincident"):
        KineticDelaunay([[0, 0], [1, 0], [0, 1], [0, 0]])
    with pytest.raises(ValueError, match="n >= 3"):
        KineticDelaunay([[0, 0], [1, 0]])
    kd = KineticDelaunay([[0, 0], [1, 0], [0, 1], [1, 1.1]])
    with pytest.raises(ValueError, match="coincident"):
        kd.update([[0, 0], [1, 0], [0, 1], [0, 1]])
    # every generator moving in a tiny set: documented scipy fallback, still correct
    P = np.array([[0, 0], [1, 0], [0, 1], [1, 1.1]]) + 5.0
    P = P[[3, 2, 1, 0]]
    st = kd.update(P)
    assert triangle_set(kd.triangles()) == scipy_triangle_set(P)
    assert st.moved == 4


def _covers_the_hull_with_every_generator(kd: KineticDelaunay, P: np.ndarray) -> bool:
    """Real triangles all CCW with positive area, summing to the hull's area, and every
    generator a vertex (no point dropped, no flat triangle, no overlap)."""
    tris = kd.triangles()
    a, b, c = P[tris[:, 0]], P[tris[:, 1]], P[tris[:, 2]]
    area = 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
                  - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    return bool(np.all(area > 0) and abs(area.sum() - ConvexHull(P).volume) < 1e-9
                and set(np.unique(tris).tolist()) == set(range(len(P))))


def test_a_generator_landing_on_a_hull_edge_splits_it() -> None:
    """Bug caught (fixed here): a generator moved exactly onto a hull edge was re-inserted
    into the flat triangle (edge, itself): the ghost triangle's "circumcircle" was the open
    half plane, which excludes the edge itself, so the edge was never split. The result was
    not Delaunay, had a zero-area triangle, and differed from scipy, with no rebuild."""
    P = np.array([[0, 0], [2, 0], [4, 0], [4, 4], [0, 4], [1.5, 2.2]], dtype=float)
    kd = KineticDelaunay(P)
    Q = P.copy()
    Q[5] = [3.0, 0.0]                    # onto the hull edge (2, 0) - (4, 0)
    st = kd.update(Q)
    assert not st.rebuilt
    assert kd.is_delaunay() and _covers_the_hull_with_every_generator(kd, Q)
    assert triangle_set(kd.triangles()) == scipy_triangle_set(Q)   # unique here (no 4 cocircular)


def test_deleting_down_to_collinear_generators_falls_back_to_a_rebuild() -> None:
    """Bug caught (fixed here): removing the two moving generators of this step left three
    collinear ones, whose "triangulation" is ghost triangles only; re-insertion then failed
    with a KeyError. Now the step is rebuilt (and says so)."""
    P = [[5.0, 2.0], [0.0, 5.0], [3.0, 1.0], [3.0, 0.0], [6.0, 3.0]]
    Q = np.array([[5.0, 2.0], [6.0, 0.0], [3.0, 2.0], [3.0, 0.0], [6.0, 3.0]])
    kd = KineticDelaunay(P)
    st = kd.update(Q)
    assert st.rebuilt and kd.is_delaunay()
    assert triangle_set(kd.triangles()) == scipy_triangle_set(Q)


def test_collinear_and_cocircular_lattice_motions() -> None:
    """Degenerate inputs on purpose: generators on a 7 x 7 integer lattice (many collinear
    triples, on the hull too, and many cocircular quadruples) jumping to free lattice nodes.

    Reference: the Delaunay property itself (no generator strictly inside a circumcircle)
    plus a valid triangulation of the hull (positive areas summing to the hull area, every
    generator a vertex). With four cocircular points the Delaunay triangulation is not
    unique, so it is not compared with scipy's choice. Before the two fixes above, most of
    these runs ended in a non-Delaunay triangulation or a KeyError."""
    lattice = np.array([[i, j] for i in range(7) for j in range(7)], dtype=float)
    rebuilt = steps = 0
    for seed in range(25):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(5, 30))
        sel = rng.choice(len(lattice), n, replace=False)
        kd = KineticDelaunay(lattice[sel], seed=seed)
        for _ in range(8):
            free = np.setdiff1d(np.arange(len(lattice)), sel)
            m = int(rng.integers(1, 4))
            idx = rng.choice(n, m, replace=False)
            sel = sel.copy()
            sel[idx] = rng.choice(free, m, replace=False)
            st = kd.update(lattice[sel])
            rebuilt += st.rebuilt
            steps += 1
            assert kd.is_delaunay(), (seed, steps)
            assert _covers_the_hull_with_every_generator(kd, lattice[sel]), (seed, steps)
    assert rebuilt < 0.05 * steps        # the fallback stays the exception (measured 2/200)


def test_all_collinear_update_is_refused_and_keeps_the_old_triangulation() -> None:
    """All generators on one line have no triangulation: ``ValueError``. Bug caught: the
    failed step used to leave the structure half rebuilt (the new points, no triangles)."""
    with pytest.raises(ValueError, match="collinear"):
        KineticDelaunay([[0, 0], [1, 0], [2, 0], [3, 0]])
    P = np.array([[0, 0], [3, 0], [0, 2], [2, 3], [1, 1]], dtype=float)
    kd = KineticDelaunay(P)
    before = triangle_set(kd.triangles())
    with pytest.raises(ValueError, match="collinear"):
        kd.update(np.stack([np.arange(5.0), np.zeros(5)], axis=1))
    assert triangle_set(kd.triangles()) == before and kd.is_delaunay()
    np.testing.assert_array_equal(kd.points, P)
    Q = P.copy()
    Q[4] = [1.5, 1.2]
    assert not kd.update(Q).rebuilt and triangle_set(kd.triangles()) == scipy_triangle_set(Q)
