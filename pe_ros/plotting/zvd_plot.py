"""Zermelo-Voronoi cells and pursuit paths, in the style of Figs. 3-14 of chapter 2.

Sinks only: they take result objects (:class:`ZermeloVoronoiDiagram`,
:class:`SequentialPursuitReport`) and draw; nothing is computed here except the diagram
at the phase boundaries, which is rebuilt from the recorded positions.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.flow.flow_field import FlowField
from ..core.relay.multi_target_assignment import SequentialPursuitReport
from ..core.relay.zermelo_voronoi import ZermeloVoronoiDiagram
from ..core.sim.scenario import PURSUER, Scenario


def draw_zermelo_voronoi(ax, diagram: ZermeloVoronoiDiagram, *, color: str = "red",
                         labels: bool = True) -> None:  # type: ignore[no-untyped-def]
    """Cell boundaries (red curves, as in the figures) and the generators."""
    for cell in diagram.cells:
        if len(cell):
            closed = np.vstack([cell, cell[:1]])
            ax.plot(closed[:, 0], closed[:, 1], color=color, lw=0.9)
    G = diagram.generators
    ax.plot(G[:, 0], G[:, 1], "o", color="tab:blue", ms=4)
    if labels:
        for gid, g in zip(diagram.ids, G):
            ax.annotate(gid, g, fontsize=7, xytext=(3, 3), textcoords="offset points")


def plot_phases(scenario: Scenario, flow: FlowField, report: SequentialPursuitReport,
                out_dir: Path | str, *, view: tuple[float, float, float, float] | None = None,
                ) -> list[Path]:
    """One figure per phase [s_k, s_{k+1}] between switches/captures, ZVD at s_{k+1}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = report.result
    marks = sorted({0.0} | {t for t, _, _ in report.switches if t > 0}
                   | {o.capture_time for o in report.targets if o.captured})
    roles = {v.id: v.role for v in scenario.vehicles}
    p_cols = [k for k, vid in enumerate(res.ids) if roles[vid] == PURSUER]
    u_bar = max(v.max_speed for v in scenario.pursuers)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, t1 in enumerate(marks):
        t0 = marks[k - 1] if k else 0.0
        i0, i1 = (int(np.searchsorted(res.times, s - 1e-9)) for s in (t0, t1))
        fig, ax = plt.subplots(figsize=(6.5, 6.5))
        zvd = ZermeloVoronoiDiagram(res.positions[i1][p_cols], u_bar, flow, t1,
                                    domain=scenario.domain,
                                    ids=tuple(res.ids[c] for c in p_cols))
        draw_zermelo_voronoi(ax, zvd)
        for c, vid in enumerate(res.ids):
            xy = res.positions[i0:i1 + 1, c]
            color = "tab:blue" if roles[vid] == PURSUER else "tab:green"
            ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.4)
            if roles[vid] != PURSUER:
                ax.plot(*xy[-1], "s", color=color, ms=5)
                ax.annotate(vid, xy[-1], fontsize=8, xytext=(3, -10), textcoords="offset points")
        ax.set_title(f"Method {report.method}: t in [{t0:.2f}, {t1:.2f}] s, ZVD at {t1:.2f} s")
        if view is not None:
            ax.set_xlim(view[0], view[1])
            ax.set_ylim(view[2], view[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        p = out / f"method_{report.method}_phase_{k}.png"
        fig.savefig(p, dpi=110, bbox_inches="tight")
        plt.close(fig)
        paths.append(p)
    return paths
