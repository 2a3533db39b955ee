"""Relay pursuit of chapter 2, offline: pe-ros solve relay <scenario>."""

from __future__ import annotations

import argparse
import json

from ..core.sim.closed_loop import simulate
from ..scenario_file import load
from .reach import refuse_diffusion


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``pe-ros solve relay``: the scenario and ``--alone`` (each initially active
    pursuer also alone)."""
    p.add_argument("scenario", help="bundled scenario name or YAML file")
    p.add_argument("--alone", action="store_true",
                   help="also run the initially active pursuer alone, for comparison")


def run(args: argparse.Namespace) -> int:
    """Simulate the scenario's closed loop; print captures and assignment changes (JSON with
    ``--json``), plot with ``--plot``; returns 0 if every evader was captured, else 1."""
    sc = load(args.scenario)
    refuse_diffusion(sc, "relay", "chapter 2's relay pursuit would plan on the drift F alone")
    res = simulate(sc)
    out = {
        "scenario": sc.name, "status": res.status, "message": res.message,
        "capture_time": res.capture_time if res.success else None,
        "captures": [{"time": c.time, "pursuer": c.pursuer_id, "evader": c.evader_id,
                      "position": list(c.position)} for c in res.captures],
        "assignment_changes": [{"time": t, "target": tgt, "pursuer": p}
                               for t, tgt, p in res.assignment_changes],
        "steps": res.steps, "dt": sc.simulation.dt, "wall_time_s": res.wall_time,
    }
    if args.alone:
        alone = {}
        for tgt in sorted({tgt for _, tgt, _ in res.assignment_changes}):
            first = next(p for _, t2, p in res.assignment_changes if t2 == tgt)
            r1 = simulate(sc.with_pursuers([first]))
            cap = next((c.time for c in r1.captures if c.evader_id == tgt), None)
            alone[tgt] = {"pursuer": first, "capture_time": cap}
        out["initially_active_alone"] = alone
    if args.plot is not None:
        from ..plotting.pursuit_plot import plot_pursuit

        plot_pursuit(sc, res, args.plot)
        out["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(res.message)
        for c in out["captures"]:
            print(f"  t = {c['time']:7.3f} s  {c['pursuer']} captured {c['evader']}")
        for ch in out["assignment_changes"]:
            print(f"  t = {ch['time']:7.3f} s  {ch['target']} <- {ch['pursuer']}")
        for tgt, a in out.get("initially_active_alone", {}).items():
            print(f"  {a['pursuer']} alone against {tgt}: capture at {a['capture_time']}")
    return 0 if res.success else 1
