"""Relay pursuit (section 2.3) on the chapter 2 one-target scenario."""

import numpy as np
import pytest

from pe_ros import scenario_file
from pe_ros.core.relay.relay_pursuit import relay_assignment
from pe_ros.core.relay.zermelo import time_to_intercept_brute_force
from pe_ros.core.sim.closed_loop import simulate
from pe_ros.core.sim.decision import Role
from pe_ros.core.sim.fleet import Fleet
from tests.core.flow.sampled_speed import sampled_max_speed


@pytest.fixture(scope="module")
def ch2():
    sc = scenario_file.load("chapter2_one_target")
    return sc, sc.flow


def test_active_pursuer_has_the_smallest_brute_force_intercept_time(ch2) -> None:
    sc, flow = ch2
    snap = Fleet(sc).snapshot()
    decision = relay_assignment(snap, flow)
    target = snap.positions[snap.ids.index("e1")]
    ref = {p.id: time_to_intercept_brute_force(p.position, target, p.max_speed, flow, 0.0,
                                               horizon=30.0, samples=20001)
           for p in sc.pursuers}
    best = min(ref, key=ref.get)
    active = [a for a in decision.assignments if a.role == Role.ACTIVE]
    assert [a.pursuer_id for a in active] == [best]
    assert active[0].time_to_intercept == pytest.approx(ref[best], abs=1e-5)
    idle = [decision.controls[a.pursuer_id] for a in decision.assignments if a.role != Role.ACTIVE]
    assert np.all(np.array(idle) == 0.0)          # eq. (11): u = 0 for the others


def test_capture_guarantee_of_prop_2_3_holds_for_the_shipped_scenario(ch2) -> None:
    """Eq. (18) with the flow's real maximum, not only the YAML's declared bound.

    Bug caught: ``speed_bound`` is the file's ``speed_bound: 0.5``, trusted by eq. (18); a
    declared bound below the true max |w| (or a wind edited without it) would grant a
    guarantee the flow breaks. The declared bound is compared with max |w| sampled on the
    domain over [0, t_max] (every 1 ms), and eq. (18) is checked with the sampled value."""
    sc, flow = ch2
    q_bar = max(v.max_speed for v in sc.evaders)
    u_bar = min(v.max_speed for v in sc.pursuers)
    declared = flow.speed_bound(sc.domain)
    sampled = sampled_max_speed(flow, sc.domain, sc.simulation.t_max, n_time=30001)
    assert sampled <= declared
    assert q_bar < u_bar - declared                          # eq. (18), as the planner does
    assert q_bar < u_bar - sampled                           # ... and with the real |w|


def test_relay_is_never_slower_than_the_initially_active_pursuer_alone(ch2) -> None:
    # Dissertation, section 2.7 (its own unstated positions): relay 5.0 vs alone 7.5.
    sc, flow = ch2
    relay = simulate(sc)
    assert relay.success
    first = relay.assignment_changes[0][2]
    alone = simulate(sc.with_pursuers([first]))
    assert alone.success
    assert relay.capture_time <= alone.capture_time
    # the relay really switched: more than one pursuer was active over the run
    assert len({p for _, _, p in relay.assignment_changes}) >= 2
