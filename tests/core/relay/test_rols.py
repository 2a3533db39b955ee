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
from tests.core.flow.sampled_speed import sampled_max_speed


def test_rols_moves_along_the_line_of_sight_at_full_speed() -> None:
    """Eqs. (13), (16), (17) as equalities, against the formula written out here.

    Eq. (16) is an equality, <u_ROLS, e_1> = sqrt(u_bar^2 - <w, e_2>^2); only its last step
    (>= sqrt(u_bar^2 - w_bar^2)) is a bound, and a bound also passes a law that wastes speed
    (e.g. one that cancels the cross-track flow with a margin, or spends u_bar - |w| along
    the line of sight). Bugs caught: a wrong sign of e_2 = S e_1 (the ground velocity leaves
    the line of sight), a control not of norm u_bar, an along-track component below the
    largest possible one, and a closing speed (eq. 17 on e_1) that forgets the flow's
    along-track part or the target's velocity."""
    rng = np.random.default_rng(3)
    Y, w = rng.normal(size=(50, 2)), rng.uniform(-0.35, 0.35, (50, 2))
    u_T = rng.uniform(-0.3, 0.3, (50, 2))
    u = rols_control(Y, w, 1.2)
    np.testing.assert_allclose(np.linalg.norm(u, axis=-1), 1.2, rtol=1e-12)
    ground = u + w
    cross = Y[:, 0] * ground[:, 1] - Y[:, 1] * ground[:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-12)          # on the line of sight
    e1 = Y / np.linalg.norm(Y, axis=-1, keepdims=True)
    e2 = np.stack([-e1[:, 1], e1[:, 0]], axis=-1)                # S e_1, S = [[0, -1], [1, 0]]
    w1, w2 = np.sum(w * e1, axis=-1), np.sum(w * e2, axis=-1)
    along = np.sqrt(1.2**2 - w2**2)
    np.testing.assert_allclose(np.sum(u * e1, axis=-1), along, rtol=0, atol=1e-12)  # eq. (16)
    np.testing.assert_allclose(np.sum(u * e2, axis=-1), -w2, rtol=0, atol=1e-12)   # eq. (13)
    # eq. (17) projected on e_1: -d|Y|/dt = <u + w - u_T, e_1>
    np.testing.assert_allclose(closing_speed(Y, w, u_T, 1.2),
                               along + w1 - np.sum(u_T * e1, axis=-1), rtol=0, atol=1e-12)
    # and the bound that closes the proof of Prop. 2.2
    w_bar = np.linalg.norm(w, axis=-1).max()
    assert np.all(along >= np.sqrt(1.2**2 - w_bar**2) - 1e-12)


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
    """Cor. 2.3 for the shipped scenarios, with the flow bound checked, not trusted.

    ``check_scenario`` uses ``flow.speed_bound(domain)``, which here is the YAML's
    ``speed_bound: 0.5``. Bug caught: a declared bound below the real max |w| (a typo, or a
    wind edited without its bound) would make the guarantee hold on paper only; the bound
    is compared with max |w| sampled over the domain and [0, t_max] and with the closed
    form max_t |[-0.2 - 0.2 cos t, 0.3]| = sqrt(0.4^2 + 0.3^2) = 0.5 (at cos t = 1)."""
    sc = scenario_file.load(name)
    res = check_scenario(sc, sc.flow)
    assert res.guaranteed, res.message
    sampled = sampled_max_speed(sc.flow, sc.domain, sc.simulation.t_max, n_time=30001)
    assert sampled <= res.w_bar
    assert res.w_bar == pytest.approx(0.5, abs=1e-12)            # closed form, not the YAML
    assert sampled == pytest.approx(0.5, abs=1e-6)               # the bound is attained


def test_eq_15_along_a_trajectory() -> None:
    Y = np.array([[1.0, 0.0], [0.0, 1.0]])
    w = np.array([[0.5, 0.0], [0.5, 0.0]])
    ok = rols_condition_along(Y, w, np.zeros((2, 2)), 1.2, 0.5)
    assert ok.tolist() == [True, True]
    ok = rols_condition_along(Y, w, np.array([[-0.7, 0.0], [0.0, 0.0]]), 1.2, 0.5)
    assert ok.tolist() == [False, True]
