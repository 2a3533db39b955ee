"""Fleet's vectorised paths against their one-vehicle-at-a-time forms: set_commands (a
FleetCommand's rows at once) against set_command, capture detection against the loop it
replaced."""

import numpy as np

from pe_ros import scenario_file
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
