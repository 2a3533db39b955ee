"""Fleet.set_commands (a FleetCommand's rows at once) against Fleet.set_command, one by one."""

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
