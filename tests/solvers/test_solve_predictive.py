"""`pe-ros solve relay|zvd --predictive`: mode predictive offline, with eq. (7) beside it."""

import json
import subprocess
import sys
from pathlib import Path

import pytest


def solve(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pe_ros.cli", "solve", *args],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_relay_predictive_reports_intercepts_fallbacks_and_the_relay(tmp_path: Path) -> None:
    """The predictive relay on section 2.7's one-target scenario. Catches: the option not
    reaching the planner (same capture as the relay), a fallback count off by one (the
    default estimator needs 5 states: decisions 0-3 are eq. 7's), predicted points that are
    not on the target's straight path, and --plot broken by the new mode."""
    out = solve("relay", "chapter2_one_target", "--predictive", "--json", "--plot",
                str(tmp_path / "p.png"))
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["mode"] == "predictive"
    assert res["capture_time"] < res["capture_time_relay"]
    assert res["eq7_fallback_decisions"] == 4
    first, *later = res["intercepts"]
    assert first["time"] == 0.0 and any("too few samples" in n for n in first["notes"])
    assert first["predicted_capture_point"] == [5.0, 5.0]   # eq. (7): the target as it is
    last = later[-1]
    assert not last["notes"]
    # on the target's line X_T(t) = [5, 5] + t * v, v = [-0.4, -0.5] clamped to q_bar 0.64
    t_c = last["predicted_capture_time"]
    v = [-0.4 * 0.64 / 0.64031, -0.5 * 0.64 / 0.64031]
    for k in range(2):
        assert abs(last["predicted_capture_point"][k] - (5.0 + v[k] * t_c)) < 1e-3
    assert abs(t_c - res["capture_time"]) <= res["dt"]
    assert (tmp_path / "p.png").stat().st_size > 10_000


@pytest.mark.slow
def test_zvd_predictive_and_a_refused_law() -> None:
    """Method II on predicted intercepts captures every target and reports the eq. (7) run;
    the ROLS law cannot be combined with it: one error line, exit 2, no traceback."""
    out = solve("zvd", "chapter2_three_targets", "--predictive", "--json")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["mode"] == "predictive" and res["method"] == "II" and res["success"]
    assert all(t["captured"] for t in res["targets"])
    assert res["capture_time_eq7"] is not None and res["capture_time_method_I"] is not None
    bad = solve("zvd", "chapter2_three_targets", "--predictive", "--law", "rols")
    assert bad.returncode == 2
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "rols" in lines[0]
    assert "Traceback" not in bad.stderr
