"""GT-DDP / SGT-DDP games of chapters 7-8 offline: pe-ros solve gtddp <problem>.

Problems (data of the dissertation, :mod:`pe_ros.core.gtddp.game_problems`): ``pendulum``
(7.4.1), ``pendulum-stochastic`` (7.4.2, sigma = 4), ``sgtddp-pendulum`` (eqs. 208-210),
``scalar`` (eq. 207), ``cartpole`` (eqs. 212-215), ``pursuit-evasion`` (7.4.3 without flow)
and ``pursuit-evasion-flow`` (7.4.3 in its flow).

Exit status: 0 when the solver converged, or stopped at ``max_iterations`` with the cost
settled (relative change of the last iteration <= ``SETTLED``; a game's cost need not fall
monotonically, so "decreasing" is not the test); 1 otherwise (diverged, no saddle point,
or still moving).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.gtddp import game_problems as gp
from ..core.gtddp.gtddp import GTDDPResult

SETTLED = 1e-3

PROBLEMS: dict[str, Callable[..., gp.GameScenario]] = {
    "pendulum": gp.pendulum_scenario,
    "pendulum-stochastic": lambda **s: gp.pendulum_scenario(sigma=4.0, **s),
    "sgtddp-pendulum": gp.sgtddp_pendulum_scenario,
    "scalar": gp.scalar_scenario,
    "cartpole": gp.cartpole_scenario,
    "pursuit-evasion": lambda **s: gp.pursuit_evasion_scenario(with_flow=False, **s),
    "pursuit-evasion-flow": lambda **s: gp.pursuit_evasion_scenario(with_flow=True, **s),
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``pe-ros solve gtddp``: the problem, and overrides of its steps, iterations,
    gamma and forward pass."""
    p.add_argument("problem", choices=sorted(PROBLEMS), help="game of chapters 7-8")
    p.add_argument("--n-steps", type=int, default=None, help="time steps (default 500)")
    p.add_argument("--max-iterations", type=int, default=None,
                   help="iteration limit (default: the problem's)")
    p.add_argument("--gamma", type=float, default=None,
                   help="Algorithm 2 multiplier in (0, 1] (default: the problem's)")
    p.add_argument("--forward", choices=("nonlinear", "linearized"), default=None,
                   help="forward pass (default nonlinear)")


def settled(res: GTDDPResult) -> bool:
    """Converged, or at the iteration limit with the last relative cost change <= SETTLED."""
    if res.status == "converged":
        return True
    h = res.cost_history
    if res.status != "max_iterations" or h.size < 2:
        return False
    return bool(abs(h[-1] - h[-2]) <= SETTLED * (1.0 + abs(h[-1])))


def _summary(c: np.ndarray) -> dict[str, list[float]]:
    return {"first": c[0].tolist(), "last": c[-1].tolist(), "min": c.min(axis=0).tolist(),
            "max": c.max(axis=0).tolist(), "mean": c.mean(axis=0).tolist()}


def _plot(name: str, res: GTDDPResult, path: Any) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..plotting import gtddp_plot

    if name.startswith("pursuit-evasion"):
        figs = {path: gtddp_plot.plot_pursuit_evasion(res)}
    else:
        cost_path = path.with_name(f"{path.stem}_cost{path.suffix or '.png'}")
        figs = {path: gtddp_plot.plot_states_and_controls(res),
                cost_path: gtddp_plot.plot_cost_history(res)}
    for p, fig in figs.items():
        fig.savefig(p, dpi=120)
        plt.close(fig)
    return [str(p) for p in figs]


def run(args: argparse.Namespace) -> int:
    """Solve the problem; print status, cost per iteration and controls (JSON with ``--json``),
    plot with ``--plot``; returns 0 if :func:`settled`, else 1."""
    overrides = {k: v for k, v in (("n_steps", args.n_steps),
                                   ("max_iterations", args.max_iterations),
                                   ("gamma", args.gamma), ("forward", args.forward))
                 if v is not None}
    scenario = PROBLEMS[args.problem]()
    res = scenario.solve(**overrides)
    ok = settled(res)
    out: dict[str, Any] = {
        "problem": args.problem, "status": res.status, "message": res.message,
        "settled": ok, "iterations": res.iterations,
        "final_cost": float(res.cost) if np.isfinite(res.cost) else None,
        "cost_history": res.cost_history.tolist(),
        "t0": float(res.t[0]), "t_f": float(res.t[-1]), "n_steps": int(res.t.size - 1),
        "x_final": res.x[-1].tolist(), "u": _summary(res.u), "v": _summary(res.v),
        "timings_s": res.timings_s,
    }
    if args.plot is not None:
        out["plot"] = _plot(args.problem, res, args.plot)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{args.problem}: {res.status} ({res.message}), {res.iterations} iterations")
        print("  cost per iteration: " + ", ".join(f"{c:.6g}" for c in res.cost_history))
        print(f"  u: first {res.u[0].round(5).tolist()}, last {res.u[-1].round(5).tolist()}; "
              f"v: first {res.v[0].round(5).tolist()}, last {res.v[-1].round(5).tolist()}")
        print(f"  x(t_f) = {np.round(res.x[-1], 5).tolist()}")
    return 0 if ok else 1
