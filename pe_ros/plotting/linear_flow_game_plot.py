"""Figures of chapter 3 (Figs. 15-20): terminal circle, barriers, zones, optimal play.

Sinks only: every function takes core result objects and draws them on a matplotlib axis.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from pe_ros.core.linear_game.linear_flow_barrier import BarrierSet, CaptureZones, CharacteristicFan
from pe_ros.core.linear_game.linear_flow_game import (
    LinearGameProblem,
    RetrogressivePaths,
    UsablePart,
)
from pe_ros.core.linear_game.linear_flow_value import GameTrajectory

BARRIER_COLOURS = ("tab:red", "tab:green", "tab:orange", "tab:blue")


def plot_terminal_circle(ax: Axes, problem: LinearGameProblem, usable: UsablePart) -> None:
    """Fig. 15: usable part (black), non-usable part (red) and the BUP points."""
    s = np.linspace(0.0, 2 * np.pi, 721)
    ok = usable.is_usable(s)
    circ = problem.l * np.stack([np.cos(s), np.sin(s)], -1)
    ax.plot(*np.where(ok[:, None], circ, np.nan).T, "k", lw=2, label="usable part")
    ax.plot(*np.where(~ok[:, None], circ, np.nan).T, "r", lw=2, label="non-usable part")
    for i, sb in enumerate(usable.bup):
        p = problem.l * np.array([np.cos(sb), np.sin(sb)])
        ax.plot(*p, "ko", ms=4)
        ax.annotate(f"$P_{i + 1}$", p * 1.15, ha="center", va="center")
    ax.set_aspect("equal")


def plot_barriers(ax: Axes, barriers: BarrierSet) -> None:
    """Valid barriers (solid) of eq. (60); discarded ones are listed in the legend only."""
    for b in barriers.barriers:
        c = BARRIER_COLOURS[(b.index - 1) % 4]
        if b.valid:
            ax.plot(b.x[:, 0], b.x[:, 1], color=c, lw=1.5, label=f"barrier $P_{b.index}$ "
                    f"({b.status})")
        else:
            ax.plot([], [], color=c, ls=":", label=f"$P_{b.index}$ discarded")


def plot_fan(ax: Axes, fan: CharacteristicFan, *, every: int = 8) -> None:
    """Dashed magenta optimal trajectories from the usable part (Figs. 16(a), 18(a))."""
    for i in range(0, fan.s.size, every):
        x = np.where(fan.valid[i][:, None], fan.x[i], np.nan)
        ax.plot(x[:, 0], x[:, 1], "m--", lw=0.5)


def plot_zones(ax: Axes, zones: CaptureZones) -> None:
    """Shade the capture zone (Fig. 17(a), 20(a))."""
    ax.contourf(zones.x, zones.y, zones.capture.astype(float), levels=[0.5, 1.5],
                colors=["0.8"])
    ax.set_title(f"capture {zones.capture_area:.4f} m$^2$, "
                 f"escape {zones.escape_area:.4f} m$^2$ ({zones.method})", fontsize=8)


def plot_relative_frame(problem: LinearGameProblem, usable: UsablePart,
                        barriers: BarrierSet, zones: CaptureZones | None = None,
                        fan: CharacteristicFan | None = None) -> Figure:
    """Panel (a) of Figs. 16-20: barriers in the reduced frame M."""
    fig = Figure(figsize=(5, 5))
    ax = fig.add_subplot()
    if zones is not None:
        plot_zones(ax, zones)
        ax.set_xlim(zones.x[0], zones.x[-1])
        ax.set_ylim(zones.y[0], zones.y[-1])
    if fan is not None:
        plot_fan(ax, fan)
    plot_barriers(ax, barriers)
    plot_terminal_circle(ax, problem, usable)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=6, loc="upper right")
    return fig


def plot_inertial_play(problem: LinearGameProblem, game: GameTrajectory, *,
                       n_arrows: int = 15) -> Figure:
    """Panel (b) of Figs. 16-20: evader (green), pursuer (dashed magenta), flow arrows, and
    the capture circle around the pursuer's final position."""
    fig = Figure(figsize=(5, 5))
    ax = fig.add_subplot()
    pts = np.vstack([game.x_P, game.x_E])
    lo, hi = pts.min(0) - 0.2, pts.max(0) + 0.2
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n_arrows), np.linspace(lo[1], hi[1], n_arrows))
    w = problem.flow(np.stack([gx, gy], -1))
    ax.quiver(gx, gy, w[..., 0], w[..., 1], color="k", alpha=0.5)
    ax.plot(game.x_E[:, 0], game.x_E[:, 1], "g", label="evader")
    ax.plot(game.x_P[:, 0], game.x_P[:, 1], "m--", label="pursuer")
    s = np.linspace(0, 2 * np.pi, 100)
    ax.plot(game.x_P[-1, 0] + problem.l * np.cos(s), game.x_P[-1, 1] + problem.l * np.sin(s),
            "r")
    ax.set_aspect("equal")
    ax.set_title(game.message + (f" at {game.capture_time:.3f} s" if game.captured else ""),
                 fontsize=8)
    ax.legend(fontsize=7)
    return fig


def plot_rpe_velocity(problem: LinearGameProblem, paths: RetrogressivePaths) -> Figure:
    """Fig. 19: right-hand sides of eqs. (72)-(73) along paths, against retrograde time."""
    fig = Figure(figsize=(6, 3))
    ax = fig.add_subplot()
    for i, style in zip(range(paths.s.size), ("b-", "r--", "g-.", "k:"), strict=False):
        v = problem.k * paths.nu[i] - paths.x[i] @ problem.A.T
        ax.plot(paths.tau, v[:, 0], style, lw=1)
        ax.plot(paths.tau, v[:, 1], style, lw=0.6)
    ax.set_xlabel(r"$\tau$ [s]")
    ax.set_ylabel("velocity [m/s]")
    return fig
