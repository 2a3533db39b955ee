"""The reachability planner in a stochastic flow (chapter 6): Prop. 6.1's game at a replan,
from the observed state, checked against the exact affine reference (support functions, no
grid); the augmented sets it draws against the Minkowski sum of the mean front and the
confidence ellipse (support functions add); the ellipses against the closed-form covariance
(Van Loan, eq. 132); the commands against the mean game's."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.capture_game.front_snapshots import front_snapshots
from pe_ros.core.capture_game.reachability_planner import (
    ReachabilityPlanner,
    ReachabilityPlannerSettings,
)
from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import AffineFlow
from pe_ros.core.flow.stochastic_flow import ConstantDiffusion, StochasticFlow
from pe_ros.core.planners import stochastic_note
from pe_ros.core.sim.fleet import FleetSnapshot
from pe_ros.core.stochastic.affine_reference import AffineStochasticGame, van_loan_covariance
from pe_ros.core.stochastic.moments import chi2_radius
from pe_ros.core.stochastic.stochastic_planner import (
    augmented_snapshots,
    diffusion_refusal,
    vehicle_ellipses,
)
from pe_ros.scenario_file import load

A = np.array([[0.2, 0.3], [-0.15, 0.1]])           # section 6.4, eq. (138)
X_S = np.array([15.0, 15.0])
B = 0.25 * np.eye(2)
DRIFT = AffineFlow.about(A, X_S)
FLOW = StochasticFlow(DRIFT, ConstantDiffusion(B))
BOX = Box((5.0, 5.0), (22.0, 22.0))
N = 81                                              # h = 0.2125 m
H = 17.0 / (N - 1)
R = 0.5
# an observed, noisy state off the nominal start (section 6.4: [12, 12] and [14, 14] at 0)
T0 = 0.4
X_P = np.array([12.9, 12.7])
X_E = np.array([14.3, 14.45])


def _snapshot() -> FleetSnapshot:
    return FleetSnapshot(T0, 8, ("p1", "e1"), ("pursuer", "evader"), np.array([X_P, X_E]),
                         np.zeros((2, 2)), np.zeros((2, 2)), np.array([3.0, 1.0]),
                         np.array([False, False]), R)


def _planner(confidence: float = 0.95) -> ReachabilityPlanner:
    return ReachabilityPlanner(BOX, R, ReachabilityPlannerSettings(
        grid=N, confidence=confidence, horizon=4.0))


def _reference(confidence: float) -> AffineStochasticGame:
    Q = B @ B.T
    return AffineStochasticGame(A, -A @ X_S, X_P, 3.0, X_E, 1.0, Q, Q,
                                chi2_radius(confidence, 2), capture_radius=R, t0=T0)


@pytest.fixture(scope="module")
def decision():  # type: ignore[no-untyped-def]
    return _planner().plan(_snapshot(), FLOW)


def test_replan_plays_prop_6_1_from_the_observed_state(decision) -> None:  # type: ignore[no-untyped-def]
    """T of the plan against the exact affine reference from the same (observed) state and
    time. Catches: the planner not playing the stochastic game, or playing it from the
    scenario's start instead of the snapshot (T 1.460 s from there, 1.428 s from here).
    Both players share one G here, so the ellipses cancel and T is the mean game's too (the
    covariances are checked by the augmented-set and ellipse tests). Tolerance 0.02 s: a
    tenth of a cell (h = 0.21 m) at the fronts' closing speed u - v = 2 m/s."""
    sto = decision.plan.stochastic
    assert sto is not None and sto.result.captured
    T_ref = _reference(0.95).capture_time(T0 + 4.0, scan=100)
    assert sto.result.capture_time == pytest.approx(T_ref, abs=0.02)
    assert sto.result.probability == pytest.approx(0.95 ** 2)
    assert sto.result.confidence == 0.95


def test_confidence_setting_reaches_the_game() -> None:
    """beta from the planner settings: a planner ignoring it would report 0.9025. Also the
    settings refuse a confidence outside (0, 1)."""
    d = _planner(0.5).plan(_snapshot(), FLOW)
    res = d.plan.stochastic.result
    assert res.probability == pytest.approx(0.25)
    assert res.alpha == pytest.approx(chi2_radius(0.5, 2))
    for bad in (0.0, 1.0, float("nan")):
        with pytest.raises(ValueError, match="confidence"):
            ReachabilityPlannerSettings(confidence=bad)


def test_commands_follow_the_mean_game(decision) -> None:  # type: ignore[no-untyped-def]
    """The pursuer's command and the plan's mean game are those of the drift alone (the
    deterministic planner on F): catches commands taken from another game (e.g. toward the
    stochastic X_f by a different rule) and a mean game played on anything but F."""
    det = _planner().plan(_snapshot(), DRIFT)
    assert det.plan.stochastic is None
    np.testing.assert_allclose(decision.controls["p1"], det.controls["p1"], atol=1e-12)
    assert decision.plan.result.capture_time == det.plan.result.capture_time
    assert np.linalg.norm(decision.controls["p1"]) == pytest.approx(3.0)


def test_augmented_sets_are_the_minkowski_sums(decision) -> None:  # type: ignore[no-untyped-def]
    """Def. 6.3 for convex sets: h_R~(l) = h_R(l) + sqrt(alpha l' Sigma l). The drawn
    boundary's support function (max over its points) against the mean front's plus the
    closed-form ellipse term, Sigma by Van Loan at t - t0, for every player and snapshot.
    Catches: the ellipse taken at the wrong time, alpha used as a radius (sqrt missed), a
    rotated ellipse, the pursuer's set drawn with the capture radius (each moves the support
    by > 0.1 m here). Measured error 0.072 h (0.015 m: the zero contour of psi, a distance to
    first order only, interpolated linearly in each cell); tolerance 0.25 h = 0.053 m."""
    p = decision.plan
    fronts = front_snapshots(p.result, 4, R, evader_id="e1")
    aug = augmented_snapshots(p.result, p.stochastic, fronts)
    assert [a.time for a in aug] == [f.time for f in fronts]
    alpha = chi2_radius(0.95, 2)
    th = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    L = np.stack([np.cos(th), np.sin(th)], -1)
    worst = 0.0
    for f, a in zip(fronts, aug):
        S = van_loan_covariance(A, B @ B.T, f.time - T0)
        ell = np.sqrt(alpha * np.einsum("ni,ij,nj->n", L, S, L))
        for aid in ("p1", "e1"):
            mean = f.fronts[aid].reshape(-1, 2)
            got = a.fronts[aid].reshape(-1, 2)
            assert len(got)
            want = (L @ mean.T).max(1) + ell
            worst = max(worst, float(np.abs((L @ got.T).max(1) - want).max()))
    assert worst < 0.25 * H


def test_ellipses_at_T(decision) -> None:  # type: ignore[no-untyped-def]
    """Each steered vehicle's ellipse: Sigma(T - t0) in closed form (eq. 132), centred on its
    mean path at T: the evader's near the mean game's X_f, the pursuer's within the capture
    radius of it (Prop. 6.1's own X_f lies on the augmented boundary, an ellipse off the
    mean positions). Catches a covariance at another time or of another vehicle, and
    centres taken from the start positions."""
    p = decision.plan
    T = p.stochastic.result.capture_time
    els = {e.vehicle_id: e for e in vehicle_ellipses(p.result, p.stochastic)}
    assert set(els) == {"p1", "e1"}
    S = van_loan_covariance(A, B @ B.T, T - T0)
    for e in els.values():
        assert e.time == T
        np.testing.assert_allclose(e.covariance, S, atol=1e-6)
    xf = p.result.capture_point
    assert np.linalg.norm(els["e1"].center - xf) < 2 * H
    assert np.linalg.norm(els["p1"].center - xf) < R + 2 * H


def test_modes_say_how_they_treat_the_noise() -> None:
    """reachability plays Prop. 6.1 (its log line) and is not refused; zvd/relay would plan
    on the mean field (planners.stochastic_note still says so) and are refused by
    diffusion_refusal, naming the mode (issue 14: no more warn-and-plan); a deterministic
    flow says nothing and is refused nowhere. Catches a mode silently ignoring G."""
    sc = load("chapter6_stochastic")
    assert "Prop. 6.1" in stochastic_note(sc)  # type: ignore[operator]
    assert diffusion_refusal(sc) is None
    for mode in ("zvd", "relay"):
        assert "mean field F" in stochastic_note(sc, mode)  # type: ignore[operator]
        assert f"mode {mode!r}" in diffusion_refusal(sc, mode)  # type: ignore[operator]
    assert stochastic_note(load("chapter4_flow106")) is None
    assert diffusion_refusal(load("chapter4_flow106"), "zvd") is None
    # a GT-DDP controller steers on the drift alone: refused even where the planner's mode
    # could play Prop. 6.1 (a controller silently ignoring G fails)
    from dataclasses import replace
    with_controller = replace(sc, controller=load("gtddp_pursuit").controller)
    assert "controller gtddp" in diffusion_refusal(with_controller)  # type: ignore[operator]
