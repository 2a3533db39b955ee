"""Algorithm 1 (section 2.5): the updated triangulation equals a scipy rebuild."""

import numpy as np
import pytest

from pe_ros.core.relay.kinetic_delaunay import KineticDelaunay, scipy_triangle_set, triangle_set


@pytest.mark.parametrize("seed", range(6))
def test_random_motions_match_scipy_rebuild(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 80))
    P = rng.uniform(0, 10, (n, 2))
    kd = KineticDelaunay(P, seed=seed)
    for _ in range(8):
        k = int(rng.integers(1, n + 1))
        idx = rng.choice(n, k, replace=False)
        P = P.copy()
        P[idx] += rng.normal(0, float(rng.choice([0.02, 0.3, 2.0])), (k, 2))
        kd.update(P)
        assert triangle_set(kd.triangles()) == scipy_triangle_set(P)
        assert kd.is_delaunay()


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
