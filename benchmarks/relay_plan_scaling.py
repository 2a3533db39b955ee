"""Offline cost of one relay decision (``RelayPlanner.plan``) at 100 and 1000 pursuers.

The fleet state is the one of ``benchmarks/live_loop.py`` (its ``scenario_yaml``: N pursuers
on a 1.5 m lattice, N // 4 evaders 60 m away fleeing at 0.5 m/s, chapter 2's uniform
time-varying wind), run offline: each step the planner's commands go to the fleet and the
fleet steps (dt = 0.05 s), as in the live loop, and only ``plan`` is timed. After
``--warmup`` steps (compilation, caches) the median of ``--steps`` steps is one run's figure.

Trees: ``current`` (this tree), ``current-full`` (this tree with ``relay_assignment(...,
prune=False)``, i.e. every pursuer-target pair of eq. (7) solved: what the pruning alone
saves) and, with ``--baseline DIR``, another source tree (``git archive <commit> pe_ros config
| tar -x -C DIR``). Each run is its own process (``PYTHONPATH`` = the tree), interleaved
tree by tree for ``--repeats`` rounds; printed: the median over runs [min-max] per tree and
size, the ratio to the baseline, the pairs solved of all n m, and whether every decision of
every tree was the same bit for bit (a digest of ids, roles, times, intercept points and
commands of every step).

    python benchmarks/relay_plan_scaling.py [--sizes 100 1000] [--baseline DIR]
        [--steps 7] [--warmup 3] [--repeats 5]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _digest(h: Any, decision: Any) -> None:
    """Everything the planner node publishes of a decision, as bytes."""
    for a in decision.assignments:
        h.update(f"{a.pursuer_id}|{a.target_id}|{a.role}|".encode())
        h.update(np.float64(a.time_to_intercept).tobytes())
        h.update(np.asarray(a.intercept_point, dtype=float).tobytes())
    for vid in sorted(decision.controls):
        h.update(vid.encode())
        h.update(np.asarray(decision.controls[vid], dtype=float).tobytes())
    h.update("|".join(decision.target_ids).encode())


def worker(n: int, evaders: int | None, steps: int, warmup: int, full: bool) -> dict:
    """One run in this process (``pe_ros`` from PYTHONPATH): per-step plan times."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from live_loop import scenario_yaml

    from pe_ros import scenario_file
    from pe_ros.core.relay import relay_pursuit
    from pe_ros.core.sim.fleet import Fleet

    sc = scenario_file.parse(scenario_yaml(n, evaders))
    fleet, flow = Fleet(sc), sc.flow
    if full:
        def plan(snap):  # type: ignore[no-untyped-def]
            return relay_pursuit.relay_assignment(snap, flow, prune=False)
    else:
        planner = relay_pursuit.RelayPlanner()

        def plan(snap):  # type: ignore[no-untyped-def]
            return planner.plan(snap, flow)
    h = hashlib.sha256()
    times: list[float] = []
    pairs: list[int] = []
    total = 0
    for k in range(warmup + steps):
        snap = fleet.snapshot()
        t0 = time.perf_counter()
        decision = plan(snap)
        elapsed = time.perf_counter() - t0
        if k >= warmup:
            times.append(elapsed)
        _digest(h, decision)
        ids = [vid for vid in decision.controls]
        fleet.set_commands(fleet.index_of(ids), np.array([decision.controls[v] for v in ids]))
        fleet.step()
        if not full and k == warmup:
            pairs.append(_pairs_solved(snap, flow))
        total = int(len(snap.index("pursuer")) * len(decision.target_ids))
    return {"times": times, "digest": h.hexdigest(), "pairs": pairs, "total": total}


def _pairs_solved(snap, flow) -> int:  # type: ignore[no-untyped-def]
    """Pairs the pruned solve solves at this state (-1 in a tree without pruning)."""
    try:
        from pe_ros.core.relay.pair_pruning import best_intercepts
    except ImportError:
        return -1
    p = snap.index("pursuer")
    e = [i for i in snap.index("evader") if not snap.captured[i]]
    return best_intercepts(snap.positions[p], snap.max_speeds[p], snap.positions[e], flow,
                           snap.time).pairs_solved


def run(tree: Path, n: int, args: argparse.Namespace, full: bool) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS="1")
    cmd = [sys.executable, __file__, "--worker", str(n), "--steps", str(args.steps),
           "--warmup", str(args.warmup)]
    if args.evaders is not None:
        cmd += ["--evaders", str(args.evaders)]
    if full:
        cmd.append("--full")
    out = subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{tree} N={n}: worker failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 1000])
    ap.add_argument("--evaders", type=int, default=None, help="default: max(3, N // 4)")
    ap.add_argument("--steps", type=int, default=7, help="timed steps per run (median)")
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=5, help="runs per tree and size")
    ap.add_argument("--baseline", type=Path, default=None)
    ap.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--full", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker is not None:
        print(json.dumps(worker(args.worker, args.evaders, args.steps, args.warmup,
                                args.full)))
        return
    trees: list[tuple[str, Path, bool]] = [("current", ROOT, False),
                                           ("current-full", ROOT, True)]
    if args.baseline is not None:
        trees.insert(0, ("baseline", args.baseline.resolve(), False))
    print(f"relay plan per step, medians of {args.steps} steps per run, {args.repeats} runs "
          f"per tree interleaved; load average {os.getloadavg()[0]:.1f}")
    for n in args.sizes:
        runs: dict[str, list[dict]] = {name: [] for name, _, _ in trees}
        for _ in range(args.repeats):
            for name, tree, full in trees:
                runs[name].append(run(tree, n, args, full))
        digests = {r["digest"] for rs in runs.values() for r in rs}
        ref = trees[0][0]
        ref_ms = statistics.median(statistics.median(r["times"]) for r in runs[ref]) * 1e3
        pairs = [p for r in runs["current"] for p in r["pairs"]]
        total = runs["current"][0]["total"]
        print(f"N = {n} pursuers, {total // n} targets ({total} pairs); pruned solve: "
              f"{statistics.median(pairs):.0f} pairs solved; decisions of every run "
              f"identical: {'yes' if len(digests) == 1 else 'NO'}")
        for name, _, _ in trees:
            med = [statistics.median(r["times"]) * 1e3 for r in runs[name]]
            m = statistics.median(med)
            print(f"  {name:>13}: {m:8.2f} ms [{min(med):.2f}-{max(med):.2f}]"
                  f"  {ref_ms / m:6.2f}x vs {ref}")
    print(f"(load average at the end {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
