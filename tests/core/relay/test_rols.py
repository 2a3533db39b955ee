"""ROLS law (eqs. 13-14) and the capture guarantees (Prop. 2.2, Prop. 2.3 / Cor. 2.3)."""

import numpy as np
import pytest

from pe_ros import scenario_file
from pe_ros.core.relay.capture_guarantee import (
    capture_guarantee,
    check_scenario,
    rols_condition_along,
)
from pe_ros.core.relay.rols import closing_speed, rols_control


def test_rols_moves_along_the_line_of_sight_at_full_speed() -> None:
    rng = np.random.default_rng(3)
    Y, w = rng.normal(size=(50, 2)), rng.uniform(-0.35, 0.35, (50, 2))
    u = rols_control(Y, w, 1.2)
    np.testing.assert_allclose(np.linalg.norm(u, axis=-1), 1.2, rtol=1e-12)
    ground = u + w
    cross = Y[:, 0] * ground[:, 1] - Y[:, 1] * ground[:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-12)          # on the line of sight
    # eq. (16): the along-track speed is at least sqrt(u^2 - w_bar^2)
    w_bar = np.linalg.norm(w, axis=-1).max()
    assert np.all(closing_speed(Y, w, 0 * w, 1.2) >= np.sqrt(1.2**2 - w_bar**2) - w_bar - 1e-12)


def test_rols_zero_line_of_sight_and_bad_inputs() -> None:
    assert np.all(rols_control([0.0, 0.0], [0.3, 0.1], 1.0) == 0.0)
    with pytest.raises(ValueError, match="cross-track"):
        rols_control([1.0, 0.0], [0.0, 2.0], 1.0)
    with pytest.raises(ValueError, match="planar"):
        rols_control([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 1.0)


def test_capture_guarantee_boundaries() -> None:
    ok = capture_guarantee([1.2, 1.3], [0.64, 0.5], 0.5)
    assert ok.guaranteed and ok.margin == pytest.approx(0.06) and ok.u_bar == 1.2
    bad = capture_guarantee([1.2], [0.7], 0.5, target_ids=("e1",))
    assert not bad.guaranteed and bad.unguaranteed_targets == ("e1",)
    assert "NOT guaranteed" in bad.message
    slow = capture_guarantee([0.4], [0.1], 0.5)
    assert not slow.guaranteed and "not faster" in slow.message
    with pytest.raises(ValueError):
        capture_guarantee([], [0.1], 0.5)


@pytest.mark.parametrize("name", ["chapter2_one_target", "chapter2_three_targets"])
def test_shipped_chapter2_scenarios_are_guaranteed(name: str) -> None:
    sc = scenario_file.load(name)
    res = check_scenario(sc, sc.flow)
    assert res.guaranteed, res.message


def test_eq_15_along_a_trajectory() -> None:
    Y = np.array([[1.0, 0.0], [0.0, 1.0]])
    w = np.array([[0.5, 0.0], [0.5, 0.0]])
    ok = rols_condition_along(Y, w, np.zeros((2, 2)), 1.2, 0.5)
    assert ok.tolist() == [True, True]
    ok = rols_condition_along(Y, w, np.array([[-0.7, 0.0], [0.0, 0.0]]), 1.2, 0.5)
    assert ok.tolist() == [False, True]
