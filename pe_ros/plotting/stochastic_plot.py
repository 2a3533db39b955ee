"""Mean fronts, augmented sets, confidence ellipses and sampled games (Figs. 38-40)."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from ..core.capture_game.problem import CaptureGameProblem
from ..core.stochastic.moments import ellipse_points
from ..core.stochastic.stochastic_game import StochasticGameResult
from .reachability_plot import flow_arrows, zoom_to

COLORS = ("tab:green", "tab:red", "tab:cyan", "tab:orange", "tab:purple", "tab:brown")


def plot_stochastic_game(problem: CaptureGameProblem, result: StochasticGameResult,
                         path: Path | str, *, samples: Any = None, arrows: int = 20,
                         max_points: int = 2000) -> Path:
    """At T (or the last time): the pursuers' augmented sets (dilated by the capture radius
    too) light grey and the evader's dark grey (Fig. 40), the mean fronts as lines (Fig. 38's
    green curve), each player's confidence ellipse at X_f (magenta), the drift's arrows,
    and, with ``samples`` (a :class:`~pe_ros.core.stochastic.sampled_games.SampledGames`),
    up to ``max_points`` sampled positions at T (Fig. 39's cyan points; pursuers red)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = result.grid
    X, Y = grid.points[..., 0], grid.points[..., 1]
    fig, ax = plt.subplots(figsize=(7, 7))
    lo, hi = np.array(grid.lower), np.array(grid.upper)
    flow_arrows(ax, problem.flow, lo, hi, result.t_end, arrows, alpha=0.4)
    ev = problem.evader.id
    aug, mean = result.augmented_fields, result.mean_fields
    for p in problem.pursuers:
        if p.id in aug:
            ax.contourf(X, Y, aug[p.id], levels=[-1e9, 0.0], colors=["0.85"])
    if ev in aug:
        ax.contourf(X, Y, aug[ev], levels=[-1e9, 0.0], colors=["0.55"])
    for k, p in enumerate(problem.pursuers):
        c = COLORS[k % len(COLORS)]
        if p.id in mean:
            ax.contour(X, Y, mean[p.id], levels=[0.0], colors=[c])
        ax.plot(*p.position, "o", color=c)
        ax.annotate(p.id, p.position, fontsize=8)
    if ev in mean:
        ax.contour(X, Y, mean[ev], levels=[0.0], colors=["tab:blue"], linestyles="dashed")
    ax.plot(*problem.evader.position, "o", color="tab:blue")
    ax.annotate(ev, problem.evader.position, fontsize=8)
    if samples is not None:
        for key, colour in (("P", "tab:red"), ("E", "tab:cyan")):
            pts = samples.final_positions[key][:max_points]
            ax.plot(pts[:, 0], pts[:, 1], ".", ms=1.5, color=colour, alpha=0.5)
    xf = result.capture_point
    if xf is not None:
        for S in result.covariances.values():
            if np.any(S):
                e = ellipse_points(S, result.alpha, 96, center=xf)
                ax.plot(*np.vstack([e, e[:1]]).T, color="magenta", lw=1.0)
        ax.plot(*xf, "k*", ms=12)
        ax.annotate("$X_f$", xf, fontsize=10)
    pts_all = [np.array([p.position for p in (*problem.pursuers, problem.evader)], float)]
    for f in aug.values():
        inside = grid.points[f <= 0.0]
        if len(inside):
            pts_all.append(inside)
    zoom_to(ax, pts_all, lo, hi, 0.1, 2 * float(grid.min_spacing))
    title = result.message + " - grey: augmented sets (pursuers light, with the capture " \
        f"radius {problem.capture_radius:g} m; evader dark); lines: mean fronts; magenta: " \
        "95 % ellipses at X_f"
    if samples is not None:
        title += (f"; {samples.n} sampled games: {samples.probability:.3f} captured by T "
                  f"(seed {samples.seed})")
    ax.set_title(textwrap.fill(title, 90), fontsize=8)
    out = Path(path)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out
