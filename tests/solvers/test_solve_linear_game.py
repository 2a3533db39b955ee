"""`pe-ros solve linear-game` on the four shipped cases of section 3.4.

sigma, zeta and the BUP are closed-form: they must match the printed values to the 4
decimals given. Barrier validity and separation follow the text except for two named
deviations (docs/linear_flow_game.md, tests/core/linear_game/test_linear_flow_barrier.py,
where both are checked against independent methods): case 3's P1/P3 barriers, "inside B"
in the text, leave the circle by 3.7e-5 m and are cut, so the solver reports them valid;
case 4's barriers, which the text says separate the state space, are open, so
``barriers_separate_plane`` is False there. This test checks that the command reports what
the core computes, the text's zone statements and the capture under optimal play."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

PRINTED = {  # section 3.4
    1: (5.0, 0.4, [0.2058, 1.3650, 3.3474, 4.5066]),
    2: (0.7431, -0.2390, [5.6612, 1.1901, 2.5196, 4.3317]),
    3: (1.7415, 0.7687, [2.0023, 2.6964, 5.1439, 5.8380]),
    4: (4.0, 0.0, [0.0, math.pi / 2, math.pi, 3 * math.pi / 2]),
}
VALID = {1: [False, True, False, True], 2: [True, False, True, False],
         3: [True, True, True, True],   # DEVIATION: the text discards P1, P3 (see above)
         4: [True, True, True, True]}
SEPARATES = {1: False, 2: True, 3: False,
             4: False}                  # DEVIATION: the text says case 4's barriers separate


def solve(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pe_ros.cli", "solve", "linear-game", *args],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("case", [1, 2, 3, 4])
def test_section_3_4_cases(case: int) -> None:
    out = solve(f"chapter3_case{case}", "--json", "--resolution", "41")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    sigma, zeta, bup = PRINTED[case]
    assert res["sigma"] == pytest.approx(sigma, abs=5e-5)
    assert res["zeta"] == pytest.approx(zeta, abs=5e-5)
    assert res["bup"] == pytest.approx(bup, abs=5e-5)
    assert [b["valid"] for b in res["barriers"]] == VALID[case]
    assert res["barriers_separate_plane"] is SEPARATES[case]
    z = res["zones"]
    if case == 1:          # "the whole state space is a capture zone"
        assert z["escape_area"] == 0.0 and z["capture_area"] > 0.9
    else:
        assert z["capture_area"] > 0 and z["escape_area"] > 0
    # the text's initial positions (Figs. 16(b)-20(b)) end in capture under optimal play,
    # at the time the value predicts
    play, init = res["optimal_play"], res["initial"]
    assert init["capture_zone"] and play["captured"]
    assert play["capture_time"] == pytest.approx(init["value"], abs=0.02)


def test_plot_and_bad_input(tmp_path: Path) -> None:
    out = solve("chapter3_case4", "--plot", str(tmp_path / "case4.png"), "--resolution", "31")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "case4_relative.png").stat().st_size > 10_000
    assert (tmp_path / "case4_inertial.png").stat().st_size > 10_000
    bad = tmp_path / "fast_evader.yaml"
    text = Path(__file__).parents[2].joinpath("config/scenarios/chapter3_case1.yaml").read_text()
    bad.write_text(text.replace("max_speed: 0.9", "max_speed: 1.5"))
    out = solve(str(bad))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "v_E" in out.stderr or "evader" in out.stderr
    singular = tmp_path / "singular.yaml"
    singular.write_text(text.replace("A: [[0.0, 10.0], [-5.0, 0.0]]",
                                     "A: [[1.0, 2.0], [2.0, 4.0]]"))
    out = solve(str(singular))
    assert out.returncode == 2 and "singular" in out.stderr
