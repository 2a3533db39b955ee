"""Matplotlib figures for GT-DDP / SGT-DDP results (Figs. 41-45, 47-50 of the dissertation).

Sinks only: every function takes result objects from :mod:`pe_ros.core.gtddp.gtddp` or
:mod:`pe_ros.core.gtddp.monte_carlo` and returns the figure; nothing is computed here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from pe_ros.core.gtddp.gtddp import GTDDPResult
from pe_ros.core.gtddp.monte_carlo import MonteCarloResult


def plot_cost_history(result: GTDDPResult, *, title: str = "Cost per iteration") -> Figure:
    """Fig. 41 / 44(d) / 45(d) / 47(b): cost of the nominal after each update."""
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(np.arange(result.cost_history.size), result.cost_history, "o-")
    ax.set_xlabel("iteration")
    ax.set_ylabel("cost")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def plot_states_and_controls(
    result: GTDDPResult, *, state_names: Sequence[str] = (), target: Sequence[float] = ()
) -> Figure:
    """Fig. 42: states (top row) and controls u, v (bottom row) against time."""
    n = result.x.shape[1]
    fig, axes = plt.subplots(2, max(n, 2), figsize=(4 * max(n, 2), 6), squeeze=False)
    for i in range(n):
        ax = axes[0, i]
        ax.plot(result.t, result.x[:, i], "b")
        if i < len(target):
            ax.axhline(target[i], color="r")
        ax.set_title(state_names[i] if i < len(state_names) else f"x[{i}]")
    axes[1, 0].plot(result.t, result.u, "k")
    axes[1, 0].set_title("u (minimiser)")
    axes[1, 1].plot(result.t, result.v, "k")
    axes[1, 1].set_title("v (maximiser)")
    for ax in axes.ravel():
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def plot_pursuit_evasion(result: GTDDPResult) -> Figure:
    """Figs. 44-45: trajectories of pursuer (dashed red) and evader (blue), headings, cost."""
    fig, axes = plt.subplots(2, 2, figsize=(9, 7))
    ax = axes[0, 0]
    ax.plot(result.x[:, 0], result.x[:, 1], "r--", label="pursuer")
    ax.plot(result.x[:, 2], result.x[:, 3], "b", label="evader")
    ax.set_aspect("equal")
    ax.legend()
    axes[0, 1].plot(result.t, result.u, "k")
    axes[0, 1].set_title("u (pursuer heading) [rad]")
    axes[1, 0].plot(result.t, result.v, "k")
    axes[1, 0].set_title("v (evader heading) [rad]")
    axes[1, 1].plot(result.cost_history, "o-")
    axes[1, 1].set_title("cost per iteration")
    fig.tight_layout()
    return fig


def plot_monte_carlo(
    runs: Mapping[str, MonteCarloResult],
    *,
    state_names: Sequence[str] = ("theta", "theta_dot"),
    target: Sequence[float] = (0.0, 0.0),
    every: int = 10,
) -> Figure:
    """Figs. 43, 47(c), 48-50: mean and +-1 std error bars of Monte Carlo runs per label."""
    first = next(iter(runs.values()))
    n = first.mean.shape[1]
    fig, axes = plt.subplots(1, n, figsize=(5 * n, 3.8), squeeze=False)
    for label, mc in runs.items():
        idx = np.arange(0, mc.t.size, every)
        for i in range(n):
            axes[0, i].errorbar(mc.t[idx], mc.mean[idx, i], yerr=mc.std[idx, i], label=label,
                                capsize=2, lw=1)  # fmt: skip
    for i in range(n):
        if i < len(target):
            axes[0, i].axhline(target[i], color="r", lw=0.8)
        axes[0, i].set_title(state_names[i] if i < len(state_names) else f"x[{i}]")
        axes[0, i].set_xlabel("t [s]")
        axes[0, i].legend()
    fig.tight_layout()
    return fig
