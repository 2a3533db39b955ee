"""Chapter 6 expected capture time by augmented reachable sets: pe-ros solve stochastic <scenario>.

Prop. 6.1: the first time the evader's augmented reachable set (its mean set dilated by the
confidence ellipses, Def. 6.3) lies inside the pursuers', with probability ``beta^2``
(:func:`~pe_ros.core.stochastic.stochastic_game.solve_stochastic_game`). The same options as
``solve reach`` for the grid, horizon and capture radius (a scenario radius below half a
cell is played as point capture); ``--confidence`` is ``beta``.

For an affine steady drift with a constant diffusion the exact reference (support functions,
:mod:`~pe_ros.core.stochastic.affine_reference`) is printed beside the grid's T (one pursuer;
for a team, by the union, the evader's augmented set sampled against each pursuer's exact
set: :class:`~pe_ros.core.stochastic.affine_reference.AffineTeamGame`),
and ``--monte-carlo N`` samples N noisy games (the evader on its mean-game path to X_f, the
pursuer replanning the mean game from the observed states every step,
:mod:`~pe_ros.core.stochastic.sampled_games`) and reports the share captured by T with its
99 % Clopper-Pearson interval, seeded by ``--seed`` (default: the scenario's
``simulation.seed``).

A deterministic flow is played as zero diffusion (the augmented sets are the mean sets,
T is chapter 4's) and the output says so. 3D scenarios are refused (exit 2).
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ..core.level_set import PRESETS
from ..core.stochastic.affine_reference import AffineStochasticGame, AffineTeamGame
from ..core.stochastic.moments import chi2_radius
from ..core.stochastic.sampled_games import STRATEGIES, sample_games
from ..core.stochastic.stochastic_game import (
    COVARIANCE_MODES,
    StochasticGameResult,
    solve_stochastic_game,
)
from ..scenario_file import ScenarioError, load
from .reach import _progress, build_problem, report_warnings


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``pe-ros solve stochastic``: the scenario, confidence, Monte Carlo sample
    count, seed and step [s], level-set preset and grid, horizon [s], capture radius [m] and
    the covariance mode."""
    p.add_argument("scenario", help="bundled scenario name or YAML file")
    p.add_argument("--confidence", type=float, default=0.95,
                   help="confidence beta of the ellipses, in (0, 1) (default 0.95: alpha = "
                        "5.991 in 2D, probability beta^2 = 0.9025)")
    p.add_argument("--rrd", type=Path, default=None, metavar="FILE",
                   help="write the result to a Rerun .rrd: mean fronts, augmented sets, "
                        "ellipses at X_f and, with --monte-carlo, the sampled positions at T")
    p.add_argument("--monte-carlo", type=int, default=0, metavar="N",
                   help="sample N noisy games and report the share captured by T (affine "
                        "drift, constant diffusion, one pursuer)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the sampled games (default: the scenario's simulation.seed)")
    p.add_argument("--mc-dt", type=float, default=0.005,
                   help="Euler-Maruyama step of the sampled games [s] (default 0.005)")
    p.add_argument("--pursuer", choices=STRATEGIES, default="feedback",
                   help="pursuer of the sampled games: feedback (replans the mean game from "
                        "the observed states) or open_loop (its mean-game path)")
    p.add_argument("--preset", choices=sorted(PRESETS), default="default",
                   help="level-set settings preset (default: default = 151 nodes, WENO5)")
    p.add_argument("--grid", type=int, default=None, metavar="N",
                   help="nodes along the domain's longest axis (default: the preset's)")
    p.add_argument("--horizon", type=float, default=None,
                   help="seconds after which the evader has escaped (default: t_max)")
    p.add_argument("--capture-radius", type=float, default=None, metavar="R",
                   help="capture radius [m] (default: the scenario's; 0 = point capture)")
    p.add_argument("--covariance-mode", choices=COVARIANCE_MODES, default="auto",
                   help="one Sigma per set (uniform: affine drift, constant G) or Sigma "
                        "along the characteristics (default auto)")


def _check(args: argparse.Namespace) -> None:
    c = args.confidence
    if not (math.isfinite(c) and 0.0 < c < 1.0):
        raise ValueError(f"--confidence must lie in (0, 1), got {c}")
    if args.monte_carlo < 0:
        raise ValueError(f"--monte-carlo must be >= 0, got {args.monte_carlo}")
    if not (math.isfinite(args.mc_dt) and args.mc_dt > 0):
        raise ValueError(f"--mc-dt must be > 0, got {args.mc_dt}")
    if args.seed is not None and args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")


def _affine_games(problem: Any, confidence: float) -> tuple[AffineStochasticGame, ...] | None:
    """The exact references, one per pursuer against the evader, of a game in an affine
    steady drift with a constant diffusion (or none); ``None`` otherwise."""
    flow = problem.flow
    diffusion = getattr(flow, "diffusion", None) if flow.is_stochastic else None
    if not (flow.is_affine and flow.is_steady):
        return None
    if diffusion is not None and not diffusion.is_constant:
        return None
    origin = np.zeros((1, 2))
    A = np.asarray(flow.jacobian(origin, problem.t0), float)[0]
    b = np.asarray(flow.velocity(origin, problem.t0), float)[0]
    Q = (np.zeros((2, 2)) if diffusion is None
         else np.asarray(diffusion.covariance_rate(origin, problem.t0), float)[0])
    e = problem.evader
    return tuple(AffineStochasticGame(A, b, np.array(p.position), p.max_speed,
                                      np.array(e.position), e.max_speed, Q, Q,
                                      chi2_radius(confidence, 2),
                                      capture_radius=problem.capture_radius, t0=problem.t0)
                 for p in problem.pursuers)


def _affine_game(problem: Any, confidence: float) -> AffineStochasticGame | None:
    """The exact reference of a one-pursuer game (:func:`_affine_games`); ``None`` for a
    team or where it does not apply."""
    games = _affine_games(problem, confidence)
    return games[0] if games is not None and len(games) == 1 else None


def run(args: argparse.Namespace) -> int:
    """Solve, print (JSON with ``--json``), plot (``--plot``) and write an .rrd (``--rrd``);
    0 on capture, else 1."""
    _check(args)
    sc = load(args.scenario)
    if sc.dimension != 2:
        raise ScenarioError(sc.source, "dimension",
                            "solve stochastic is 2D (augmented sets from 2D fronts)")
    args.without = []
    problem, settings, notes = build_problem(sc, args)
    if not sc.flow.is_stochastic:
        notes["diffusion_note"] = ("the scenario's flow is deterministic: played as zero "
                                   "diffusion (augmented sets = mean sets, chapter 4's T)")
    if not problem.prop_4_1:
        raise ScenarioError(sc.source, "vehicles",
                            "chapter 6 needs the evader slower than every pursuer")
    ref = _affine_game(problem, args.confidence)
    if args.monte_carlo and (ref is None or not sc.flow.is_stochastic):
        raise ValueError("--monte-carlo needs a stochastic flow with an affine steady drift, "
                         "a constant diffusion and one pursuer")
    out: dict[str, Any] = {"scenario": sc.name, "preset": args.preset,
                           "grid_shape": list(settings.grid_shape),
                           "capture_radius": problem.capture_radius,
                           "horizon": problem.horizon, "confidence": args.confidence,
                           "alpha": chi2_radius(args.confidence, 2),
                           "pursuers": [p.id for p in problem.pursuers],
                           "evader": problem.evader.id, **notes}
    cb, close = _progress(args.quiet)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        try:
            res = solve_stochastic_game(problem, settings, args.confidence,
                                        covariance_mode=args.covariance_mode, progress=cb)
        finally:
            close()
    report_warnings(caught, out)
    out.update(_result_dict(res))
    team = _affine_games(problem, args.confidence) if ref is None else None
    if ref is not None:
        T_ref = ref.capture_time(problem.t0 + problem.horizon, scan=100)
        out["exact_reference"] = {"capture_time": None if math.isinf(T_ref) else T_ref,
                                  "method": "support functions (affine drift, constant G)"}
    elif team is not None:
        lo, hi = AffineTeamGame(team).capture_interval(problem.t0 + problem.horizon,
                                                       step=0.1, tol=1e-3)
        out["exact_reference"] = {
            "capture_time": None if math.isinf(hi) else 0.5 * (lo + hi),
            "interval": [lo, hi] if math.isfinite(hi) else None,
            "method": "team: the evader's augmented set against each pursuer's exact "
                      "support-function set, bounded by branch and bound (affine drift, "
                      "constant G)"}
    mc = None
    if args.monte_carlo and res.captured and ref is not None:
        seed = sc.simulation.seed if args.seed is None else args.seed
        T = float(res.capture_time)           # type: ignore[arg-type]
        mc = sample_games(ref, args.monte_carlo, seed=seed, T=T, dt=args.mc_dt,
                          pursuer=args.pursuer)
        out["monte_carlo"] = {
            "samples": mc.n, "seed": mc.seed, "dt": mc.dt, "pursuer": mc.pursuer_strategy,
            "capture_time": mc.T, "captured": mc.captured, "probability": mc.probability,
            "interval": list(mc.interval), "level": mc.level,
            "claimed_probability": res.probability}
    if args.plot is not None:
        from ..plotting.stochastic_plot import plot_stochastic_game

        plot_stochastic_game(problem, res, args.plot, samples=mc)
        out["plot"] = str(args.plot)
    if args.rrd is not None:
        from ..viz.stochastic_result import write_stochastic_rrd

        write_stochastic_rrd(args.rrd, res, mc, evader_id=problem.evader.id)
        out["rrd"] = str(args.rrd)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        _print_text(out)
    return 0 if res.captured else 1


def _result_dict(res: StochasticGameResult) -> dict[str, Any]:
    return {"status": res.status, "message": res.message,
            "capture_time": res.capture_time, "probability": res.probability,
            "capture_point": None if res.capture_point is None else
            np.round(res.capture_point, 4).tolist(),
            "covariance_mode": res.covariance_mode,
            "covariances": {k: np.round(v, 6).tolist() for k, v in res.covariances.items()},
            "steps": res.steps, "timings": res.timings}


def _print_text(out: dict[str, Any]) -> None:
    print(out["message"])
    for k in ("capture_note", "diffusion_note", "evader_note"):
        if k in out:
            print(f"  note: {out[k]}")
    ref = out.get("exact_reference")
    if ref is not None and ref["capture_time"] is not None:
        print(f"  exact reference ({ref['method'].split(':')[0].split(' (')[0]}): "
              f"T={ref['capture_time']:.4f} s")
    mc = out.get("monte_carlo")
    if mc is not None:
        lo, hi = mc["interval"]
        print(f"  monte carlo: {mc['captured']}/{mc['samples']} captured by T "
              f"({mc['probability']:.4f}, {100 * mc['level']:g} % CP [{lo:.4f}, {hi:.4f}]; "
              f"claimed {mc['claimed_probability']:.4f}; seed {mc['seed']}, "
              f"{mc['pursuer']} pursuer)")
