"""The one closed loop: planner chains, locator events and scipy-style crossings."""

from __future__ import annotations

import numpy as np
import pytest

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import AffineFlow, UniformFlow
from pe_ros.core.planners import Planner
from pe_ros.core.sim.closed_loop import Crossing, simulate
from pe_ros.core.sim.decision import Assignment, Decision
from pe_ros.core.sim.scenario import (
    EVADER,
    PURSUER,
    Behaviour,
    Scenario,
    SimulationSettings,
    VehicleSpec,
)


class Constant(Planner):
    """A test planner: every pursuer flies a constant u."""

    def __init__(self, u: tuple[float, float]) -> None:
        self.u = np.array(u)
        self.calls = 0

    def plan(self, snapshot, flow, *, upstream=None):  # type: ignore[no-untyped-def]
        self.calls += 1
        ids = [snapshot.ids[i] for i in snapshot.index(PURSUER)]
        return Decision(snapshot.time, tuple(Assignment.idle(p, 2) for p in ids),
                        {p: self.u for p in ids})


def _scenario(flow, dt: float = 0.25, t_max: float = 10.0) -> Scenario:  # type: ignore[no-untyped-def]
    vehicles = (VehicleSpec("p1", PURSUER, (0.0, 0.0), 1.0),
                VehicleSpec("e1", EVADER, (5.0, 0.0), 0.5, Behaviour("stationary")))
    return Scenario("t", 2, Box((-1.0, -5.0), (10.0, 5.0)), flow, vehicles,
                    SimulationSettings(dt=dt, t_max=t_max, capture_radius=0.1,
                                       real_time_factor=0.0))


def _gap(r: float):  # type: ignore[no-untyped-def]
    return lambda x, t: float(np.linalg.norm(x[1] - x[0])) - r


def test_crossing_is_located_inside_the_step() -> None:
    # pursuer at 1 + 0.2 (flow) m/s towards a moored target 5 m away: |gap| = 1 m at 4/1.2 s
    res = simulate(_scenario(UniformFlow([0.2, 0.0])), planner=Constant((1.0, 0.0)),
                   crossings=[Crossing(_gap(1.0), "near", "within 1 m at {time}", -1)])
    assert res.status == "near" and not res.success
    (hit,) = res.events
    assert hit.time == pytest.approx(4.0 / 1.2, abs=1e-10)
    assert 0.0 < hit.tau < 0.25
    assert res.times[-1] == hit.time and np.linalg.norm(res.positions[-1][1]
                                                         - res.positions[-1][0]) == \
        pytest.approx(1.0, abs=1e-9)
    assert "3.333333" in res.message


def test_crossing_in_a_space_dependent_flow_against_the_exact_motion() -> None:
    # w = A x with A = diag(0.1, 0): the pursuer obeys dx/dt = 1 + 0.1 x, x(0) = 0, so
    # x(t) = 10 (e^{0.1 t} - 1); the gap 5 - x(t) = 1 at t = 10 ln(1.4)
    flow = AffineFlow([[0.1, 0.0], [0.0, 0.0]])
    res = simulate(_scenario(flow), planner=Constant((1.0, 0.0)),
                   crossings=[Crossing(_gap(1.0), "near", "near", -1)])
    assert res.events[0].time == pytest.approx(10.0 * np.log(1.4), abs=1e-8)


def test_direction_and_non_terminal_crossings() -> None:
    sc = _scenario(UniformFlow([0.2, 0.0]))
    rising = simulate(sc, planner=Constant((1.0, 0.0)),
                      crossings=[Crossing(_gap(1.0), "away", "away", +1)])
    assert rising.events == () and rising.status == "captured"     # the fleet's own test
    both = simulate(sc, planner=Constant((1.0, 0.0)),
                    crossings=[Crossing(_gap(2.0), "near2", "", 0, terminal=False),
                               Crossing(_gap(1.0), "near1", "", -1, terminal=False)])
    assert [h.status for h in both.events] == ["near2", "near1"]
    assert both.status == "captured" and both.captures[0].time == pytest.approx(4.25)
    # recording a non-terminal crossing leaves the run as it was without it
    plain = simulate(sc, planner=Constant((1.0, 0.0)))
    np.testing.assert_array_equal(both.positions, plain.positions)


def test_a_chain_passes_the_decision_upstream() -> None:
    seen: list[Decision | None] = []

    class Second(Planner):
        def plan(self, snapshot, flow, *, upstream=None):  # type: ignore[no-untyped-def]
            seen.append(upstream)
            return Decision(snapshot.time, upstream.assignments, {"p1": np.zeros(2)})

    first = Constant((1.0, 0.0))
    res = simulate(_scenario(UniformFlow([0.0, 0.0]), t_max=1.0), planner=[first, Second()])
    assert first.calls == len(seen) == 4 and all(d is not None for d in seen)
    # the last planner of the chain commands: the pursuer never moved
    np.testing.assert_array_equal(res.positions[:, 0], 0.0)
