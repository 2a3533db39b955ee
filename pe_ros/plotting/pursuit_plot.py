"""Paths of a pursuit run (offline result), in the style of Figs. 3-5 of chapter 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.sim.closed_loop import PursuitResult
from ..core.sim.scenario import PURSUER, Scenario


def plot_pursuit(scenario: Scenario, result: PursuitResult, path: Path | str) -> Path:
    """Draw the paths of ``result`` (pursuers blue, evaders red, captures as crosses with time and
    pursuer; axes [m]) into the image file ``path``; returns it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    roles = {v.id: v.role for v in scenario.vehicles}
    for k, vid in enumerate(result.ids):
        xy = result.positions[:, k, :2]
        color = "tab:blue" if roles[vid] == PURSUER else "tab:red"
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.2)
        ax.plot(*xy[0], "o", color=color, ms=5)
        ax.annotate(vid, xy[0], fontsize=8, xytext=(3, 3), textcoords="offset points")
    for c in result.captures:
        ax.plot(c.position[0], c.position[1], "kx", ms=10, mew=2)
        ax.annotate(f"{c.evader_id} by {c.pursuer_id}\nt={c.time:.2f}s", c.position[:2],
                    fontsize=8, xytext=(5, -15), textcoords="offset points")
    lo, hi = np.array(result.positions[..., :2].min((0, 1))), result.positions[..., :2].max((0, 1))
    pad = 0.1 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{scenario.name}: {result.message}")
    ax.grid(alpha=0.3)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return out
