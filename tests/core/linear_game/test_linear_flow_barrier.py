"""Barriers and capture/escape zones of section 3.4.

Three kinds of assertion, kept apart:

* checks against independent methods: the RPE (eqs. 72-75) integrated here by DOP853 with
  an event for the re-entry into B, and the reachable-set value function of
  ``linear_flow_value.py`` (support functions, no characteristics) for the zones and for
  which side of a barrier is capturable;
* what the text of section 3.4 states, where we agree with it;
* named deviations from the text (also in docs/linear_flow_game.md): case 3's P1/P3
  barriers, which the text calls "inside B" and discards, leave the circle by 3.7e-5 m
  and are cut at tau = 0.211 s; case 4's four barriers, which the text says "separate the
  state space", are open (they reach infinity), so ``BarrierSet.separates`` (every valid
  barrier closed by the circle) is False and the zones come from the optimal trajectories.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pe_ros.core.linear_game.linear_flow_barrier import (
    BarrierSet,
    capture_zones,
    compute_barriers,
    relative_grid,
)
from pe_ros.core.linear_game.linear_flow_game import LinearGameProblem
from pe_ros.core.linear_game.linear_flow_value import MinTimeValue
from tests.core.linear_game.test_linear_flow_game import paper_problem

# Section 3.4, barrier by barrier (P1..P4): "discarded" (inside B), "cut" (meets C again;
# the part after the intersection is discarded), "valid" (the text says no more).
TEXT_STATUS = {
    1: ("discarded", "valid", "discarded", "valid"),
    2: ("cut", "discarded", "cut", "discarded"),
    3: ("discarded", "valid", "discarded", "valid"),
    4: ("valid", "valid", "valid", "valid"),
}
# "They separate the state space into two capture zones and two escape zones" (case 4);
# "the barrier separates the capture zone from the escape zone" (case 2); cases 1 and 3
# "fail to separate" / "fail to divide the state space".
TEXT_SEPARATES = {1: False, 2: True, 3: False, 4: True}
# Deviations (see the module docstring): (case, barrier index) -> our status.
DEVIATING_STATUS = {(3, 0): "cut", (3, 2): "cut"}
DEVIATING_SEPARATES = {4: False}
WINDOW = {1: 0.5, 2: 0.15, 3: 0.5, 4: 0.5}


@pytest.fixture(scope="module", params=[1, 2, 3, 4])
def case(request: pytest.FixtureRequest) -> int:
    return request.param


@functools.cache
def barriers(case: int) -> BarrierSet:
    """The four barriers of a section 3.4 case (shared by the tests of this module)."""
    return compute_barriers(paper_problem(case), tau_max=10.0)


def _rpe_reentry(problem: LinearGameProblem, s: float) -> tuple[float, float, Callable]:
    """Re-entry time into B, largest excursion outside C and the path ``x(tau)`` of the RPE
    from ``l (cos s, sin s)``: eqs. (72)-(75) integrated by DOP853 (rtol 1e-12) with a
    terminal event on |x| = l crossed inwards. Independent of the module's exponential
    integrator and of its bisection for the crossing."""
    A, k, l = problem.A, problem.k, problem.l  # noqa: E741 - the paper's symbol

    def rhs(_tau: float, y: np.ndarray) -> np.ndarray:
        V = y[2:]
        return np.concatenate([k * V / math.hypot(*V) - A @ y[:2], A.T @ V])

    def reentry(_tau: float, y: np.ndarray) -> float:
        return math.hypot(y[0], y[1]) - l

    reentry.terminal, reentry.direction = True, -1      # type: ignore[attr-defined]
    c = np.array([math.cos(s), math.sin(s)])
    sol = solve_ivp(rhs, (0.0, 5.0), np.concatenate([l * c, c]), method="DOP853",
                    rtol=1e-12, atol=1e-15, events=reentry, dense_output=True)
    tau = float(sol.t_events[0][0])
    x = sol.sol(np.linspace(0.0, tau, 20001))[:2].T
    return tau, float(np.linalg.norm(x, axis=1).max() - l), lambda t: sol.sol(t)[:2].T


def test_barrier_validity_follows_the_text_except_the_named_deviation(case: int) -> None:
    """Validity rules of section 3.4 (discard, cut at C, open). Bugs caught: the sign of
    the boundary curvature misread (a discarded barrier kept or a valid one dropped), a
    barrier that re-enters B not cut. The only disagreement allowed is case 3's P1/P3
    (module docstring; quantified in the next test)."""
    p = paper_problem(case)
    bs = barriers(case)
    for i, (b, text) in enumerate(zip(bs.barriers, TEXT_STATUS[case], strict=True)):
        if (case, i) in DEVIATING_STATUS:
            assert text == "discarded" and b.status == DEVIATING_STATUS[(case, i)]
        elif text == "valid":
            assert b.status in ("open", "cut")
        else:
            assert b.status == text
        r = np.linalg.norm(b.x, axis=-1)
        assert r.min() >= p.l * (1 - 1e-9)  # no kept barrier point lies inside B
        if b.status == "cut":
            assert r[-1] == pytest.approx(p.l, abs=1e-10)  # cut exactly on the circle


@pytest.mark.parametrize("case_number", [2, 3])
def test_cut_barriers_end_where_an_independent_integration_re_enters_B(
        case_number: int) -> None:
    """Where a barrier is cut, and how far it leaves the circle, against DOP853 with an
    event (above). Bugs caught: the crossing refined in the wrong step, or by the wrong
    root, a cut point not on the path, a barrier path off the RPE. Measured: tau agrees to
    4e-12 s; the sampled excursion is 3e-11 m (case 3) and 1.5e-8 m (case 2) below the
    dense reference's, as sampling every 2 ms allows.

    Deviation from the text (case 3): P1/P3 are "inside B" in the text; here they leave C,
    by 3.69e-5 m, and re-enter at tau = 0.2106 s. The sign is the boundary curvature's
    (1.34e-3 l^2 > 0, tested in test_linear_flow_game.py). The last lines pin the values
    that docs/linear_flow_game.md quotes (a documentation pin, on the reference's values)."""
    p = paper_problem(case_number)
    cut = [b for b in barriers(case_number).barriers if b.status == "cut"]
    assert len(cut) == 2
    for b in cut:
        tau, excursion, path = _rpe_reentry(p, b.s)
        assert b.tau_end == pytest.approx(tau, abs=1e-9)
        np.testing.assert_allclose(b.x, path(b.tau), rtol=0, atol=1e-9)   # the whole path
        # the module's points are 2 ms apart: its largest excursion is at most the true one
        sampled = np.linalg.norm(b.x, axis=-1).max() - p.l
        assert excursion - 1e-7 <= sampled <= excursion + 1e-12
        if case_number == 3:      # documentation pin: "3.7e-5 m", "tau = 0.211 s"
            assert round(excursion, 6) == 3.7e-5 and round(tau, 3) == 0.211
        else:                     # documentation pin: "cut at tau = 1.596 s"
            assert round(tau, 3) == 1.596


def test_valid_barriers_bound_the_capture_zone_as_the_value_function_sees_it(
        case: int) -> None:
    """A barrier is the boundary of the capture zone (semipermeable: eq. 60). Independent
    check with the reachable-set value: at 20 points of every valid barrier (outside the
    circle by 5 mm, inside the window), the points 2 mm to either side along the normal
    are capturable on one side only (cases 2-4: every valid barrier; measured 20/20 each)
    and on both sides in case 1 (whole plane capture, the text: the barriers "fail to
    separate"). Bugs caught: a wrong RPE (sign of A, of the costate, a wrong BUP) gives a
    curve that is not the zone boundary.

    Deviation from the text (case 4): the text says the four barriers separate the state
    space into two capture and two escape zones; this test confirms that they bound the
    zones. They are open (they reach infinity), and ``separates`` means "every valid
    barrier closed by the circle", so it is False for case 4 and the zones are computed by
    the sweep of optimal trajectories (the same zones: next test)."""
    p = paper_problem(case)
    bs = barriers(case)
    assert bs.separates is DEVIATING_SEPARATES.get(case, TEXT_SEPARATES[case])
    value = MinTimeValue.from_problem(p, horizon=10.0, n_time=301, n_angle=96)
    tested = 0
    for b in bs.barriers:
        if not b.valid:
            continue
        r = np.linalg.norm(b.x, axis=-1)
        keep = np.nonzero((r > p.l + 0.005) & (np.abs(b.x).max(axis=-1) < WINDOW[case]))[0]
        if keep.size == 0:      # case 3's P1/P3: 3.7e-5 m from the circle
            continue
        sel = keep[np.linspace(0, keep.size - 1, min(20, keep.size)).astype(int)]
        d = np.gradient(b.x, axis=0)[sel]
        normal = np.stack([-d[:, 1], d[:, 0]], -1) / np.linalg.norm(d, axis=-1)[:, None]
        plus = np.isfinite(value.times(b.x[sel] + 0.002 * normal))
        minus = np.isfinite(value.times(b.x[sel] - 0.002 * normal))
        if case == 1:
            assert plus.all() and minus.all()
        else:
            np.testing.assert_array_equal(plus, ~minus)
        tested += 1
    assert tested == (2 if case in (1, 2, 3) else 4)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return 1.0 if union == 0 else np.count_nonzero(a & b) / union


def test_zones_match_the_value_function_by_intersection_over_union(case: int) -> None:
    """Capture cells (barrier polygons in case 2, the sweep of optimal trajectories in 1, 3,
    4) against capture by the reachable-set value function within 10 s (the same cells as
    with 20 s on these windows, checked). Intersection over union of the capture cells and
    of the escape cells >= 0.95: a zone 20 % too small or too large has IoU <= 0.83 and
    fails, which the former ">= 99 % of all cells agree" let through in case 2 (28 capture
    cells of 961). Measured: IoU = 1 in all four cases on this 31 x 31 grid.

    Text statements: case 1 "the whole state space is a capture zone", cases 2-4 have
    escape zones (case 2: "the capture zone is very small"). The total area is the window
    minus B up to the node-counting error of the circle (bug: wrong cell weights)."""
    p = paper_problem(case)
    hw, n = WINDOW[case], 31
    zones = capture_zones(p, half_width=hw, resolution=n, tau_max=10.0, dtau=0.02)
    assert zones.method == ("barriers" if case == 2 else "characteristics")
    _, _, X, Y = relative_grid(hw, n)
    value = MinTimeValue.from_problem(p, horizon=10.0, n_time=301, n_angle=96)
    reference = np.isfinite(value.times(np.stack([X, Y], -1))) & zones.outside
    assert _iou(zones.capture, reference) >= 0.95
    assert _iou(zones.outside & ~zones.capture, zones.outside & ~reference) >= 0.95
    total = zones.capture_area + zones.escape_area
    assert total == pytest.approx((2 * hw) ** 2 - np.pi * p.l ** 2, rel=0.05)
    if case == 1:
        assert zones.escape_area == 0.0
    else:
        assert zones.escape_area > 0.1 * total
        assert case != 2 or zones.capture_area < 0.1 * total


def test_barrier_and_path_sweeps_agree_where_barriers_separate() -> None:
    """Case 2 both ways: barrier polygons and the sweep of optimal trajectories, IoU of
    the capture cells >= 0.95 (a 20 % error fails). Bugs caught: a polygon closed along
    the wrong arc of C, a sweep that misses the thin ends of the zone."""
    p = paper_problem(2)
    a = capture_zones(p, half_width=0.15, resolution=41, method="barriers")
    b = capture_zones(p, half_width=0.15, resolution=41, method="characteristics",
                      tau_max=5.0, dtau=0.01)
    assert a.capture.sum() > 10
    assert _iou(a.capture, b.capture) >= 0.95
    with pytest.raises(ValueError, match="do not separate"):
        capture_zones(paper_problem(4), resolution=11, method="barriers")


def test_no_usable_part_means_everything_escapes() -> None:
    """Prop. 3.1 (zeta < -1): no barrier, no capture zone. Bug caught: a sweep started
    from an empty usable part."""
    z = capture_zones(LinearGameProblem(np.array([[10.0, 3.0], [3.0, 10.0]])), resolution=21)
    assert z.method == "none" and z.capture_area == 0.0 and z.escape_area > 0
