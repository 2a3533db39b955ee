"""`pe-ros solve reach`: the chapter 4 capture game from the shipped section 4.5 scenarios.

Values are the core's business (tests/core/capture_game/test_solve.py); here the command's
contract: JSON structure, roles, paths from the start to X_f, escape = exit 1 with a null
capture time, reduced games with --without, closed loop, plots, one-line errors."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pe_ros.scenario_file import load


def reach(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pe_ros.cli", "solve", "reach", *args],
                          capture_output=True, text=True, timeout=300)


def solved(*args: str, code: int = 0) -> dict:
    out = reach(*args, "--json", "--preset", "fast", "--quiet")
    assert out.returncode == code, out.stderr
    return json.loads(out.stdout)


def test_three_pursuers_fast_structure() -> None:
    res = solved("chapter4_rankine_three_fast")
    sc = load("chapter4_rankine_three_fast")
    assert res["status"] == "captured" and res["mode"] == "open_loop"
    assert res["capture_radius"] == 0.0 and "point capture" in res["capture_note"]
    assert set(res["roles"]) == {"p1", "p2", "p3"}
    assert set(res["roles"].values()) <= {"active", "guard", "redundant"}
    assert res["roles"]["p1"] == "active"           # Fig. 26: the fastest pursuer is active
    T, xf = res["capture_time"], np.array(res["capture_point"])
    assert 0 < T < res["horizon"]
    assert res["evader_path_unique"] is False       # Fig. 26: eq. (103) case
    h = 25.0 / 100
    start = {v.id: v.position for v in sc.vehicles}
    for pid, role in res["roles"].items():
        if role == "redundant":
            assert pid not in res["paths"]
            continue
        path = res["paths"][pid]
        assert path["times"][0] == 0.0 and path["times"][-1] == pytest.approx(T, abs=1e-3)
        assert np.allclose(path["positions"][0], start[pid])
        if role == "active":                        # an active pursuer's path ends at X_f
            assert np.linalg.norm(np.array(path["positions"][-1]) - xf) <= h
    assert "e1" not in res["paths"]                 # not unique: no evader path


def test_escape_without_flow_exits_1() -> None:
    res = solved("chapter4_flow106_no_flow", "--horizon", "4.5", code=1)
    assert res["status"] == "escaped" and res["capture_time"] is None
    assert res["capture_point"] is None and res["roles"] == {}


def test_without_and_bad_pursuer() -> None:
    full = solved("chapter4_rankine_three_fast", "--no-classify")
    alone = solved("chapter4_rankine_three_fast", "--without", "p2", "p3")
    assert alone["pursuers"] == ["p1"] and alone["roles"] == {"p1": "active"}
    # removing pursuers can only delay capture (Definition 4.5)
    assert alone["capture_time"] >= full["capture_time"] - 1e-9
    out = reach("chapter4_rankine_three_fast", "--without", "p9")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "p9" in out.stderr


def test_closed_loop_and_plot(tmp_path: Path) -> None:
    plot = tmp_path / "fig31.png"
    res = solved("chapter4_flow107", "--evader-bearing", str(math.pi / 2), "--grid", "81",
                 "--plot", str(plot))
    value = solved("chapter4_flow107", "--grid", "81")["capture_time"]
    assert res["mode"] == "closed_loop" and res["status"] == "captured"
    # a constant-bearing evader is suboptimal: captured before the value of the game
    assert res["capture_time"] < value
    assert len(res["times"]) == len(res["trajectories"]["p1"]) == len(
        res["trajectories"]["e1"])
    assert plot.stat().st_size > 10_000


def test_channel_island_paths_avoid_the_island() -> None:
    res = solved("chapter4_channel_island")
    assert res["status"] == "captured"
    for path in res["paths"].values():
        d = np.linalg.norm(np.array(path["positions"]) - [4.5, 1.5], axis=-1)
        assert np.all(d > 0.5)


def test_warnings_are_one_line_each_and_in_the_json(tmp_path: Path) -> None:
    """A flow faster than both players: the solve warns (flow, capture on the wall) as
    `warning: ...` lines, not Python's file:line form, and lists them in the JSON."""
    f = tmp_path / "strong.yaml"
    f.write_text("""name: strong
dimension: 2
domain: {lower: [0.0, 0.0], upper: [10.0, 10.0]}
flow: {model: uniform, velocity: [2.0, 0.0]}
simulation: {dt: 0.05, t_max: 4.0, capture_radius: 0.1}
vehicles:
  - {id: p1, role: pursuer, position: [2.0, 5.0], max_speed: 1.5}
  - {id: e1, role: evader, position: [5.0, 5.0], max_speed: 1.0}
""")
    out = reach(str(f), "--json", "--preset", "fast", "--grid", "61", "--quiet")
    assert out.returncode == 0, out.stderr
    lines = out.stderr.strip().splitlines()
    assert lines and all(line.startswith("warning: ") for line in lines), out.stderr
    assert "Warning" not in out.stderr and ".py:" not in out.stderr
    res = json.loads(out.stdout)
    assert len(res["warnings"]) == 2 and any("domain boundary" in w for w in res["warnings"])


def test_band_option_matches_dense_and_is_reported() -> None:
    """``--band`` reaches the solver (a band that was silently dropped would print no
    ``band_cells`` and a dense run's timing); the banded game decides the same capture time
    as the dense one within a step of front motion, and the JSON says which band ran.
    ``--threads`` changes nothing in the numbers (the 3D split is bit-for-bit; in 2D the
    option is accepted and unused)."""
    dense = solved("chapter4_rankine_three_fast", "--band", "inf")
    band = solved("chapter4_rankine_three_fast", "--band", "6", "--threads", "2")
    assert band["band_cells"] == 6.0 and dense["band_cells"] is None   # null: dense
    assert band["capture_time"] == pytest.approx(dense["capture_time"], abs=0.02)


@pytest.mark.parametrize("opt, value", [("--band", "4"), ("--threads", "0")])
def test_band_and_threads_refuse_bad_values(opt: str, value: str) -> None:
    out = reach("chapter4_rankine_three_fast", opt, value, "--preset", "fast", "--quiet")
    assert out.returncode == 2
    assert opt in out.stderr and "Traceback" not in out.stderr


@pytest.mark.parametrize("scenario, extra", [
    ("chapter4_rankine_three", ["--capture-radius", "0"]),      # 2D: pursuer within 3 cells
    ("chapter4_rankine_three", ["--capture-radius", "0.1"]),    # 2D: cell > 2 x radius
    ("chapter5_hurricane", []),                                 # 3D team game
])
def test_too_coarse_grid_is_one_line_before_any_progress(scenario: str, extra: list) -> None:
    """A grid the game cannot resolve is refused before the solve starts: one ``error:``
    line naming ``--grid``, exit 2 (the check used to run inside the solver, after the
    progress bar had started and printed its 0 % line)."""
    out = reach(scenario, "--grid", "11", *extra)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --grid 11: grid too coarse")
    assert "%|" not in out.stderr and "Traceback" not in out.stderr
