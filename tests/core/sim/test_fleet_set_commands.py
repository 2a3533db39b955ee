"""Fleet's vectorised paths against their one-vehicle-at-a-time forms: set_commands (a
FleetCommand's rows at once) against set_command, capture detection against the loop it
replaced."""

import numpy as np
import pytest

from pe_ros import scenario_file
from pe_ros.core.sim import fleet as fleet_module
from pe_ros.core.sim.fleet import Fleet


def _fleet(n: int) -> Fleet:
    lines = ["name: many", "dimension: 2", "domain: {lower: [-50, -50], upper: [50, 50]}",
             "flow: {model: uniform, velocity: [0.1, 0.0]}", "vehicles:"]
    lines += [f"  - {{id: p{i}, role: pursuer, position: [{i % 40}, {i // 40}], "
              f"max_speed: {0.5 + i % 7}}}" for i in range(n)]
    lines.append("  - {id: e1, role: evader, position: [30, 30], max_speed: 0.3}")
    return Fleet(scenario_file.parse("\n".join(lines) + "\n"))


def test_set_commands_stores_what_set_command_stores_bit_for_bit() -> None:
    """Commands well inside, at, just over and far over the limit, tiny and huge (1e300)
    ones: the stored commands equal one set_command per vehicle exactly, so a live run fed
    by FleetCommand follows the offline closed loop's arithmetic. Catches a vectorised clamp
    (a norm along an axis rounds differently from np.linalg.norm's dot) or a huge command
    that overflows to zero. A NaN row is refused and keeps the previous command."""
    rng = np.random.default_rng(3)
    n = 300
    one, many = _fleet(n), _fleet(n)
    ids = [f"p{i}" for i in range(n)]
    limit = one.max_speeds[:n]
    scale = rng.choice([0.3, 1.0 - 1e-12, 1.0, 1.0 + 1e-12, 3.0, 1e-200, 1e300], size=n)
    direction = rng.normal(size=(n, 2))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    u = direction * (scale * limit)[:, None]
    u[5] = [1.0, np.nan]
    previous = np.array([0.25, -0.25])
    one.set_command("p5", previous)
    many.set_command("p5", previous)
    for vid, row in zip(ids, u):
        try:
            one.set_command(vid, row)
        except ValueError:
            assert vid == "p5"
    taken = many.set_commands(many.index_of(ids), u)
    assert taken.tolist() == [i != 5 for i in range(n)]
    assert one.commands.tobytes() == many.commands.tobytes()
    np.testing.assert_array_equal(many.commands[5], previous)
    np.testing.assert_array_equal(one.command_time, many.command_time)


def test_no_rows_is_no_change() -> None:
    """A fleet command whose every row was refused by the guard leaves nothing to store: no
    error (the reshape of an empty command raised inside fleet_sim's callback)."""
    fleet = _fleet(3)
    before = fleet.commands.copy()
    assert fleet.set_commands(fleet.index_of([]), np.zeros((0, 2))).tolist() == []
    np.testing.assert_array_equal(fleet.commands, before)


def _captures_one_by_one(fleet: Fleet) -> list[tuple[str, str, float]]:
    """The capture test as it was: one evader at a time, nearest pursuer by np.argmin."""
    P = fleet.positions[[i for i, r in enumerate(fleet.roles) if r == "pursuer"]]
    pids = [v for v, r in zip(fleet.ids, fleet.roles) if r == "pursuer"]
    out = []
    for i, role in enumerate(fleet.roles):
        if role != "evader" or fleet.captured[i]:
            continue
        dist = np.linalg.norm(P - fleet.positions[i], axis=-1)
        k = int(np.argmin(dist))
        if dist[k] < fleet.sim.capture_radius:
            out.append((pids[k], fleet.ids[i], float(dist[k])))
    return out


def test_capture_detection_is_the_one_by_one_loop() -> None:
    """Random fleets with captures, already captured evaders and two pursuers equally near
    one evader: the same captures (pursuer, evader, distance bit for bit, order) as the loop.
    Catches a wrong axis in the distance matrix (pursuer and evader swapped), a tie broken
    to the other pursuer, or an evader captured twice."""
    rng = np.random.default_rng(5)
    for trial in range(20):
        n, m = int(rng.integers(1, 30)), int(rng.integers(1, 30))
        lines = ["name: c", "dimension: 2", "domain: {lower: [-50, -50], upper: [50, 50]}",
                 "flow: {model: uniform, velocity: [0.0, 0.0]}",
                 "simulation: {capture_radius: 1.5}", "vehicles:"]
        P = rng.uniform(-5, 5, (n, 2))
        E = rng.uniform(-5, 5, (m, 2))
        if trial % 2 and n >= 2:
            E[0] = (P[0] + P[1]) / 2           # equally near two pursuers (up to rounding)
        lines += [f"  - {{id: p{k}, role: pursuer, position: [{float(x)!r}, {float(y)!r}], "
                  "max_speed: 1}" for k, (x, y) in enumerate(P)]
        lines += [f"  - {{id: e{k}, role: evader, position: [{float(x)!r}, {float(y)!r}], "
                  "max_speed: 1}" for k, (x, y) in enumerate(E)]
        fleet = Fleet(scenario_file.parse("\n".join(lines) + "\n"))
        first = [(c.pursuer_id, c.evader_id, c.distance) for c in fleet.captures]
        fleet.captured[:] = False                 # undo the reset's detection, redo both ways
        fleet.captures.clear()
        expected = _captures_one_by_one(fleet)
        got = [(c.pursuer_id, c.evader_id, c.distance) for c in fleet._detect_captures()]
        assert got == expected == first
        assert fleet._detect_captures() == []     # a captured evader is not caught again


def _scenario(P: np.ndarray, E: np.ndarray, radius: float) -> Fleet:
    lines = ["name: c", "dimension: 2", "domain: {lower: [-500, -500], upper: [500, 500]}",
             "flow: {model: uniform, velocity: [0.0, 0.0]}",
             f"simulation: {{capture_radius: {radius!r}}}", "vehicles:"]
    lines += [f"  - {{id: p{k}, role: pursuer, position: [{float(x)!r}, {float(y)!r}], "
              "max_speed: 1}" for k, (x, y) in enumerate(P)]
    lines += [f"  - {{id: e{k}, role: evader, position: [{float(x)!r}, {float(y)!r}], "
              "max_speed: 1}" for k, (x, y) in enumerate(E)]
    return Fleet(scenario_file.parse("\n".join(lines) + "\n"))


@pytest.mark.parametrize("tree_pairs", [0, fleet_module.TREE_PAIRS])
def test_capture_detection_of_large_fleets_is_the_one_by_one_loop(monkeypatch, tree_pairs
                                                                  ) -> None:
    """Fleets above TREE_PAIRS pairs take their candidates from a k-d tree (and with the
    threshold at 0 every fleet does). The captures must be the loop's bit for bit: evaders
    exactly at the radius (not captured: strict <), a hair inside it, equally near two
    pursuers, and many far away. Catches a tree bound that is not widened (an evader the
    matrix captures at a distance the tree rounds above the radius is missed), candidates
    mapped back to the wrong evader row, and a tie broken among the tree's pursuers only."""
    monkeypatch.setattr(fleet_module, "TREE_PAIRS", tree_pairs)
    rng = np.random.default_rng(11)
    r = 1.5
    for _trial in range(6):
        P = rng.uniform(-200, 200, (300, 2))
        E = rng.uniform(-200, 200, (60, 2))
        E[:10] = P[:10] + rng.uniform(-1.2, 1.2, (10, 2))            # near capture
        E[10] = P[20] + [r, 0.0]                                      # exactly at the radius
        E[11] = P[21] + [np.nextafter(r, 0.0), 0.0]                   # a hair inside
        P[23] = P[22] + [2.0, 0.0]
        E[12] = (P[22] + P[23]) / 2                                   # a tie, inside r
        fleet = _scenario(P, E, r)
        first = [(c.pursuer_id, c.evader_id, c.distance) for c in fleet.captures]
        fleet.captured[:] = False
        fleet.captures.clear()
        expected = _captures_one_by_one(fleet)
        got = [(c.pursuer_id, c.evader_id, c.distance) for c in fleet._detect_captures()]
        assert got == expected == first
        assert len(expected) >= 11 and "e10" not in [e for _, e, _ in expected]
        assert ("p22", "e12", 1.0) in expected


def test_capture_tree_keeps_an_evader_the_tree_rounds_above_the_radius() -> None:
    """The k-d tree's distance and np.linalg.norm may differ in the last bits; at a radius
    equal to the tree's own distance of an evader the matrix puts just inside, the widened
    bound must still hand that evader over. Catches the bound set to the bare radius with
    `<` semantics (scipy's upper bound is exclusive)."""
    P = np.array([[0.0, 0.0]])
    E = np.array([[0.1, 0.2]])
    d_norm = float(np.linalg.norm(P[0] - E[0]))
    assert list(fleet_module._capture_candidates(P, E, d_norm)) == [0]
    assert list(fleet_module._capture_candidates(P, E, d_norm * (1 - 1e-6))) == []
