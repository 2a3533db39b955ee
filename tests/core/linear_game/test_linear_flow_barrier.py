"""Barriers and capture/escape zones of section 3.4, checked against the reachable-set value."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.linear_game.linear_flow_barrier import (
    capture_zones,
    compute_barriers,
    relative_grid,
)
from pe_ros.core.linear_game.linear_flow_game import LinearGameProblem
from pe_ros.core.linear_game.linear_flow_value import MinTimeValue
from tests.core.linear_game.test_linear_flow_game import paper_problem

# Section 3.4 text: which barriers survive. Case 3: the text says P1, P3 run "inside B";
# here they leave the circle tangentially by < 4e-5 m and re-enter it at tau = 0.21 s, so
# under the cutting rule they are cut almost at once (recorded in docs/linear_flow_game.md).
TEXT_STATUS = {
    1: ("discarded", "open", "discarded", "open"),
    2: ("cut", "discarded", "cut", "discarded"),
    3: ("cut", "open", "cut", "open"),
    4: ("open", "open", "open", "open"),
}
TEXT_SEPARATES = {1: False, 2: True, 3: False, 4: False}
WINDOW = {1: 0.5, 2: 0.15, 3: 0.5, 4: 0.5}


@pytest.fixture(scope="module", params=[1, 2, 3, 4])
def case(request: pytest.FixtureRequest) -> int:
    return request.param


def test_barrier_validity_and_separation_follow_the_text(case: int) -> None:
    p = paper_problem(case)
    bs = compute_barriers(p, tau_max=10.0)
    assert tuple(b.status for b in bs.barriers) == TEXT_STATUS[case]
    assert bs.separates is TEXT_SEPARATES[case]
    for b in bs.barriers:
        r = np.linalg.norm(b.x, axis=-1)
        assert r.min() >= p.l * (1 - 1e-9)  # no kept barrier point lies inside B
        if b.status == "cut":
            assert r[-1] == pytest.approx(p.l, abs=1e-10)  # cut exactly on the circle
    if case == 3:
        cut = [b for b in bs.barriers if b.status == "cut"]
        assert all(np.linalg.norm(b.x, axis=-1).max() - p.l < 4e-5 for b in cut)
        assert all(b.tau_end == pytest.approx(0.211, abs=2e-3) for b in cut)


def test_zones_from_paths_agree_with_reachable_set_value(case: int) -> None:
    p = paper_problem(case)
    hw, n = WINDOW[case], 31
    zones = capture_zones(p, half_width=hw, resolution=n, tau_max=10.0, dtau=0.02)
    assert zones.method == ("barriers" if TEXT_SEPARATES[case] else "characteristics")
    _, _, X, Y = relative_grid(hw, n)
    value = MinTimeValue.from_problem(p, horizon=10.0, n_time=301, n_angle=96)
    brute = np.isfinite(value.times(np.stack([X, Y], -1))) & zones.outside
    assert np.mean(brute[zones.outside] == zones.capture[zones.outside]) >= 0.99
    total = zones.capture_area + zones.escape_area
    assert total == pytest.approx((2 * hw) ** 2 - np.pi * p.l ** 2, rel=0.05)
    if case == 1:  # text: "the whole state space is a capture zone"
        assert zones.escape_area == 0.0
    else:  # text: cases 2-4 have escape zones
        assert zones.escape_area > 0.1 * total


def test_barrier_and_path_sweeps_agree_where_barriers_separate() -> None:
    p = paper_problem(2)
    a = capture_zones(p, half_width=0.15, resolution=41, method="barriers")
    b = capture_zones(p, half_width=0.15, resolution=41, method="characteristics",
                      tau_max=5.0, dtau=0.01)
    assert a.capture.sum() > 10
    assert np.mean(a.capture == b.capture) >= 0.99
    with pytest.raises(ValueError, match="do not separate"):
        capture_zones(paper_problem(4), resolution=11, method="barriers")


def test_no_usable_part_means_everything_escapes() -> None:
    z = capture_zones(LinearGameProblem(np.array([[10.0, 3.0], [3.0, 10.0]])), resolution=21)
    assert z.method == "none" and z.capture_area == 0.0 and z.escape_area > 0
