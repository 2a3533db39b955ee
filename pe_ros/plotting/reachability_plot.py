"""Reachability fronts, usable set and optimal paths of a capture game (Figs. 21-31)."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.capture_game.front_snapshots import front_snapshots
from ..core.capture_game.problem import CaptureGameProblem, CaptureGameResult

COLORS = ("tab:green", "tab:red", "tab:cyan", "tab:orange", "tab:purple", "tab:brown")




def flow_arrows(ax: Any, flow: Any, lower: Any, upper: Any, t: float, arrows: int,
                alpha: float) -> None:
    """The flow at time ``t`` [s] as an ``arrows x arrows`` quiver over ``[lower, upper]``."""
    q = np.stack(np.meshgrid(*[np.linspace(lower[i], upper[i], arrows) for i in range(2)],
                             indexing="ij"), -1)
    w = flow.velocity(q, t)
    ax.quiver(q[..., 0], q[..., 1], w[..., 0], w[..., 1], color="0.3", alpha=alpha)

def zoom_to(ax: Any, points: list[NDArray[np.float64]], lower: Any, upper: Any,
            fraction: float, margin: float) -> None:
    """Equal-aspect 2D axes around ``points`` (a list of ``(n, 2)`` arrays): their box
    widened by ``fraction`` of its largest side plus ``margin`` [m], within the domain
    ``[lower, upper]``, with axis labels in metres."""
    allp = np.vstack(points)
    a, b = allp.min(0), allp.max(0)
    pad = fraction * float(np.max(b - a)) + margin
    ax.set_xlim(max(lower[0], a[0] - pad), min(upper[0], b[0] + pad))
    ax.set_ylim(max(lower[1], a[1] - pad), min(upper[1], b[1] + pad))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")

def plot_capture_game(problem: CaptureGameProblem, result: CaptureGameResult,
                      path: Path | str, *, arrows: int = 20, snapshots: int = 5) -> Path:
    """Fronts at ``snapshots`` times up to the final one (earlier ones fainter), the
    usable set's boundary at those times (dotted black) and at the end (light blue fill, empty
    at capture), flow arrows, paths, X_f."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    grid = result.grid
    assert grid is not None and grid.dimension == 2
    X, Y = grid.points[..., 0], grid.points[..., 1]
    fig, ax = plt.subplots(figsize=(7, 7))
    lo, hi = np.array(grid.lower), np.array(grid.upper)
    flow_arrows(ax, problem.flow, lo, hi, result.t_end, arrows, alpha=0.5)
    pids = [p.id for p in problem.pursuers]
    f = result.fields
    if pids and all(k in f for k in pids):
        cover = np.minimum.reduce([f[k] for k in pids])
        usable = (f[problem.evader.id] <= 0) & (cover >= problem.capture_radius)
        ax.contourf(X, Y, usable.astype(float), levels=[0.5, 1.5], colors=["lightblue"])
    snaps = front_snapshots(result, snapshots, problem.capture_radius,
                            evader_id=problem.evader.id)
    colour = {p.id: COLORS[k % len(COLORS)] for k, p in enumerate(problem.pursuers)}
    colour[problem.evader.id] = "tab:blue"
    for s in snaps[:-1]:                     # earlier fronts (the last one is drawn below)
        for pid, segs in s.fronts.items():
            if len(segs):
                ax.add_collection(LineCollection(segs, colors=colour[pid], alpha=0.35,
                                                 linewidths=0.8))
        if len(s.usable):
            ax.add_collection(LineCollection(s.usable, colors="k", linewidths=1.0,
                                             linestyles="dotted"))
    for k, p in enumerate(problem.pursuers):
        c = COLORS[k % len(COLORS)]
        ax.contour(X, Y, f[p.id], levels=[0.0], colors=[c])
        ax.plot(*p.position, "o", color=c)
        ax.annotate(f"{p.id} ({result.roles.get(p.id, '?')})", p.position, fontsize=8)
    ax.contour(X, Y, f[problem.evader.id], levels=[0.0], colors=["tab:blue"],
               linestyles="dashed")
    ax.plot(*problem.evader.position, "o", color="tab:blue")
    for pid, pth in result.paths.items():
        ax.plot(pth.positions[:, 0], pth.positions[:, 1], "-", lw=1.5,
                color="tab:blue" if pid == problem.evader.id else "magenta")
    for o in problem.obstacles:
        if hasattr(o, "radius"):
            ax.add_patch(plt.Circle(o.center, o.radius, color="0.5"))
    if result.capture_point is not None:
        ax.plot(*result.capture_point, "k*", ms=12)
        ax.annotate("$X_f$", result.capture_point, fontsize=10)
    # zoom to where the game is: the last fronts, the starts and the paths (+ 15 %)
    pts = [np.array([p.position for p in (*problem.pursuers, problem.evader)], float)]
    if snaps:
        pts += [segs.reshape(-1, 2) for segs in snaps[-1].fronts.values() if len(segs)]
    pts += [pth.positions for pth in result.paths.values()]
    zoom_to(ax, pts, lo, hi, 0.15, 2 * float(grid.min_spacing))
    ax.set_title(textwrap.fill(result.message + " - fronts at " + ", ".join(
        f"{s.time:.2f}" for s in snaps) + " s; dotted black: usable set", 90), fontsize=8)
    out = Path(path)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_closed_loop(problem: CaptureGameProblem, result: object, path: Path | str, *,
                     arrows: int = 20) -> Path:
    """Closed-loop trajectories (Fig. 31): pursuers magenta, evader cyan, capture point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    lo, hi = np.array(problem.domain.lower), np.array(problem.domain.upper)
    q = np.stack(np.meshgrid(*[np.linspace(lo[i], hi[i], arrows) for i in range(2)],
                             indexing="ij"), -1)
    w = problem.flow.velocity(q, problem.t0)
    ax.quiver(q[..., 0], q[..., 1], w[..., 0], w[..., 1], color="0.3", alpha=0.5)
    for k, xy in result.trajectories.items():  # type: ignore[attr-defined]
        ev = k == problem.evader.id
        ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:cyan" if ev else "magenta", lw=1.5)
        ax.plot(*xy[0], "o", color="tab:blue" if ev else "tab:red")
        ax.annotate(k, xy[0], fontsize=8)
    for o in problem.obstacles:
        if hasattr(o, "radius"):
            ax.add_patch(plt.Circle(o.center, o.radius, color="0.5"))
    xf = result.capture_point  # type: ignore[attr-defined]
    if xf is not None:
        ax.plot(*xf, "k*", ms=12)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(result.message, fontsize=8)  # type: ignore[attr-defined]
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
