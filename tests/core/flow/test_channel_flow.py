"""The channel-with-island flow (Fig. 30 substitute) and the game with the island obstacle."""

import numpy as np
import pytest

from pe_ros.core.capture_game.problem import problem_from_arrays
from pe_ros.core.capture_game.solve import solve_capture_game
from pe_ros.core.domain import Domain
from pe_ros.core.flow.channel_flow import ChannelFlow, ChannelParameters, channel_flow
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings
from pe_ros.solvers.reach import grid_shape

ISLAND, RADIUS = np.array([4.5, 1.5]), 0.5


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(7)


def _outside(rng: np.random.Generator, n: int = 200) -> np.ndarray:
    x = rng.uniform([0.0, 0.0], [10.0, 3.0], size=(4 * n, 2))
    return x[np.linalg.norm(x - ISLAND, axis=-1) > RADIUS + 0.05][:n]


def test_cylinder_in_uniform_stream_is_impermeable() -> None:
    # analytic: U (1 - a^2 / z^2) has zero normal velocity on |z| = a (Milne-Thomson 6.22)
    f = ChannelFlow(ChannelParameters(circulation=0.0, images=0))
    th = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    n = np.stack([np.cos(th), np.sin(th)], -1)
    w = f.velocity(ISLAND + (RADIUS + 1e-9) * n, 0.0)
    assert np.max(np.abs(np.sum(w * n, -1))) < 1e-6
    top = f.velocity(ISLAND + [0.0, RADIUS + 1e-9], 0.0)
    assert top == pytest.approx([2.0, 0.0], abs=1e-6)     # 2U at the shoulders


@pytest.mark.parametrize("t", [0.0, 1.3, 7.9])
def test_incompressible_and_solid_island(rng: np.random.Generator, t: float) -> None:
    f = ChannelFlow()
    x = _outside(rng)
    div = np.trace(f.jacobian(x, t, h=1e-5), axis1=-2, axis2=-1)
    assert np.max(np.abs(div)) < 1e-5
    inside = ISLAND + rng.uniform(-0.3, 0.3, size=(20, 2))
    assert np.all(f.velocity(inside, t) == 0.0)
    assert np.max(np.linalg.norm(f.velocity(x, t), axis=-1)) <= f.speed_bound()


def test_unsteady_continuous_and_periodic(rng: np.random.Generator) -> None:
    f = ChannelFlow()
    x = _outside(rng, 50)
    w0, w1 = f.velocity(x, 2.0), f.velocity(x, 2.0 + 1e-6)
    assert np.max(np.abs(w1 - w0)) < 1e-4                 # vortices born with zero strength
    assert not np.allclose(f.velocity(x, 0.0), f.velocity(x, 0.25 * f.period))
    # the street repeats after a shedding period once the vortices are fully grown
    assert np.allclose(f.velocity(x, 30.0), f.velocity(x, 30.0 + f.period), atol=1e-6)


def test_parameters_are_validated() -> None:
    with pytest.raises(ValueError, match="unknown parameter"):
        channel_flow({"colour": "blue"})
    with pytest.raises(ValueError, match="inside the channel"):
        channel_flow({"island_center": [0.2, 1.5]})
    assert channel_flow({"island_center": [4.5, 1.5]}).obstacles[0].radius == 0.5


def _paths_outside(res) -> None:  # type: ignore[no-untyped-def]
    for p in res.paths.values():
        assert np.all(np.linalg.norm(p.positions - ISLAND, axis=-1) > RADIUS), p.agent_id


def test_fig30_game_paths_avoid_the_island() -> None:
    f = ChannelFlow()
    prob = problem_from_arrays(f, f.domain, [(1, 2), (3, 1)], [4.5, 3.0], (6, 1), 1.0,
                               horizon=4.0)
    res = solve_capture_game(prob, LevelSetSettings.fast(grid_shape=grid_shape(
        (0, 0), (10, 3), 101)))
    assert res.captured and res.paths
    _paths_outside(res)


def test_obstacle_forces_a_detour() -> None:
    # still water, island between pursuer and a slow evader: the path goes round the island
    # (off the symmetry axis: on it X_f lies on the shock behind the island, where the two
    # optimal paths meet and backtracking along grad phi is ambiguous - see the docs)
    f = ChannelFlow()
    dom = f.domain
    kw = dict(horizon=4.0)
    args = (dom, [(3.0, 1.5)], 3.0, (6.0, 1.2), 0.5)
    settings = LevelSetSettings.fast(grid_shape=grid_shape((0, 0), (10, 3), 101))
    free = solve_capture_game(problem_from_arrays(UniformFlow([0.0, 0.0]), *args, **kw),
                              settings, classify=False)
    walled = solve_capture_game(problem_from_arrays(UniformFlow([0.0, 0.0]),
                                                    Domain.of(dom, f.obstacles), *args[1:],
                                                    **kw),
                                settings, classify=False)
    assert walled.captured and free.captured
    assert walled.capture_time > free.capture_time
    _paths_outside(walled)


def test_unsteady_flow_on_the_band_only_gives_the_whole_grid_result() -> None:
    """flow_on_band evaluates w only at the band's nodes; the band kernels read nothing
    else, so the game (fronts, arrival, paths, roles) comes out as with w on the whole grid,
    from fewer flow evaluations per point."""

    class Counting(ChannelFlow):
        points = 0

        def velocity(self, x, t):  # type: ignore[no-untyped-def]
            Counting.points += int(np.prod(np.shape(x)[:-1]))
            return super().velocity(x, t)

    f = Counting()
    prob = problem_from_arrays(f, f.domain, [(1, 2), (3, 1)], [4.5, 3.0], (6, 1), 1.0,
                               horizon=4.0)
    settings = LevelSetSettings.fast(grid_shape=grid_shape((0, 0), (10, 3), 101))
    results, points = [], []
    for on_band in (True, False):
        Counting.points = 0
        results.append(solve_capture_game(prob, settings.__class__(
            **{**settings.__dict__, "flow_on_band": on_band})))
        points.append(Counting.points)
    band, whole = results
    assert band.captured and band.capture_time == whole.capture_time
    np.testing.assert_array_equal(band.capture_point, whole.capture_point)
    assert band.roles == whole.roles
    for pid in whole.paths:
        np.testing.assert_array_equal(band.paths[pid].positions, whole.paths[pid].positions)
    assert points[0] < 0.8 * points[1], points
