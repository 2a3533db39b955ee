"""The 3D team game at capture (Figs. 34-35): fronts, paths, wind arrows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..core.capture_game.team_game import TeamGameProblem, TeamGameResult
from ..core.level_set.grid import Grid

COLORS = ("tab:red", "gold", "tab:purple", "tab:green", "tab:orange", "tab:brown",
          "tab:pink", "tab:olive")
EVADER_COLORS = ("tab:blue", "magenta", "tab:cyan", "navy")

#: Kuhn's six tetrahedra of a cube along its diagonal 0-6 (corner k = (x, y, z) bits
#: 0:(000) 1:(100) 2:(110) 3:(010) 4:(001) 5:(101) 6:(111) 7:(011))
_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1],
                     [1, 1, 1], [0, 1, 1]])
_TETS = np.array([[0, 1, 2, 6], [0, 2, 3, 6], [0, 3, 7, 6], [0, 7, 4, 6], [0, 4, 5, 6],
                  [0, 5, 1, 6]])


def zero_surface(grid: Grid, phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Triangles ``(k, 3, 3)`` [m] of the zero level of ``phi`` on a 3D grid, by marching
    tetrahedra (linear interpolation on the edges; a drawing, not a measurement)."""
    n = np.array(phi.shape)
    idx = np.stack(np.meshgrid(*[np.arange(k - 1) for k in n], indexing="ij"), -1)
    idx = idx.reshape(-1, 3)
    corner_idx = idx[:, None, :] + _CORNERS[None]                        # (c, 8, 3)
    vals = phi[corner_idx[..., 0], corner_idx[..., 1], corner_idx[..., 2]]
    keep = (vals.min(axis=1) < 0) & (vals.max(axis=1) >= 0)
    corner_idx, vals = corner_idx[keep], vals[keep]
    lower, spacing = np.array(grid.lower), grid.spacing
    P = (lower + corner_idx * spacing)[:, _TETS].reshape(-1, 4, 3)        # (t, 4, 3)
    V = vals[:, _TETS].reshape(-1, 4)
    neg = V < 0
    count = neg.sum(axis=1)
    order = np.argsort(~neg, axis=1, kind="stable")                      # negatives first
    P = np.take_along_axis(P, order[..., None], axis=1)
    V = np.take_along_axis(V, order, axis=1)

    def edge(a: int, b: int, rows: NDArray[np.bool_]) -> NDArray[np.float64]:
        va, vb = V[rows, a], V[rows, b]
        f = (va / (va - vb))[:, None]
        return P[rows, a] + f * (P[rows, b] - P[rows, a])

    tris = []
    one, three, two = count == 1, count == 3, count == 2
    if one.any():       # the lone negative vertex 0 against 1, 2, 3
        tris.append(np.stack([edge(0, 1, one), edge(0, 2, one), edge(0, 3, one)], 1))
    if three.any():     # the lone positive vertex 3 against 0, 1, 2
        tris.append(np.stack([edge(3, 0, three), edge(3, 1, three), edge(3, 2, three)], 1))
    if two.any():       # a quad between negatives 0, 1 and positives 2, 3
        q = [edge(0, 2, two), edge(0, 3, two), edge(1, 3, two), edge(1, 2, two)]
        tris.append(np.stack([q[0], q[1], q[2]], 1))
        tris.append(np.stack([q[0], q[2], q[3]], 1))
    return np.concatenate(tris) if tris else np.zeros((0, 3, 3))


def plot_team_game(problem: TeamGameProblem, result: TeamGameResult, path: Path | str, *,
                   arrows: int = 5) -> Path:
    """Every team's fronts at its capture time (pursuers in their colours, the evader's
    front blue/magenta), the backtracked paths (pursuers dashed red, evaders blue), the
    capture points and the wind (black arrows), in one 3D view (Fig. 35)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(9, 8))
    ax = fig.add_subplot(projection="3d")
    lo, hi = np.array(problem.domain.lower), np.array(problem.domain.upper)
    q = np.stack(np.meshgrid(*[np.linspace(lo[i], hi[i], arrows) for i in range(3)],
                             indexing="ij"), -1).reshape(-1, 3)
    w = problem.flow.velocity(q, problem.t0)
    scale = 0.5 * float(np.min(hi - lo)) / arrows / max(float(np.max(np.linalg.norm(
        w, axis=1))), 1e-12)
    ax.quiver(q[:, 0], q[:, 1], q[:, 2], w[:, 0] * scale, w[:, 1] * scale, w[:, 2] * scale,
              color="k", alpha=0.35, linewidth=0.6)
    colour = {p.id: COLORS[k % len(COLORS)] for k, p in enumerate(problem.pursuers)}
    for j, ev in enumerate(problem.evaders):
        game = result.games.get(ev.id)
        if game is None or game.grid is None or not game.fields:
            continue
        for pid, phi in game.fields.items():
            tri = zero_surface(game.grid, phi)
            if len(tri) == 0:
                continue
            c = EVADER_COLORS[j % len(EVADER_COLORS)] if pid == ev.id else colour[pid]
            ax.add_collection3d(Poly3DCollection(tri, facecolor=c, alpha=0.25,
                                                 edgecolor="none"))
        for pid, p in game.paths.items():
            style = dict(color="tab:blue", lw=1.8) if pid == ev.id else dict(
                color="tab:red", lw=1.4, ls="--")
            ax.plot(p.positions[:, 0], p.positions[:, 1], p.positions[:, 2], **style)
        if game.capture_point is not None:
            x = game.capture_point
            ax.scatter([x[0]], [x[1]], [x[2]], color="k", marker="x", s=40)
            ax.text(x[0], x[1], x[2], f"  X_f {ev.id}, T={game.capture_time:.2f} s",
                    fontsize=8)
    for p in problem.pursuers:
        ax.scatter(*p.position, color=colour[p.id], s=25)
        ax.text(*p.position, f" {p.id}", fontsize=8)
    for e in problem.evaders:
        ax.scatter(*e.position, color="tab:blue", marker="^", s=30)
        ax.text(*e.position, f" {e.id}", fontsize=8)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    T_o = result.overall_capture_time
    ax.set_title(f"{result.assignment.rule}: " + "; ".join(
        f"{e} <- {', '.join(t) or '-'}" for e, t in result.teams.items())
        + ("" if T_o is None else f"; T_o = {T_o:.3f} s"), fontsize=9)
    out = Path(path)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
