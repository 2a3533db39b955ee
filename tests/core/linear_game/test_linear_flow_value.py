"""Value (time to capture), optimal play and the live check of the linear-flow game."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pe_ros.core.linear_game.linear_flow_barrier import capture_zones
from pe_ros.core.linear_game.linear_flow_game import (
    optimal_hamiltonian,
    retrogressive_paths,
    usable_part,
)
from pe_ros.core.linear_game.linear_flow_value import (
    MinTimeValue,
    assess_encounter,
    optimal_strategy,
    pure_pursuit,
    random_heading,
    simulate_game,
)
from tests.core.linear_game.test_linear_flow_game import paper_problem

# Section 3.4: initial positions of Figs. 16(b)-20(b), (x_E(0), x_P(0)).
TEXT_START = {
    1: ([-0.764, 0.337], [-0.524, 0.336]),
    2: ([-0.20, 0.683], [-0.230, 0.579]),
    3: ([0.785, 0.499], [0.926, 0.747]),
    4: ([0.951, -0.852], [1.265, -1.165]),
}


@pytest.fixture(scope="module")
def values() -> dict[int, MinTimeValue]:
    return {c: MinTimeValue.from_problem(paper_problem(c), horizon=10.0, n_time=401,
                                         n_angle=128) for c in (1, 2, 3, 4)}


def test_uniform_flow_value_is_distance_over_closing_speed() -> None:
    # J = 0 (uniform flow): classical result t_c = (|x| - l) / (v_P - v_E)
    rng = np.random.default_rng(7)
    for _ in range(5):
        xp, xe = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        res = assess_encounter(xp, xe, rng.normal(size=2), np.zeros((2, 2)), pursuer_speed=1.0,
                               evader_speed=0.9, capture_radius=0.1)
        expected = (np.linalg.norm(xe - xp) - 0.1) / 0.1
        assert res.capture and res.capture_time == pytest.approx(expected, abs=2e-3)
        d = (xe - xp) / np.linalg.norm(xe - xp)
        assert math.cos(res.heading - math.atan2(d[1], d[0])) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("case", [1, 2, 3, 4])
def test_value_equals_retrograde_time_on_optimal_paths(case: int, values) -> None:
    p, v = paper_problem(case), values[case]
    up = usable_part(p)
    a, b = up.arcs[0]
    s = a + np.array([0.3, 0.5, 0.7]) * ((b - a) % (2 * math.pi))
    paths = retrogressive_paths(p, s, 1.0, dtau=0.01)
    for i in range(s.size):
        for j in (5, 10, 20):  # early on, before paths of other start points cross in
            res = v.evaluate(paths.x[i, j])
            assert res.time == pytest.approx(paths.tau[j], abs=2e-3)  # V = tau (eqs. 72-79)
            # the gradient solves H* = 0 (eq. 71) and is parallel to e^{A^T tau} nu (eq. 78)
            assert optimal_hamiltonian(p, paths.x[i, j], res.grad) == pytest.approx(0, abs=1e-6)
            assert res.heading @ paths.nu[i, j] == pytest.approx(1.0, abs=1e-6)
        # later a path may be overtaken: V is the fastest of all, never slower than tau
        out = np.linalg.norm(paths.x[i], axis=-1) > p.l
        later = v.times(paths.x[i, out])
        assert np.all(later <= paths.tau[out] + 2e-3)


@pytest.mark.parametrize("case", [1, 2, 3, 4])
def test_optimal_play_from_text_start_captures_at_the_value(case: int, values) -> None:
    p, v = paper_problem(case), values[case]
    xe, xp = TEXT_START[case]
    value_time = v.evaluate(np.subtract(xe, xp)).time
    opt = optimal_strategy(v)
    game = simulate_game(p, xp, xe, pursuer=opt, evader=opt, horizon=5.0, dt=0.01)
    assert game.success and game.capture_time == pytest.approx(value_time, abs=0.02)
    # a non-optimal evader is caught no later (the pursuer's guarantee)
    rnd = simulate_game(p, xp, xe, pursuer=opt, evader=random_heading(np.random.default_rng(1)),
                        horizon=5.0, dt=0.01)
    assert rnd.success and rnd.capture_time <= value_time + 0.02


@pytest.mark.parametrize("case", [2, 3, 4])
def test_sampled_zones_hold_up_in_simulation(case: int, values) -> None:
    p, v = paper_problem(case), values[case]
    hw = 0.15 if case == 2 else 0.5
    zones = capture_zones(p, half_width=hw, resolution=25, tau_max=10.0, dtau=0.02)
    X, Y = np.meshgrid(zones.x, zones.y)
    rng = np.random.default_rng(11 + case)
    opt = optimal_strategy(v)
    cap = np.flatnonzero(zones.capture)
    esc = np.flatnonzero(zones.outside & ~zones.capture)
    for idx in rng.choice(cap, 2, replace=False):
        x = np.array([X.flat[idx], Y.flat[idx]])
        game = simulate_game(p, np.zeros(2), x, pursuer=opt, evader=opt, horizon=6.0, dt=0.02)
        assert game.captured
        assert game.capture_time == pytest.approx(v.evaluate(x).time, abs=0.05)
    for idx in rng.choice(esc, 2, replace=False):
        x = np.array([X.flat[idx], Y.flat[idx]])
        for pursuer in (opt, pure_pursuit):
            game = simulate_game(p, np.zeros(2), x, pursuer=pursuer, evader=opt, horizon=6.0,
                                 dt=0.02)
            assert not game.captured


def test_live_check_matches_the_accurate_table_and_is_frame_invariant() -> None:
    """The live check's coarse table (601 x 128) against the accurate one (1501 x 256), and
    invariances. Bugs caught: a table too coarse for 5 ms accuracy, a check that depends on
    where the pair is (the flow's constant part must cancel, eq. 41) or on the frame (A not
    rotated with the positions), a heading not rotated with the frame, an escape reported
    with a finite time. Its speed is measured in benchmarks/bench_encounter_assessment.py
    (the wall-clock assert that stood here is gone: it decided nothing about correctness)."""
    p = paper_problem(4)
    xe, xp = map(np.asarray, TEXT_START[4])
    kw = dict(pursuer_speed=p.v_P, evader_speed=p.v_E, capture_radius=p.l)
    mid = 0.5 * (xe + xp)
    res = assess_encounter(xp, xe, p.flow(mid), p.A, **kw)
    ref = MinTimeValue.from_problem(p, horizon=30.0, n_time=1501, n_angle=256)
    assert res.capture and res.capture_time == pytest.approx(ref.evaluate(xe - xp).time,
                                                             abs=5e-3)
    # translating both players changes nothing; rotating the frame rotates the heading
    moved = assess_encounter(xp + 3.0, xe + 3.0, p.flow(mid + 3.0), p.A, **kw)
    assert moved.capture_time == pytest.approx(res.capture_time, abs=1e-12)
    ang = 0.9
    R = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    rot = assess_encounter(R @ xp, R @ xe, R @ p.flow(mid), R @ p.A @ R.T, **kw)
    assert rot.capture_time == pytest.approx(res.capture_time, abs=5e-3)
    assert math.cos(rot.heading - res.heading - ang) == pytest.approx(1.0, abs=1e-3)
    far = assess_encounter(xp, xp + np.array([2.0, 2.0]), p.flow(xp), p.A, **kw)
    assert not far.capture and far.capture_time == math.inf
    with pytest.raises(ValueError, match="evader_speed"):
        assess_encounter(xp, xe, p.flow(mid), p.A, pursuer_speed=1.0, evader_speed=1.0,
                         capture_radius=0.1)


def test_closed_form_2x2_exponential_matches_scipy() -> None:
    from scipy.linalg import expm

    from pe_ros.core.linear_game.linear_flow_value import expm_2x2

    rng = np.random.default_rng(5)
    t = np.linspace(0.0, 2.0, 9)
    mats = [paper_problem(c).A for c in (1, 2, 3, 4)] + [np.zeros((2, 2)),
                                                         np.array([[0.0, 1.0], [0.0, 0.0]])]
    for A in mats + list(rng.normal(size=(4, 2, 2))):
        ref = expm(A[None] * t[:, None, None])
        np.testing.assert_allclose(expm_2x2(A, t), ref, rtol=1e-11, atol=1e-12)
