"""Receding-horizon GT-DDP for a fleet (sections 7.3, 7.4.3): saddle, cadence, bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.gtddp.flow_pursuit_game import line_of_sight
from pe_ros.core.gtddp.receding_horizon import (
    RecedingHorizonPursuit,
    RecedingHorizonSettings,
    flee_heading,
    with_solver,
)
from pe_ros.core.sim.fleet import FleetSnapshot

V_P, V_E = 1.0, 0.8


def snapshot(t: float, P: tuple[float, float], E: tuple[float, float], *,
             captured: bool = False) -> FleetSnapshot:
    return FleetSnapshot(
        time=t, step=0, ids=("p1", "e1"), roles=("pursuer", "evader"),
        positions=np.array([P, E], dtype=float), velocities=np.zeros((2, 2)),
        controls=np.zeros((2, 2)), max_speeds=np.array([V_P, V_E]),
        captured=np.array([False, captured]), capture_radius=0.1)


@pytest.fixture
def controller() -> RecedingHorizonPursuit:
    return RecedingHorizonPursuit(UniformFlow((0.0, 0.0)), RecedingHorizonSettings())


def test_without_flow_both_play_the_line_of_sight(controller: RecedingHorizonPursuit) -> None:
    # section 7.4.3 without flow: the saddle is the line of sight for both players
    [cmd] = controller.update(snapshot(0.0, (0.0, 0.0), (1.0, 0.5)), {"e1": "p1"})
    los = math.atan2(0.5, 1.0)
    assert (cmd.pursuer_id, cmd.evader_id, cmd.resolved) == ("p1", "e1", True)
    assert cmd.status in ("converged", "max_iterations")
    assert cmd.u == pytest.approx(los, abs=1e-6) and cmd.v == pytest.approx(los, abs=1e-6)
    assert cmd.plan is not None and cmd.plan.t[-1] == pytest.approx(2.0)    # full horizon


def test_resolves_once_per_period_and_follows_the_policy_between(
        controller: RecedingHorizonPursuit) -> None:
    P, E = np.array([0.0, 0.0]), np.array([1.0, 0.5])
    resolved = []
    for k in range(5):                      # dt = 0.05 s, period 0.1 s
        t = 0.05 * k
        [cmd] = controller.update(snapshot(t, tuple(P), tuple(E)), {"e1": "p1"})
        resolved.append(cmd.resolved)
        P = P + 0.05 * V_P * np.array([math.cos(cmd.u), math.sin(cmd.u)])
        E = E + 0.05 * V_E * np.array([math.cos(cmd.v), math.sin(cmd.v)])
    assert resolved == [True, False, True, False, True]


def test_horizon_shrinks_near_capture(controller: RecedingHorizonPursuit) -> None:
    # H = min(horizon, max(min_horizon, horizon_fraction d / (v_P - v_E))): d = 0.3 m gives
    # 0.5 * 0.3 / 0.2 = 0.75 s
    [cmd] = controller.update(snapshot(1.0, (0.0, 0.0), (0.3, 0.0)), {"e1": "p1"})
    assert cmd.plan is not None
    assert cmd.plan.t[-1] - cmd.plan.t[0] == pytest.approx(0.75)


def test_pairs_unlisted_or_captured_are_dropped(controller: RecedingHorizonPursuit) -> None:
    assert len(controller.update(snapshot(0.0, (0, 0), (1, 1)), {"e1": "p1"})) == 1
    assert controller.update(snapshot(0.1, (0, 0), (1, 1), captured=True), {"e1": "p1"}) == []
    assert controller.update(snapshot(0.2, (0, 0), (1, 1)), {"e1": "e1"}) == []   # not a pursuer
    assert controller.update(snapshot(0.3, (0, 0), (1, 1)), {}) == []
    [cmd] = controller.update(snapshot(0.35, (0, 0), (1, 1)), {"e1": "p1"})
    assert cmd.resolved                    # forgotten, so solved afresh inside the period


def test_non_finite_state_is_refused(controller: RecedingHorizonPursuit) -> None:
    with pytest.raises(ValueError, match="non-finite position"):
        controller.update(snapshot(0.0, (0.0, np.nan), (1.0, 1.0)), {"e1": "p1"})
    with pytest.raises(ValueError, match="not finite"):
        controller.update(snapshot(np.inf, (0.0, 0.0), (1.0, 1.0)), {"e1": "p1"})


def test_flee_heading_and_line_of_sight() -> None:
    snap = snapshot(0.0, (0.0, 0.0), (-1.0, 1.0))
    assert flee_heading(snap, "e1") == pytest.approx(3 * math.pi / 4)
    assert line_of_sight(np.array([0.0, 0.0, -1.0, 1.0])) == pytest.approx(3 * math.pi / 4)


def test_settings_validation_and_with_solver() -> None:
    with pytest.raises(ValueError):
        RecedingHorizonSettings(period=0.0)
    s = with_solver(RecedingHorizonSettings(), n_steps=20)
    assert s.solver.n_steps == 20 and s.solver.max_iterations == 3 and s.horizon == 2.0
