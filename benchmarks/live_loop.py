"""The live loop over real DDS: lockstep steps per wall second and the loop latency.

For each fleet size N a relay scenario with N pursuers and max(3, N // 4) evaders (``--evaders``)
is written
(uniform time-varying wind of chapter 2, evaders fleeing 60 m away so that nobody is caught
during the measurement), and ``fleet_sim``, ``flow_field_server`` and ``planner`` are started
as separate processes (``python -m pe_ros.nodes.<node>``) on their own ROS_DOMAIN_ID with
localhost-only discovery, lockstep on, as fast as possible (real_time_factor 0). A probe node
in this process subscribes to ``/clock``, which fleet_sim publishes first at every step.

In lockstep the next state is published only once every pursuer's command for the previous
one has arrived, so the wall interval between two consecutive steps is the loop latency
state -> planner -> commands -> state (all three processes, DDS both ways). After
``--warmup`` steps the intervals of ``--windows`` consecutive windows of ``--window-steps``
steps each are kept; a window's rate is its steps over its wall time. Printed per N: the
median window rate [min-max] and p50 / p99 of all kept intervals, and the number of lockstep
timeouts fleet_sim logged (0 expected: a timeout would pace the loop instead of the nodes).

``--profile S`` samples each node with py-spy (when installed) for S wall seconds once the
warm-up is over and prints where each process spends its time (own samples per function).

``--baseline DIR`` runs the nodes of another source tree (e.g. ``git archive <commit> | tar
-x -C DIR``) interleaved with this one, size by size and repetition by repetition, and prints
the ratio of rates in the same run. ``--param node:name:=value`` passes node parameters
(applied to the current tree only); ``--variant LABEL=node:name:=value,...`` runs the
current tree again with other parameters, interleaved with the rest.

    python benchmarks/live_loop.py [--sizes 12 100 1000] [--windows 5] [--window-steps 40]
"""

from __future__ import annotations

import argparse
import collections
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NODES = ("flow_field_server", "planner", "fleet_sim")


def scenario_yaml(n: int, evaders: int | None = None) -> str:
    """A relay scenario: ``n`` pursuers on a square lattice (1.5 m) about the origin and
    ``evaders`` (default max(3, n // 4)) evaders on a line 60 m away, fleeing along +x at
    0.5 m/s (pursuers 1.2 m/s, wind |w| <= 0.5: capture guaranteed, eq. 32, but not within
    the measurement)."""
    m = max(3, n // 4) if evaders is None else evaders
    side = int(np.ceil(np.sqrt(n)))
    lines = [
        f"name: live_loop_{n}",
        f"description: \"live-loop benchmark, {n} pursuers, {m} evaders\"",
        "dimension: 2",
        "domain: {lower: [-100.0, -100.0], upper: [1000.0, 1000.0]}",
        "flow:",
        "  model: uniform_time_varying",
        "  velocity: [\"-0.2 - 0.2*cos(t)\", \"0.3\"]",
        "  speed_bound: 0.5",
        "simulation: {dt: 0.05, t_max: 10000.0, capture_radius: 0.1, real_time_factor: 0.0,",
        "             lockstep: true, lockstep_timeout: 60.0}",
        "planner: {mode: relay, law: zermelo, method: I}",
        "grid: {shape: [11, 11], publish_period: 0.5}",
        "vehicles:",
    ]
    for k in range(n):
        x, y = 1.5 * (k % side), 1.5 * (k // side)
        lines.append(f"  - {{id: p{k}, role: pursuer, position: [{x:.2f}, {y:.2f}], "
                     "max_speed: 1.2}")
    for k in range(m):
        lines.append(f"  - {{id: e{k}, role: evader, position: [60.0, {1.0 * k:.2f}], "
                     "max_speed: 0.64, affected_by_flow: false, "
                     "behaviour: {type: fixed_velocity, velocity: [0.5, 0.0]}}")
    return "\n".join(lines) + "\n"


@dataclass
class Run:
    """One measured run of one tree at one size."""

    rates: list[float] = field(default_factory=list)      # steps / wall s per window
    intervals: list[float] = field(default_factory=list)  # wall s between steps
    timeouts: int = 0
    error: str = ""


def measure(n: int, src: Path, args: argparse.Namespace, domain: int, workdir: Path,
            params: dict[str, dict[str, str]]) -> Run:
    """Start the three nodes of ``src`` for ``n`` pursuers and time the lockstep loop."""
    import rclpy
    from pe_ros_interfaces.msg import RunStatus
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from pe_ros.nodes import common

    scen = workdir / f"live_loop_{n}.yaml"
    scen.write_text(scenario_yaml(n, args.evaders))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=str(src), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx, domain_id=domain)
    node = rclpy.create_node("live_loop_probe", context=ctx)
    stamps: list[float] = []
    status: list[str] = []
    node.create_subscription(Clock, common.CLOCK, lambda _m: stamps.append(time.monotonic()),
                             common.SENSOR)
    node.create_subscription(RunStatus, common.RUN_STATUS,
                             lambda m: status.append(m.reason), common.LATCHED)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    procs: dict[str, subprocess.Popen] = {}
    logs: dict[str, Path] = {}
    run = Run()
    need = args.warmup + args.windows * args.window_steps + 1
    spies: dict[str, subprocess.Popen] = {}
    try:
        for name in NODES:
            p = {"scenario": str(scen), **params.get(name, {})}
            if name == "fleet_sim":
                p.update(wait_for_nodes="[planner, flow_field_server]",
                         wait_for_subscribers="2", start_delay="1.0")
            cmd = [sys.executable, "-m", f"pe_ros.nodes.{name}", "--ros-args"]
            for k, v in p.items():
                cmd += ["-p", f"{k}:={v}"]
            logs[name] = workdir / f"{name}_{n}_{domain}.log"
            procs[name] = subprocess.Popen(cmd, stdout=logs[name].open("w"),
                                           stderr=subprocess.STDOUT, env=env, cwd=src,
                                           start_new_session=True)
        deadline = time.monotonic() + args.timeout
        while len(stamps) < need and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if args.profile and not spies and len(stamps) >= args.warmup:
                spies = start_profiles(procs, args.profile, args.profile_dir, f"{n}_{domain}")
            dead = [k for k, pr in procs.items() if pr.poll() is not None]
            if dead:
                run.error = f"{dead[0]} exited: see {logs[dead[0]]}"
                break
            if status and status[-1] not in ("running",):
                run.error = f"run ended: {status[-1]}"
                break
        if len(stamps) < need and not run.error:
            run.error = f"only {len(stamps)} of {need} steps in {args.timeout} s"
        kept = np.array(stamps[args.warmup:need])
        for w in range(min(args.windows, (len(kept) - 1) // args.window_steps)):
            a = kept[w * args.window_steps:(w + 1) * args.window_steps + 1]
            run.rates.append(args.window_steps / float(a[-1] - a[0]))
            run.intervals.extend(np.diff(a).tolist())
    finally:
        for sp in spies.values():
            try:
                sp.wait(timeout=args.profile + 30)
            except subprocess.TimeoutExpired:
                sp.kill()
        for name in spies:
            print_profile(name, n, args.profile_dir / f"profile_{name}_{n}_{domain}.txt")
        for pr in procs.values():
            if pr.poll() is None:
                pr.send_signal(signal.SIGINT)
        for pr in procs.values():
            try:
                pr.wait(timeout=15)
            except subprocess.TimeoutExpired:
                pr.kill()
                pr.wait()
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=ctx)
    if "fleet_sim" in logs and logs["fleet_sim"].exists():
        run.timeouts = logs["fleet_sim"].read_text().count("lockstep timeout")
    return run


def start_profiles(procs: dict[str, subprocess.Popen], seconds: float, workdir: Path,
                   tag: str) -> dict[str, subprocess.Popen]:
    """py-spy record on every node process (raw stacks into ``workdir``); {} without py-spy."""
    spy = shutil.which("py-spy") or shutil.which("py-spy", path=str(Path(sys.executable).parent))
    if spy is None:
        print("(no py-spy: no profile)")
        return {}
    return {name: subprocess.Popen(
        [spy, "record", "-d", str(int(seconds)), "-r", "100", "-p", str(pr.pid), "-f", "raw",
         "-o", str(workdir / f"profile_{name}_{tag}.txt")],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for name, pr in procs.items()}


def print_profile(name: str, n: int, path: Path, top: int = 12) -> None:
    """The functions with the most own samples, and the share of samples inside a few
    functions of interest (inclusive), of one py-spy raw file."""
    if not path.exists():
        return
    own: collections.Counter[str] = collections.Counter()
    inside: collections.Counter[str] = collections.Counter()
    total = 0
    for line in path.read_text().splitlines():
        stack, _, count = line.rpartition(" ")
        k = int(count)
        total += k
        frames = stack.split(";")
        own[frames[-1]] += k
        for f in set(frames):
            inside[f.split(" (")[0]] += k
    print(f"-- profile {name} N={n}: {total} samples; own time:")
    for f, k in own.most_common(top):
        print(f"   {100 * k / total:5.1f}%  {f}")
    print("   inclusive: " + ", ".join(
        f"{f} {100 * k / total:.0f}%" for f, k in inside.most_common(40)
        if not f.startswith(("<module>", "_run", "main", "run_node", "spin", "Executor.spin"))
        )[:900])


def summary(runs: list[Run]) -> tuple[float, float, float, float, float, int, str]:
    rates = [r for run in runs for r in run.rates]
    iv = np.array([x for run in runs for x in run.intervals]) * 1e3
    errors = "; ".join(run.error for run in runs if run.error)
    if not rates:
        return (float("nan"),) * 5 + (0, errors)  # type: ignore[return-value]
    return (statistics.median(rates), min(rates), max(rates), float(np.percentile(iv, 50)),
            float(np.percentile(iv, 99)), sum(run.timeouts for run in runs), errors)


def node_params(items: list[str]) -> dict[str, dict[str, str]]:
    """``node:name:=value`` items -> {node: {name: value}}."""
    params: dict[str, dict[str, str]] = {}
    for item in items:
        node, _, rest = item.partition(":")
        name, _, value = rest.partition(":=")
        params.setdefault(node, {})[name] = value
    return params


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[12, 100, 1000])
    ap.add_argument("--evaders", type=int, default=None,
                    help="evaders per scenario (default max(3, N // 4))")
    ap.add_argument("--windows", type=int, default=5, help="windows per run (median of these)")
    ap.add_argument("--window-steps", type=int, default=40)
    ap.add_argument("--warmup", type=int, default=20, help="steps skipped first")
    ap.add_argument("--repeats", type=int, default=1, help="runs per size and tree")
    ap.add_argument("--timeout", type=float, default=300.0, help="wall s per run at most")
    ap.add_argument("--profile", type=float, default=0.0,
                    help="wall s of py-spy sampling per node after the warm-up (0: none)")
    ap.add_argument("--profile-dir", type=Path, default=Path(tempfile.gettempdir()),
                    help="where the py-spy stacks are kept")
    ap.add_argument("--baseline", type=Path, default=None,
                    help="source tree of the baseline (interleaved with this tree)")
    ap.add_argument("--param", action="append", default=[],
                    help="node:name:=value for the current tree's nodes (repeatable)")
    ap.add_argument("--variant", action="append", default=[],
                    help="LABEL=node:name:=value[,node:name:=value...]: the current tree "
                         "again with these parameters, interleaved with the others "
                         "(repeatable)")
    args = ap.parse_args()
    params = node_params(args.param)
    trees = [("current", ROOT, params)]
    for item in args.variant:
        label, _, spec = item.partition("=")
        trees.append((label, ROOT, node_params(spec.split(",") if spec else [])))
    if args.baseline is not None:
        trees.insert(0, ("baseline", args.baseline.resolve(), {}))
    domain = 60 + os.getpid() % 30
    print(f"live loop: relay, lockstep, nodes as processes; {args.windows} windows of "
          f"{args.window_steps} steps after {args.warmup} per run, {args.repeats} run(s)")
    print(f"{'tree':>9} {'N':>5} {'steps/s median [min-max]':>28} {'p50 ms':>8} "
          f"{'p99 ms':>8} {'timeouts':>8}")
    results: dict[tuple[str, int], list[Run]] = {}
    with tempfile.TemporaryDirectory(prefix="live_loop-") as tmp:
        for n in args.sizes:
            for _ in range(args.repeats):
                for label, src, p in trees:
                    results.setdefault((label, n), []).append(
                        measure(n, src, args, domain, Path(tmp), p))
            for label, _, _ in trees:
                med, lo, hi, p50, p99, tmo, err = summary(results[(label, n)])
                print(f"{label:>9} {n:>5} {med:>12.1f} [{lo:.1f}-{hi:.1f}]{'':>6} "
                      f"{p50:>8.1f} {p99:>8.1f} {tmo:>8d}" + (f"  ({err})" if err else ""),
                      flush=True)
            if args.baseline is not None:
                base = summary(results[("baseline", n)])
                for label, _, _ in trees[1:]:
                    cur = summary(results[(label, n)])
                    print(f"{'ratio':>9} {n:>5} {cur[0] / base[0]:>12.2f}x steps/s, p99 "
                          f"{base[4] / cur[4]:.2f}x lower ({label} / baseline)", flush=True)


if __name__ == "__main__":
    main()
