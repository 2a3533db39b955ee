"""Relay (eq. 7) vs predictive assignment vs the best single pursuer, on random chapter 2
scenarios (issue 18): closed-loop capture times.

    python benchmarks/predictive_assignment.py [--count 500] [--seed 0]
        [--variants straight,turning,noisy] [--noise 0.1] [--turn-mean 2.0] [--out FILE]
        [--start K]
    python benchmarks/predictive_assignment.py --summarise FILE [FILE ...]

Scenario k of a variant is drawn from ``numpy.random.default_rng([seed, k])`` (the same k
gives the same pursuers, target and flow in every variant), in the chapter 2 setting of
section 2.7 (``config/scenarios/chapter2_one_target.yaml``: dt 0.05 s, t_max 30 s, capture
radius 0.1 m, u_bar = 1.2 m/s):

* 12 pursuers uniform in [-2, 12]^2 m; one target uniform in [2, 8]^2 m, not affected by
  the flow (eq. 6), speed q uniform in [0.3, 0.64] m/s (q < u_bar - w_bar = 0.7: eq. 18
  guarantees capture), heading uniform in [0, 2 pi);
* the flow, with probability 1/2 each: the chapter 2 wind w(t) = [-0.2 - 0.2 cos(t + phi),
  0.3] rotated by an angle theta (phi, theta uniform in [0, 2 pi); |w| <= 0.5), or a steady
  uniform wind of speed uniform in [0, 0.5] m/s and uniform direction.

Variants: ``straight`` - the target keeps its heading; ``turning`` - it takes a new uniform
heading at the events of a Poisson process of mean spacing ``--turn-mean`` s (prediction
can mislead); ``noisy`` - straight, but every planner observes the target's position with
independent N(0, noise^2) errors per coordinate and state (the predictive estimator is told
that sigma). Per scenario: the relay (mode ``relay``), the predictive relay (mode
``predictive``, default estimator: 1 s window, 5 samples) and the best single pursuer with
hindsight: the fastest capture by one pursuer alone steering by eq. (7) (the comparison of
section 2.7), found exactly by running pursuers in order of the lower bound
(|Y| - eps) / (u_bar + w_bar + q) until it passes the best time found. Uncaptured: t = inf.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace

import numpy as np
from tqdm import tqdm

from pe_ros import scenario_file
from pe_ros.core.flow.flow_models import UniformFlow, UniformTimeVaryingFlow
from pe_ros.core.relay.predictive_planner import PredictivePlanner, PredictiveSettings
from pe_ros.core.relay.relay_pursuit import RelayPlanner
from pe_ros.core.relay.target_velocity import VelocityEstimatorSettings
from pe_ros.core.sim.closed_loop import simulate
from pe_ros.core.sim.decision import Decision
from pe_ros.core.sim.fleet import FleetSnapshot
from pe_ros.core.sim.scenario import EVADER, PURSUER, Behaviour, Scenario, VehicleSpec

U_BAR, W_BAR = 1.2, 0.5


def draw(base: Scenario, seed: int, k: int, variant: str, turn_mean: float
         ) -> tuple[Scenario, list[tuple[float, float]]]:
    """Scenario k (module docstring) and the target's heading schedule [(t, heading)]."""
    rng = np.random.default_rng([seed, k])
    P = rng.uniform(-2.0, 12.0, (12, 2))
    E = rng.uniform(2.0, 8.0, 2)
    q = rng.uniform(0.3, 0.64)
    heading = rng.uniform(0, 2 * np.pi)
    if rng.uniform() < 0.5:
        phi, th = (float(a) for a in rng.uniform(0, 2 * np.pi, 2))
        c, s = float(np.cos(th)), float(np.sin(th))
        x, y = f"(-0.2 - 0.2*cos(t + {phi!r}))", "0.3"
        flow = UniformTimeVaryingFlow([f"{c!r}*{x} - {s!r}*{y}", f"{s!r}*{x} + {c!r}*{y}"],
                                      speed_bound=W_BAR)
    else:
        speed, ang = rng.uniform(0, W_BAR), rng.uniform(0, 2 * np.pi)
        flow = UniformFlow([speed * np.cos(ang), speed * np.sin(ang)])
    schedule = [(0.0, float(heading))]
    turn_rng = np.random.default_rng([seed, k, 1])
    while variant == "turning" and schedule[-1][0] < base.simulation.t_max:
        schedule.append((schedule[-1][0] + float(turn_rng.exponential(turn_mean)),
                         float(turn_rng.uniform(0, 2 * np.pi))))
    v = q * np.array([np.cos(heading), np.sin(heading)])
    behaviour = (Behaviour("external") if variant == "turning"
                 else Behaviour("fixed_velocity", velocity=tuple(v.tolist())))
    vehicles = [VehicleSpec(f"p{i + 1}", PURSUER, tuple(P[i].tolist()), U_BAR)
                for i in range(12)]
    vehicles.append(VehicleSpec("e1", EVADER, tuple(E.tolist()), float(q), behaviour, False))
    return replace(base, flow=flow, vehicles=tuple(vehicles), name=f"random_{k}"), schedule


class TurningTarget:
    """The target's strategy in the ``turning`` variant: speed q along the heading of the
    schedule's latest entry (a chain's first planner)."""

    def __init__(self, q: float, schedule: list[tuple[float, float]]) -> None:
        self.q, self.schedule = q, schedule

    def plan(self, snapshot: FleetSnapshot, flow, *, upstream=None) -> Decision:  # type: ignore[no-untyped-def]
        h = [hd for t0, hd in self.schedule if t0 <= snapshot.time + 1e-12][-1]
        return Decision(snapshot.time, (), {"e1": self.q * np.array([np.cos(h), np.sin(h)])})


class NoisyObservations:
    """A planner that sees every evader's position with N(0, sigma^2) errors."""

    def __init__(self, planner, sigma: float, seed: tuple[int, ...]) -> None:  # type: ignore[no-untyped-def]
        self.planner, self.sigma = planner, sigma
        self.rng = np.random.default_rng(seed)

    def plan(self, snapshot: FleetSnapshot, flow, *, upstream=None) -> Decision:  # type: ignore[no-untyped-def]
        pos = snapshot.positions.copy()
        ev = snapshot.index(EVADER)
        pos[ev] += self.rng.normal(0.0, self.sigma, (len(ev), pos.shape[1]))
        return self.planner.plan(replace(snapshot, positions=pos), flow, upstream=upstream)


def capture_time(sc: Scenario, planner, target) -> float:  # type: ignore[no-untyped-def]
    chain = [planner] if target is None else [target, planner]
    r = simulate(sc, planner=chain)
    return r.capture_time if r.success else math.inf


def run_one(base: Scenario, seed: int, k: int, variant: str, args: argparse.Namespace
            ) -> dict[str, float]:
    sc, schedule = draw(base, seed, k, variant, args.turn_mean)
    q = sc.evaders[0].max_speed

    def target():  # type: ignore[no-untyped-def]
        return TurningTarget(q, schedule) if variant == "turning" else None

    def observe(planner):  # type: ignore[no-untyped-def]
        if variant == "noisy":
            return NoisyObservations(planner, args.noise, (seed, k, 2))
        return planner

    est = VelocityEstimatorSettings(position_noise=args.noise if variant == "noisy" else 0.0)
    out = {
        "relay": capture_time(sc, observe(RelayPlanner()), target()),
        "predictive": capture_time(
            sc, observe(PredictivePlanner(PredictiveSettings(estimator=est))), target()),
    }
    E = np.array(sc.evaders[0].position)
    eps = sc.simulation.capture_radius
    bounds = sorted((max(0.0, float(np.linalg.norm(np.array(p.position) - E)) - eps)
                     / (U_BAR + W_BAR + q), p.id) for p in sc.pursuers)
    best, runs = math.inf, 0
    for lower, pid in bounds:
        if lower >= best:
            break
        runs += 1
        best = min(best, capture_time(sc.with_pursuers([pid]), observe(RelayPlanner()),
                                      target()))
    out["single"] = best
    out["single_runs"] = runs
    return out


def summarise(variant: str, rows: list[dict[str, float]], dt: float) -> str:
    keys = ("relay", "predictive", "single")
    T = {key: np.array([r[key] for r in rows]) for key in keys}
    lines = [f"== {variant}: {len(rows)} scenarios =="]
    lines.append(f"{'':>12} {'median':>8} {'p90':>8} {'mean':>8} {'uncaptured':>10} "
                 f"{'wins':>6} {'ties':>6}")
    stack = np.stack([T[key] for key in keys])
    best = stack.min(axis=0)
    at_best = stack <= best + 0.5 * dt
    alone = at_best & (at_best.sum(axis=0) == 1)
    for i, key in enumerate(keys):
        x = T[key]
        fin = x[np.isfinite(x)]
        lines.append(
            f"{key:>12} {np.median(x):8.2f} {np.percentile(x, 90):8.2f} "
            f"{fin.mean() if len(fin) else math.nan:8.2f} {int(np.sum(~np.isfinite(x))):>10d} "
            f"{np.mean(alone[i]):6.1%} {np.mean(at_best[i] & ~alone[i]):6.1%}")
    r, p, s = T["relay"], T["predictive"], T["single"]
    both = np.isfinite(r) & np.isfinite(p) & (r > 0)      # t = 0: captured at the start
    ratio = p[both] / r[both]
    worst = int(np.flatnonzero(both)[np.argmax(ratio)])
    lines.append(f"predictive / relay: median {np.median(ratio):.3f}, p10 "
                 f"{np.percentile(ratio, 10):.3f}, p90 {np.percentile(ratio, 90):.3f}; "
                 f"predictive faster in {np.mean(p < r - 0.5 * dt):.1%}, equal in "
                 f"{np.mean(np.abs(p - r) <= 0.5 * dt):.1%}, slower in "
                 f"{np.mean(p > r + 0.5 * dt):.1%}")
    lines.append(f"worst case predictive vs relay: scenario k = {worst}: predictive "
                 f"{p[worst]:.2f} s, relay {r[worst]:.2f} s (x{ratio.max():.3f}); "
                 f"largest loss {np.max(p[both] - r[both]):.2f} s")
    pos = np.isfinite(s) & np.isfinite(r) & (s > 0)
    lines.append(f"relay slower than the best single pursuer in {np.mean(r > s + 0.5 * dt):.1%}"
                 f" (by x{np.max(r[pos] / s[pos]):.2f} at most); "
                 f"predictive slower than it in {np.mean(p > s + 0.5 * dt):.1%}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=500)
    ap.add_argument("--start", type=int, default=0, help="first scenario index k")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variants", default="straight,turning,noisy")
    ap.add_argument("--noise", type=float, default=0.1, help="observation sigma [m] (noisy)")
    ap.add_argument("--turn-mean", type=float, default=2.0,
                    help="mean time between heading changes [s] (turning)")
    ap.add_argument("--out", default=None,
                    help="append one JSON line per scenario to this file (as it runs)")
    ap.add_argument("--summarise", nargs="+", default=None, metavar="JSONL",
                    help="only print the summary of rows written by --out (runs merged)")
    args = ap.parse_args()
    base = scenario_file.load("chapter2_one_target")
    dt = base.simulation.dt
    if args.summarise:
        rows: dict[str, dict[int, dict[str, float]]] = {}
        for path in args.summarise:
            with open(path) as f:
                for line in f:
                    r = json.loads(line)
                    rows.setdefault(r["variant"], {})[r["k"]] = r
        for variant, by_k in rows.items():
            print(summarise(variant, [by_k[k] for k in sorted(by_k)], dt))
        return
    start = time.perf_counter()
    for variant in args.variants.split(","):
        done = []
        for k in tqdm(range(args.start, args.start + args.count), desc=variant,
                      file=sys.stderr, mininterval=5.0):
            row = run_one(base, args.seed, k, variant, args)
            done.append(row)
            if args.out:
                with open(args.out, "a") as f:     # inf is written as Infinity
                    f.write(json.dumps({"variant": variant, "k": k, "seed": args.seed,
                                        **row}) + "\n")
        print(summarise(variant, done, dt), flush=True)
    print(f"({time.perf_counter() - start:.0f} s wall, seed {args.seed})")


if __name__ == "__main__":
    main()
