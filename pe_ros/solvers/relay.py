"""Relay pursuit of chapter 2, offline: pe-ros solve relay <scenario> [--predictive].

``--predictive`` runs planner mode ``predictive`` (issue 18) instead: the relay rule on
predicted intercepts of targets moving at their estimated velocities, eq. (7) as fallback
(:mod:`pe_ros.core.relay.predictive_planner`)."""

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
    p.add_argument("--predictive", action="store_true",
                   help="assign and steer on predicted intercepts (mode predictive, issue 18)")


def _planner(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """A fresh planner of the run's mode: the relay (section 2.3) or, with
    ``--predictive``, the predictive relay (Method I's rule, which is the relay's)."""
    if args.predictive:
        from ..core.relay.predictive_planner import PredictivePlanner, PredictiveSettings

        return PredictivePlanner(PredictiveSettings(method="I"))
    from ..core.relay.relay_pursuit import RelayPlanner

    return RelayPlanner()


class _DecisionLog:
    """Passes decisions through and keeps, per assignment change, the predicted intercept
    (time and point) and how many decisions fell back to eq. (7)."""

    def __init__(self, planner) -> None:  # type: ignore[no-untyped-def]
        self.planner = planner
        self.active: dict[str, str] = {}
        self.intercepts: list[dict[str, object]] = []
        self.decisions = self.fallbacks = 0

    def plan(self, snapshot, flow, *, upstream=None):  # type: ignore[no-untyped-def]
        decision = self.planner.plan(snapshot, flow, upstream=upstream)
        self.decisions += 1
        self.fallbacks += any("fallback" in note for note in decision.notes)
        for a in decision.assignments:
            if a.target_id and self.active.get(a.target_id) != a.pursuer_id:
                self.active[a.target_id] = a.pursuer_id
                self.intercepts.append({
                    "time": decision.time, "target": a.target_id, "pursuer": a.pursuer_id,
                    "predicted_capture_time": decision.time + a.time_to_intercept,
                    "predicted_capture_point": list(a.intercept_point),
                    "notes": list(decision.notes)})
        return decision

    def summary(self) -> dict[str, object]:
        return {"intercepts": self.intercepts, "decisions": self.decisions,
                "eq7_fallback_decisions": self.fallbacks}


def run(args: argparse.Namespace) -> int:
    """Simulate the scenario's closed loop; print captures and assignment changes (JSON with
    ``--json``), plot with ``--plot``; returns 0 if every evader was captured, else 1."""
    sc = load(args.scenario)
    refuse_diffusion(sc, "relay", "chapter 2's relay pursuit would plan on the drift F alone")
    recorder = _DecisionLog(_planner(args))
    res = simulate(sc, planner=recorder)
    out = {
        "scenario": sc.name, "status": res.status, "message": res.message,
        "capture_time": res.capture_time if res.success else None,
        "captures": [{"time": c.time, "pursuer": c.pursuer_id, "evader": c.evader_id,
                      "position": list(c.position)} for c in res.captures],
        "assignment_changes": [{"time": t, "target": tgt, "pursuer": p}
                               for t, tgt, p in res.assignment_changes],
        "steps": res.steps, "dt": sc.simulation.dt, "wall_time_s": res.wall_time,
    }
    if args.predictive:         # only then: the relay's output stays as pinned
        out["mode"] = "predictive"
        out.update(recorder.summary())
        relay = simulate(sc)
        out["capture_time_relay"] = relay.capture_time if relay.success else None
    if args.alone:
        alone = {}
        for tgt in sorted({tgt for _, tgt, _ in res.assignment_changes}):
            first = next(p for _, t2, p in res.assignment_changes if t2 == tgt)
            r1 = simulate(sc.with_pursuers([first]), planner=_planner(args))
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
        if args.predictive:
            for i in out["intercepts"]:
                print(f"  t = {i['time']:7.3f} s  {i['pursuer']} predicts {i['target']} at "
                      f"t = {i['predicted_capture_time']:.3f} s, "
                      f"({', '.join(f'{x:.2f}' for x in i['predicted_capture_point'])})"
                      + (" [eq. 7 fallback]" if i["notes"] else ""))
            print(f"  eq. (7) fallback in {out['eq7_fallback_decisions']} of "
                  f"{out['decisions']} decisions; the relay alone: capture at "
                  f"{out['capture_time_relay']}")
        for tgt, a in out.get("initially_active_alone", {}).items():
            print(f"  {a['pursuer']} alone against {tgt}: capture at {a['capture_time']}")
    return 0 if res.success else 1
