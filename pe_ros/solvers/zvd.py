"""Zermelo-Voronoi pursuit of chapter 2 (Methods I/II), offline: pe-ros solve zvd <scenario>.

Runs the same closed loop as the live planner in ``zvd`` mode and prints, per target, the
capture time and the capturing pursuer, and the list of (time, target, active pursuer)
switches. ``--compare-methods N`` also runs Method I and Method II on N random scenarios
(the scenario's flow, 12 pursuers, 3 targets) and reports the distribution of
T_I - T_II; ``--plot DIR`` draws one figure per phase in the style of Figs. 3-14.
``--predictive`` runs Methods I/II in planner mode ``predictive`` (issue 18): the cells taken
at the predicted intercept times of targets moving at their estimated velocities
(:mod:`pe_ros.core.relay.predictive_planner`), with the eq. (7) result beside it.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace

from ..core.relay.method_comparison import compare_methods
from ..core.relay.multi_target_assignment import run_sequential_pursuit
from ..scenario_file import load
from .reach import refuse_diffusion


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of ``pe-ros solve zvd``: the scenario, method (I | II), pursuit law, and
    ``--compare-methods N`` with its seed."""
    p.add_argument("scenario", help="bundled scenario name or YAML file")
    p.add_argument("--method", choices=["I", "II"], default=None,
                   help="section 2.6 method (default: the scenario's)")
    p.add_argument("--law", choices=["zermelo", "rols"], default=None,
                   help="pursuit law of the active pursuers (default: the scenario's)")
    p.add_argument("--compare-methods", type=int, default=0, metavar="N",
                   help="also compare Methods I and II over N random scenarios")
    p.add_argument("--seed", type=int, default=0, help="seed of the random scenarios")
    p.add_argument("--predictive", action="store_true",
                   help="Methods I/II on predicted intercepts (mode predictive, issue 18)")


def _t(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _run(sc, method: str, law: str, predictive: bool):  # type: ignore[no-untyped-def]
    if predictive:
        from ..core.relay.predictive_planner import run_predictive_pursuit

        return run_predictive_pursuit(sc, method=method)
    return run_sequential_pursuit(sc, method=method, law=law)


def run(args: argparse.Namespace) -> int:
    """Run sequential pursuit by the chosen method and the other one; print captures per target and
    switches (JSON with ``--json``), plot phases with ``--plot DIR``; returns 0 if every target was
    captured, else 1."""
    sc = load(args.scenario)
    refuse_diffusion(sc, "zvd", "chapter 2's Zermelo-Voronoi pursuit would plan on the drift F "
                            "alone")
    flow = sc.flow
    method = args.method or sc.planner.method
    law = args.law or sc.planner.law
    if args.predictive and law != "zermelo":
        raise ValueError(f"--predictive steers with the Zermelo law towards the predicted "
                         f"intercept; --law {law} (or the scenario's planner.law) is not "
                         "supported with it")
    report = _run(sc, method, law, args.predictive)
    out = {
        "scenario": sc.name, "method": method, "law": law, "success": report.success,
        "capture_time": _t(report.capture_time),
        "targets": [{"target": o.target_id, "captured": o.captured,
                     "capture_time": _t(o.capture_time), "pursuer": o.pursuer_id}
                    for o in report.targets],
        "switches": [{"time": t, "target": tgt, "pursuer": p} for t, tgt, p in report.switches],
        "dt": sc.simulation.dt,
    }
    other = {"I": "II", "II": "I"}[method]
    alt = _run(sc, other, law, args.predictive)
    out[f"capture_time_method_{other}"] = _t(alt.capture_time)
    if args.predictive:         # only then: the eq. (7) output stays as pinned
        out["mode"] = "predictive"
        out["capture_time_eq7"] = _t(run_sequential_pursuit(sc, method=method,
                                                            law=law).capture_time)
    if args.compare_methods:
        cmp = compare_methods(replace(sc, vehicles=sc.vehicles), args.compare_methods,
                              seed=args.seed, law=law)
        d = cmp.difference
        out["comparison"] = {"scenarios": args.compare_methods, "summary": cmp.summary(),
                             "T_I_minus_T_II": [_t(x) for x in d]}
    if args.plot is not None:
        from ..plotting.zvd_plot import plot_phases

        out["plots"] = [str(p) for p in plot_phases(sc, flow, report, args.plot)]
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{sc.name}: Method {method}{' predictive' if args.predictive else ''}, "
              f"{law} law: " + (
            f"all targets captured by {report.capture_time:.3f} s" if report.success
            else "not every target was captured"))
        for o in out["targets"]:
            print(f"  {o['target']}: " + (f"captured by {o['pursuer']} at "
                                         f"{o['capture_time']:.3f} s" if o["captured"]
                                         else "free"))
        for s_ in out["switches"]:
            print(f"  t = {s_['time']:7.3f} s  {s_['target']} <- {s_['pursuer']}")
        print(f"  Method {other}: last capture at {out[f'capture_time_method_{other}']}")
        if args.predictive:
            print(f"  Method {method} on eq. (7) (mode zvd): last capture at "
                  f"{out['capture_time_eq7']}")
        if args.compare_methods:
            print("  " + out["comparison"]["summary"])
    return 0 if report.success else 1
