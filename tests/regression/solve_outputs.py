"""Regression pin (NOT an independent check): every offline solver on every bundled scenario.

``python tests/regression/solve_outputs.py --write`` runs each ``pe-ros solve ... --json``
case of :data:`CASES` in this interpreter and stores what it printed and its exit status in
``tests/regression/golden/<case>.json``; ``tests/regression/test_solve_outputs.py`` runs the
same cases and requires the same outputs. It was written before the "one house" redesign
moved the code into chapter rooms, so that the move could be shown to change no number.

It proves that a change of structure left the arithmetic alone; it says nothing about
whether the numbers are right (the chapter tests do that against independent references).
A deliberate change of a result updates the golden files in the same commit, saying why.

Comparison: exact for strings, integers and booleans; floats to 1e-12 relative (plus
1e-300 absolute), which is far below any change of arithmetic but allows another CPU's
last-bit differences in compiled kernels. Wall-clock fields are dropped.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

GOLDEN = Path(__file__).resolve().parent / "golden"

#: keys whose values are wall-clock measurements (never compared)
VOLATILE = {"timings", "timings_s", "wall_time", "wall_time_s", "plot"}

SCENARIOS = (
    "chapter2_one_target", "chapter2_three_targets", "chapter3_case1", "chapter3_case2",
    "chapter3_case3", "chapter3_case4", "chapter4_channel_island", "chapter4_flow106",
    "chapter4_flow106_no_flow", "chapter4_flow107", "chapter4_flow107_bearing_pi2",
    "chapter4_flow107_bearing_pi4", "chapter4_rankine_four_slow", "chapter4_rankine_three",
    "chapter4_rankine_three_fast", "demo", "gtddp_pursuit",
)
GTDDP_PROBLEMS = ("pendulum", "pendulum-stochastic", "sgtddp-pendulum", "scalar", "cartpole",
                  "pursuit-evasion", "pursuit-evasion-flow")


def _cases() -> dict[str, list[str]]:
    cases: dict[str, list[str]] = {}
    for s in SCENARIOS:
        # every solver on every scenario: where a solver does not apply, its error line
        # and exit status are the pinned output
        cases[f"relay-{s}"] = ["relay", s]
        cases[f"zvd-{s}"] = ["zvd", s]
        cases[f"linear-game-{s}"] = ["linear-game", s, "--resolution", "41"]
        cases[f"reach-{s}"] = ["reach", s, "--preset", "fast"]
    cases["relay-chapter2_one_target-alone"] = ["relay", "chapter2_one_target", "--alone"]
    for m in ("I", "II"):
        for law in ("zermelo", "rols"):
            cases[f"zvd-chapter2_three_targets-{m}-{law}"] = [
                "zvd", "chapter2_three_targets", "--method", m, "--law", law]
    cases["zvd-compare-methods"] = ["zvd", "chapter2_three_targets", "--compare-methods", "8"]
    cases["linear-game-chapter3_case1-default"] = ["linear-game", "chapter3_case1"]
    cases["reach-chapter4_flow107-default"] = ["reach", "chapter4_flow107"]
    cases["reach-chapter4_rankine_three-without"] = [
        "reach", "chapter4_rankine_three", "--preset", "fast", "--without", "p1"]
    cases["reach-chapter4_flow107-bearing"] = [
        "reach", "chapter4_flow107", "--preset", "fast", "--evader-bearing", "1.5707963267948966",
        "--replan-dt", "0.1"]
    # chapter 5 (3D team game): the hurricane at 25^3 (6 s; E2 is decided when its fronts
    # start on this grid, the CaptureAtFrontStartWarning is part of the pinned output)
    cases["reach-chapter5_hurricane-25"] = ["reach", "chapter5_hurricane", "--grid", "25"]
    for p in GTDDP_PROBLEMS:
        cases[f"gtddp-{p}"] = ["gtddp", p]
    return cases


CASES = _cases()

#: cases the test leaves to this script (85 s together: the relay and zvd planners solve
#: eq. (7) pair by pair in the channel flow until t_max); run them after a change of the
#: chapter 2 code or the flow models
SCRIPT_ONLY = frozenset({"relay-chapter4_channel_island", "zvd-chapter4_channel_island"})

ROOT = Path(__file__).resolve().parents[2]


# -- core-level results at full precision (the CLI rounds some arrays to 4 decimals) ------
# These call the science core directly; when a redesign moves a function, only the import
# line here changes, never the numbers it must reproduce.

def _core_relay(scenario: str) -> dict[str, Any]:
    from pe_ros.core.sim.closed_loop import simulate
    from pe_ros.scenario_file import load

    sc = load(scenario)
    res = simulate(sc)
    return {"positions": res.positions.tolist(), "times": res.times.tolist(),
            "changes": [list(c) for c in res.assignment_changes]}


def _core_zvd(scenario: str, method: str) -> dict[str, Any]:
    from pe_ros.core.relay.multi_target_assignment import make_planner
    from pe_ros.core.sim.closed_loop import simulate
    from pe_ros.scenario_file import load

    sc = load(scenario)
    res = simulate(sc, planner=make_planner(method, "zermelo", diagram=False))
    return {"positions": res.positions.tolist(),
            "changes": [list(c) for c in res.assignment_changes]}


def _core_reach(scenario: str) -> dict[str, Any]:
    from pe_ros.solvers import reach

    sc = __import__("pe_ros.scenario_file", fromlist=["load"]).load(scenario)
    args = argparse.Namespace(without=[], preset="fast", grid=None, capture_radius=None,
                              horizon=None)
    problem, settings, _ = reach.build_problem(sc, args)
    from pe_ros.core.capture_game.solve import solve_capture_game

    res = solve_capture_game(problem, settings)
    return {"capture_time": res.capture_time,
            "capture_point": None if res.capture_point is None else
            list(map(float, res.capture_point)), "roles": res.roles,
            "paths": {k: {"times": v.times.tolist(), "positions": v.positions.tolist(),
                          "controls": v.controls.tolist()} for k, v in res.paths.items()}}


def _core_receding(scenario: str) -> dict[str, Any]:
    from pe_ros.core.planners import planner_for
    from pe_ros.core.sim.closed_loop import simulate
    from pe_ros.scenario_file import load

    sc = load(scenario)
    res = simulate(sc, planner=planner_for(sc, mode="reachability"))
    return {"positions": res.positions.tolist(),
            "captures": [[c.time, c.pursuer_id, c.evader_id] for c in res.captures]}


def _core_gtddp(problem: str) -> dict[str, Any]:
    from pe_ros.solvers.gtddp import PROBLEMS

    res = PROBLEMS[problem]().solve()
    return {"x": res.x.tolist(), "u": res.u.tolist(), "v": res.v.tolist(),
            "cost_history": res.cost_history.tolist()}


CORE_CASES: dict[str, Any] = {
    **{f"core-relay-{s}": (lambda s=s: _core_relay(s))
       for s in ("chapter2_one_target", "chapter2_three_targets", "demo", "gtddp_pursuit",
                 "chapter3_case2")},
    **{f"core-zvd-{m}": (lambda m=m: _core_zvd("chapter2_three_targets", m))
       for m in ("I", "II")},
    **{f"core-reach-{s}": (lambda s=s: _core_reach(s))
       for s in ("chapter4_flow107", "chapter4_rankine_three", "chapter4_channel_island",
                 "chapter4_rankine_four_slow")},
    "core-receding-chapter4_flow107_bearing_pi4":
        lambda: _core_receding("chapter4_flow107_bearing_pi4"),
    **{f"core-gtddp-{p}": (lambda p=p: _core_gtddp(p))
       for p in ("pendulum", "sgtddp-pendulum", "pursuit-evasion", "pursuit-evasion-flow")},
}


def run_case(name: str) -> dict[str, Any]:
    """Run one case in this interpreter: {argv, status, output (parsed JSON) or error}."""
    if name in CORE_CASES:
        return _localised({"core": _strip(CORE_CASES[name]())})
    from pe_ros import cli

    argv = ["solve", *CASES[name], "--json", "--quiet"]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = cli.main(argv)
    text = out.getvalue()
    try:
        parsed: Any = _strip(json.loads(text)) if text.strip() else None
    except json.JSONDecodeError:
        parsed = text
    lines = [ln for ln in err.getvalue().splitlines() if ln.startswith(("error:", "warning:"))]
    return _localised({"argv": argv, "status": status, "output": parsed, "messages": lines})


def _localised(x: Any) -> Any:
    """The checkout's own path replaced by ``<repo>`` (a fresh clone lives elsewhere)."""
    if isinstance(x, dict):
        return {k: _localised(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_localised(v) for v in x]
    if isinstance(x, str):
        return x.replace(str(ROOT), "<repo>")
    return x


def _strip(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _strip(v) for k, v in x.items() if k not in VOLATILE}
    if isinstance(x, list):
        return [_strip(v) for v in x]
    return x


def differences(expected: Any, got: Any, where: str = "") -> list[str]:
    """Where ``got`` differs from ``expected`` (floats to 1e-12 relative)."""
    if isinstance(expected, dict) and isinstance(got, dict):
        out = [f"{where}: keys {sorted(set(expected) ^ set(got))} differ"] \
            if set(expected) != set(got) else []
        for k in expected.keys() & got.keys():
            out += differences(expected[k], got[k], f"{where}.{k}")
        return out
    if isinstance(expected, list) and isinstance(got, list):
        if len(expected) != len(got):
            return [f"{where}: length {len(expected)} != {len(got)}"]
        return [d for i, (a, b) in enumerate(zip(expected, got))
                for d in differences(a, b, f"{where}[{i}]")]
    if isinstance(expected, float) and isinstance(got, float) and \
            not isinstance(expected, bool):
        if math.isnan(expected) and math.isnan(got):
            return []
        if expected == got or math.isclose(expected, got, rel_tol=1e-12, abs_tol=1e-300):
            return []
        return [f"{where}: {expected!r} != {got!r}"]
    return [] if expected == got and type(expected) is type(got) else \
        [f"{where}: {expected!r} != {got!r}"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help="(re)write the golden files")
    ap.add_argument("cases", nargs="*", help="case names (default: all)")
    args = ap.parse_args(argv)
    names = args.cases or [*CASES, *CORE_CASES]
    GOLDEN.mkdir(exist_ok=True)
    bad = 0
    for name in names:
        tic = time.perf_counter()
        got = run_case(name)
        path = GOLDEN / f"{name}.json"
        if args.write:
            path.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
            verdict = "written"
        else:
            diff = differences(json.loads(path.read_text()), got)
            verdict = "same" if not diff else f"DIFFERENT: {diff[:5]}"
            bad += bool(diff)
        print(f"{name:48s} status {got.get('status', '-')}  {time.perf_counter() - tic:6.2f} s  "
              f"{verdict}", flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    raise SystemExit(main())
