"""Chapter 3 pursuit-evasion game in a linear flow: pe-ros solve linear-game <scenario>.

Takes the scenario's affine flow w(x) = A x + gamma (eqs. 37-43), its first pursuer and
evader (speeds v_P, v_E) and capture radius l, and reports sigma, zeta, theta (eqs. 50-55),
the BUP s_1..s_4, which barriers (eq. 60) are valid, whether they separate the plane, the
areas of the capture and escape zones in the scenario's ``linear_game`` window, and the
optimal play (eq. 70) from the scenario's initial positions (value vs simulated capture).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from ..core.flow.flow_models import AffineFlow
from ..core.linear_game.linear_flow_barrier import capture_zones, compute_barriers
from ..core.linear_game.linear_flow_game import LinearGameProblem, usable_part
from ..core.linear_game.linear_flow_value import MinTimeValue, optimal_strategy, simulate_game
from ..scenario_file import ScenarioError, load


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``pe-ros solve linear-game``: the scenario and the zone grid resolution."""
    p.add_argument("scenario", help="bundled scenario name or YAML file (affine flow)")
    p.add_argument("--resolution", type=int, default=None,
                   help="zone grid nodes per axis (default: the scenario's)")


def problem_of(scenario) -> tuple[LinearGameProblem, np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """The :class:`LinearGameProblem` of a scenario's 2D affine flow, first pursuer and evader
    (v_P, v_E [m/s]) and capture radius l [m], with their initial positions (2,) [m]. Raises
    ScenarioError if the flow is not 2D affine, a pursuer or evader is missing, or the speeds are
    invalid."""
    flow = scenario.flow
    if getattr(flow, "is_stochastic", False):
        raise ScenarioError(scenario.source, "flow.diffusion",
                            "the linear-flow game (chapter 3) is deterministic; a stochastic "
                            "flow's game is `pe-ros solve stochastic`")
    if not isinstance(flow, AffineFlow) or scenario.dimension != 2:
        raise ScenarioError(scenario.source, "flow.model",
                            "the linear-flow game needs a 2D affine flow")
    if not scenario.pursuers or not scenario.evaders:
        raise ScenarioError(scenario.source, "vehicles", "needs a pursuer and an evader")
    p, e = scenario.pursuers[0], scenario.evaders[0]
    try:
        problem = LinearGameProblem(flow.A, flow.gamma, v_P=p.max_speed, v_E=e.max_speed,
                                    l=scenario.simulation.capture_radius)
    except ValueError as exc:
        raise ScenarioError(scenario.source, "flow/vehicles", str(exc)) from None
    return problem, np.array(p.position), np.array(e.position)


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def run(args: argparse.Namespace) -> int:
    """Print the chapter 3 results of the module docstring (JSON with ``--json``), plot relative
    and inertial frames with ``--plot``; returns 0."""
    sc = load(args.scenario)
    problem, xp, xe = problem_of(sc)
    settings = sc.linear_game
    usable = usable_part(problem)
    barriers = compute_barriers(problem, extent=4.0 * settings.half_width)
    zones = capture_zones(problem, half_width=settings.half_width,
                          resolution=args.resolution or settings.resolution)
    value = MinTimeValue.from_problem(problem)
    v0 = value.evaluate(xe - xp)
    strategy = optimal_strategy(value)
    play = simulate_game(problem, xp, xe, pursuer=strategy, evader=strategy,
                         horizon=settings.horizon, dt=0.005)
    out = {
        "scenario": sc.name,
        "A": problem.A.tolist(), "gamma": problem.gamma.tolist(),
        "v_P": problem.v_P, "v_E": problem.v_E, "l": problem.l,
        "sigma": usable.sigma, "zeta": usable.zeta, "theta": usable.theta,
        "usable_part": usable.kind, "bup": [float(s) for s in usable.bup],
        "barriers": [{"index": b.index, "s": b.s, "status": b.status, "valid": b.valid,
                      "tau_end": _finite(b.tau_end)} for b in barriers.barriers],
        "barriers_separate_plane": barriers.separates,
        "zones": {"method": zones.method, "half_width": settings.half_width,
                  "resolution": int(zones.x.size), "capture_area": zones.capture_area,
                  "escape_area": zones.escape_area},
        "initial": {"pursuer": xp.tolist(), "evader": xe.tolist(),
                    "capture_zone": bool(v0.capturable), "value": _finite(v0.time)},
        "optimal_play": {"captured": play.captured,
                         "capture_time": _finite(play.capture_time), "message": play.message},
    }
    if args.plot is not None:
        out["plot"] = [str(p) for p in _plot(problem, usable, barriers, zones, play, args.plot)]
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{sc.name}: sigma = {usable.sigma:.4f}, zeta = {usable.zeta:.4f}, "
              f"usable part: {usable.kind}")
        print("  BUP s = " + ", ".join(f"{s:.4f}" for s in usable.bup))
        for b in barriers.barriers:
            print(f"  barrier P{b.index}: {b.status}")
        print(f"  barriers separate the plane: {barriers.separates}")
        print(f"  zones ({zones.method}): capture {zones.capture_area:.4f} m^2, "
              f"escape {zones.escape_area:.4f} m^2 in [-{settings.half_width}, "
              f"{settings.half_width}]^2")
        print(f"  from the initial positions: value {v0.time:.4f} s; optimal play: "
              f"{play.message}" + (f" at {play.capture_time:.4f} s" if play.captured else ""))
    return 0


def _plot(problem, usable, barriers, zones, play, path: Path) -> list[Path]:  # type: ignore[no-untyped-def]
    from ..plotting.linear_flow_game_plot import plot_inertial_play, plot_relative_frame

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rel = path.with_name(f"{path.stem}_relative{path.suffix or '.png'}")
    inertial = path.with_name(f"{path.stem}_inertial{path.suffix or '.png'}")
    plot_relative_frame(problem, usable, barriers, zones).savefig(rel, dpi=120)
    plot_inertial_play(problem, play).savefig(inertial, dpi=120)
    return [rel, inertial]
