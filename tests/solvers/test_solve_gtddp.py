"""pe-ros solve gtddp: the CLI over the GT-DDP core (section 7.4.3 and the exit contract)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pe_ros.core.gtddp.gtddp import GTDDPResult
from pe_ros.solvers.gtddp import settled


def _solve(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pe_ros.cli", "solve", "gtddp", *args],
                          capture_output=True, text=True, timeout=120)


def test_pursuit_evasion_without_flow_json() -> None:
    proc = _solve("pursuit-evasion", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["status"] == "converged" and out["settled"]
    # section 7.4.3: both headings pi/4 (0.7854) along the line of sight
    for player in ("u", "v"):
        for key in ("first", "last", "min", "max"):
            assert out[player][key][0] == pytest.approx(np.pi / 4, abs=1e-5)
    # cost (|P - E|^2(t_f) - |P - E|^2(0)) / 2 with |P - E|(t_f) = sqrt(2) - 0.2 t_f
    d_f = np.sqrt(2.0) - 0.2 * 2.0
    assert out["final_cost"] == pytest.approx(0.5 * (d_f**2 - 2.0), abs=1e-8)
    history = np.array(out["cost_history"])
    assert history.size == out["iterations"] + 1
    assert np.all(np.diff(history) <= 1e-12)         # the minimiser gains every update


def test_pursuit_evasion_flow_plot(tmp_path) -> None:
    plot = tmp_path / "pe.png"
    proc = _solve("pursuit-evasion-flow", "--plot", str(plot))
    assert proc.returncode == 0, proc.stderr
    assert "converged" in proc.stdout and plot.stat().st_size > 0


def test_unknown_problem_is_a_usage_error() -> None:
    proc = _solve("no-such-game")
    assert proc.returncode == 2 and "invalid choice" in proc.stderr


def _result(status: str, history: list[float]) -> GTDDPResult:
    z = np.zeros((2, 1))
    return GTDDPResult(t=np.zeros(2), x=z, u=z, v=z, l_u=z, L_u=z, l_v=z, L_v=z, V=z, V_x=z,
                       V_xx=z, cost=history[-1], cost_history=np.array(history),
                       status=status, message="", iterations=len(history) - 1)


@pytest.mark.parametrize(("status", "history", "expected"), [
    ("converged", [2.0, 1.0], True),
    ("max_iterations", [2.0, 1.0, 1.0005], True),      # settled, though not decreasing
    ("max_iterations", [2.0, 1.5], False),
    ("no_saddle_point", [1.0], False),
])
def test_exit_contract(status: str, history: list[float], expected: bool) -> None:
    assert settled(_result(status, history)) is expected
