"""`pe-ros solve zvd`: Methods I and II of section 2.6 on the shipped three-target scenario."""

import json
import subprocess
import sys
from pathlib import Path


def solve(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pe_ros.cli", "solve", "zvd", *args],
                          capture_output=True, text=True, timeout=300)


def test_method_II_never_slower_than_method_I_on_the_shipped_scenario(tmp_path: Path) -> None:
    # Dissertation, section 2.7 (its own unstated positions): Method II 3.05 vs Method I 3.90.
    out = solve("chapter2_three_targets", "--json", "--plot", str(tmp_path / "phases"))
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["method"] == "II" and res["success"]
    assert res["capture_time"] <= res["capture_time_method_I"]
    # section 2.7's initial pairing: p2 chases e1, p4 chases e2, Method II puts p5 on e3
    first = {s["target"]: s["pursuer"] for s in res["switches"] if s["time"] == 0.0}
    assert first == {"e1": "p2", "e2": "p4", "e3": "p5"}
    assert {t["target"]: t["pursuer"] for t in res["targets"]} == first
    pngs = sorted((tmp_path / "phases").glob("*.png"))
    assert len(pngs) >= 3 and all(p.stat().st_size > 10_000 for p in pngs)


def test_method_I_pairs_two_targets_with_one_pursuer() -> None:
    out = solve("chapter2_three_targets", "--json", "--method", "I")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    first = {s["target"]: s["pursuer"] for s in res["switches"] if s["time"] == 0.0}
    # e1 and e3 lie in p2's cell; p2 chases e1 (reached first), e3 waits (section 2.7)
    assert first == {"e1": "p2", "e2": "p4"}
    assert res["capture_time"] >= res["capture_time_method_II"]
