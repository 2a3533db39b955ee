"""ZVD polygons (Prop. 2.1) against an independent grid labelling by least eq. (7) time."""

import numpy as np
import pytest

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import AffineFlow, UniformFlow, UniformTimeVaryingFlow
from pe_ros.core.relay.zermelo_voronoi import (
    ZermeloVoronoiDiagram,
    arrival_time_labels,
    polygon_area,
    voronoi_neighbours,
)

CH2_WIND = UniformTimeVaryingFlow(["-0.2 - 0.2*cos(t)", "0.3"], speed_bound=0.5)
DOMAIN = Box((-2.0, -2.0), (12.0, 12.0))


@pytest.fixture(scope="module")
def generators() -> np.ndarray:
    return np.random.default_rng(11).uniform(0, 10, (9, 2))


def _near_label_change(lab: np.ndarray, k: int) -> np.ndarray:
    near = np.zeros(lab.shape, dtype=bool)
    for dy in range(-k, k + 1):
        for dx in range(-k, k + 1):
            near |= np.roll(np.roll(lab, dy, 0), dx, 1) != lab
    return near


@pytest.mark.parametrize("t_k", [0.0, 2.7])
def test_polygons_agree_with_grid_labelling(generators: np.ndarray, t_k: float) -> None:
    zvd = ZermeloVoronoiDiagram(generators, 1.2, CH2_WIND, t_k, domain=DOMAIN)
    xs = ys = np.linspace(-1.95, 11.95, 70)
    lab, _ = arrival_time_labels(generators, 1.2, CH2_WIND, t_k, xs, ys)
    gx, gy = np.meshgrid(xs, ys)
    loc = zvd.locate(np.stack([gx.ravel(), gy.ravel()], 1)).reshape(lab.shape)
    assert np.all(loc >= 0)
    wrong = loc != lab
    assert not np.any(wrong & ~_near_label_change(lab, 1))
    assert wrong.mean() < 0.002
    # the cells tile the domain
    assert sum(polygon_area(c) for c in zvd.cells) == pytest.approx(14.0 * 14.0, rel=1e-9)


def test_wind_moves_the_cells_away_from_ordinary_voronoi(generators: np.ndarray) -> None:
    zvd = ZermeloVoronoiDiagram(generators, 1.2, UniformFlow([0.45, 0.0]), 0.0,
                                domain=DOMAIN)
    xs = ys = np.linspace(-1.95, 11.95, 50)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], 1)
    euclid = np.argmin(np.linalg.norm(pts[None] - generators[:, None], axis=-1), axis=0)
    assert np.mean(zvd.locate(pts) != euclid) > 0.05      # ordinary VD would be wrong here
    assert np.mean(zvd.locate(pts) != zvd.nearest_generator(pts)) < 0.01


def test_eq_3_normalisation_u_bar_1_t_0() -> None:
    # with u_bar = 1 and t_k = 0 the map is eq. (3) verbatim: X + int_0^{|X - P_i|} w
    P = np.array([[0.0, 0.0], [3.0, 1.0], [1.0, 4.0], [5.0, 5.0]])
    zvd = ZermeloVoronoiDiagram(P, 1.0, CH2_WIND, 0.0)
    X = np.array([2.0, -1.0])
    np.testing.assert_allclose(zvd.transform(1, X),
                               X + CH2_WIND.displacement(0.0, np.linalg.norm(X - P[1])),
                               atol=1e-11)


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="coincident"):
        ZermeloVoronoiDiagram([[0, 0], [1, 1], [0, 0]], 1.2, CH2_WIND, 0.0)
    with pytest.raises(ValueError, match="exceed the flow bound"):
        ZermeloVoronoiDiagram([[0, 0], [1, 1]], 0.5, CH2_WIND, 0.0)
    with pytest.raises(ValueError, match="depends on X"):
        ZermeloVoronoiDiagram([[0, 0], [1, 1]], 1.2, AffineFlow(np.eye(2)), 0.0)


def test_target_outside_the_domain_is_labelled_minus_one(generators: np.ndarray) -> None:
    zvd = ZermeloVoronoiDiagram(generators, 1.2, CH2_WIND, 0.0, domain=DOMAIN)
    out = np.array([[50.0, 50.0]])
    assert zvd.locate(out).tolist() == [-1]
    assert 0 <= zvd.nearest_generator(out)[0] < len(generators)   # eq. (7) works anywhere


def test_few_generators_and_neighbours() -> None:
    nb = voronoi_neighbours([[0, 0], [1, 0], [0, 1]])
    assert [sorted(x.tolist()) for x in nb] == [[1, 2], [0, 2], [0, 1]]
    zvd = ZermeloVoronoiDiagram([[0.0, 0.0], [4.0, 0.0]], 1.2, CH2_WIND, 0.0,
                                domain=Box((-5.0, -5.0), (9.0, 5.0)))
    assert sum(polygon_area(c) for c in zvd.cells) == pytest.approx(140.0, rel=1e-9)


def test_graph_labelling_for_space_dependent_flow_matches_exact_when_uniform() -> None:
    P = np.array([[1.0, 1.0], [8.0, 2.0], [4.0, 8.0]])
    xs = ys = np.linspace(0, 10, 26)
    flow = UniformFlow([0.3, -0.2])
    exact, T_exact = arrival_time_labels(P, 1.2, flow, 0.0, xs, ys)

    class Wrapped(AffineFlow):          # the same flow, but declared space-dependent
        is_uniform = False

    lab, T = arrival_time_labels(P, 1.2, Wrapped(np.zeros((2, 2)) + 1e-300, [0.3, -0.2]),
                                 0.0, xs, ys)
    assert np.mean(lab != exact) < 0.05
    assert np.all(T >= T_exact - 1e-9) and np.all(T <= T_exact * 1.05 + 0.05)
    # and it runs on a genuinely space-dependent flow
    lab2, _ = arrival_time_labels(P, 1.2, AffineFlow(0.05 * np.array([[0, -1], [1, 0]])),
                                  0.0, xs, ys)
    assert set(np.unique(lab2)) == {0, 1, 2}
