"""The deterministic solvers given a stochastic scenario (``flow.diffusion``): each says what
it did with the noise, or refuses with one line naming the field (issue: "a stochastic flow
in a mode that cannot use it")."""

import json
import subprocess
import sys
from pathlib import Path

from pe_ros.resources import bundled_scenarios


def solve(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pe_ros.cli", "solve", *args, "--quiet"],
                          capture_output=True, text=True, timeout=300)


def test_linear_game_refuses_a_stochastic_flow_naming_the_diffusion() -> None:
    """The chapter 3 game has no noise model: it must not play the drift silently (it used
    to refuse with 'needs a 2D affine flow', naming the wrong field for an affine drift)."""
    out = solve("linear-game", "chapter6_stochastic", "--resolution", "21")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "flow.diffusion" in out.stderr and "solve stochastic" in out.stderr


def test_reach_says_it_plays_the_mean_game() -> None:
    out = solve("reach", "chapter6_stochastic", "--preset", "fast", "--json")
    assert out.returncode == 0, out.stderr
    assert "note: flow.diffusion" in out.stderr
    assert "drift F" in json.loads(out.stdout)["flow_note"]


def test_relay_moves_the_vehicles_in_the_noise_it_names(tmp_path: Path) -> None:
    """The relay note says the vehicles move in the stochastic flow with the scenario's
    seed: two seeds must give different runs and one seed the same run (a simulator that
    stepped the drift only would give one capture time for every seed)."""
    text = bundled_scenarios()["chapter6_stochastic"].read_text()
    assert "seed: 0}" in text
    times = {}
    for seed in (0, 0, 7):
        f = tmp_path / f"s{seed}.yaml"
        f.write_text(text.replace("seed: 0}", f"seed: {seed}}}"))
        out = solve("relay", str(f), "--json")
        assert out.returncode in (0, 1), out.stderr
        res = json.loads(out.stdout)
        assert f"seed {seed}" in res["flow_note"]
        times.setdefault(seed, []).append(res["capture_time"])
    assert times[0][0] == times[0][1] and times[0][0] != times[7][0]
