"""The nodes and parameters of a pe_ros run, for the ROS 2 launch file (launch/pe_ros.launch.py).

Pure: imports neither rclpy nor the ROS ``launch`` package (which has no wheel), so pip mode
tests it. The per-node parameters come from :func:`pe_ros.launch.node_parameters` and the node
list from :func:`pe_ros.launch.launched_nodes`, the functions ``pe-ros launch`` runs, so the two
launchers cannot drift. The one difference: ``pe-ros launch`` hosts ``run_monitor`` in its own
process, a launch file starts it as a node (:func:`monitor_parameters` gives its parameters).

Start order does not decide who sees step 0: ``fleet_sim`` waits until every listener the plan
starts has subscribed, by node name (its ``wait_for_nodes`` parameters).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .core.sim.scenario import Scenario
from .launch import LaunchOptions, launched_nodes, node_parameters
from .scenario_file import load, resolve
from .topics import CLOCK


@dataclass(frozen=True)
class LaunchArgument:
    """A launch argument: ``name:=value`` on ``ros2 launch``; ``default`` and ``description``
    as ``DeclareLaunchArgument`` takes them (strings)."""

    name: str
    default: str
    description: str


#: the arguments of launch/pe_ros.launch.py
LAUNCH_ARGUMENTS: tuple[LaunchArgument, ...] = (
    LaunchArgument("scenario", "demo", "bundled scenario name or scenario YAML file"),
    LaunchArgument("use_sim_time", "false",
                   "true: every node takes its time from /clock (fleet_sim publishes it)"),
    LaunchArgument("rerun", "true", "start rerun_bridge (it writes <output_dir>/<name>.rrd)"),
    LaunchArgument("markers", "true", "start rviz_markers (/pe/markers for RViz / Foxglove)"),
    LaunchArgument("record", "",
                   "record every topic: a bag folder, or true for <output_dir>/bag; "
                   "empty or false: no recording"),
    LaunchArgument("namespace", "",
                   "run every node under /<namespace> (/clock remapped into it): two runs in "
                   "one ROS domain stay apart; empty: the default namespace"),
    LaunchArgument("params_file", "",
                   "ROS parameter file for every node (e.g. a copy of config/params/"
                   "pe_ros.yaml); the run's own parameters still win"),
    LaunchArgument("output_dir", "",
                   "folder of summary.json and the .rrd (empty: runs/<scenario>-<time>, "
                   "as pe-ros launch)"),
)

_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off", "")


@dataclass(frozen=True)
class NodeLaunch:
    """One node to start: ``name`` is its node name and console script (``ros2 run pe_ros
    <name>``); ``parameters`` maps parameter names to values."""

    name: str
    parameters: dict[str, Any]
    namespace: str = ""                # "" = the default namespace; else without slashes
    remappings: tuple[tuple[str, str], ...] = ()
    parameter_files: tuple[str, ...] = ()     # before ``parameters`` (which win)


def monitor_parameters(scenario: Scenario, opts: LaunchOptions) -> dict[str, Any]:
    """Parameters of ``run_monitor`` for a run of ``scenario`` (``pe-ros launch`` sets the same
    on the monitor it hosts)."""
    return {"output_dir": str(opts.output_dir), "scenario": scenario.name,
            "use_sim_time": opts.use_sim_time}


def parse_bool(text: str, name: str) -> bool:
    """A launch argument's text as a bool (true/false, 1/0, yes/no, on/off; empty is false);
    ValueError naming the argument otherwise."""
    value = text.strip().lower()
    if value in _TRUE:
        return True
    if value in _FALSE:
        return False
    raise ValueError(f"launch argument {name}: expected true or false, got {text!r}")


def launch_plan(scenario_name: str, *, output_dir: str | Path | None = None, rerun: bool = True,
                record: str | Path | bool | None = None, use_sim_time: bool = False,
                markers: bool = True, namespace: str = "",
                params_file: str | Path | None = None) -> list[NodeLaunch]:
    """The nodes to start for ``scenario_name`` (bundled name or YAML path): ``run_monitor``
    (``pe-ros launch`` hosts it first), then ``pe-ros launch``'s start order, each with its
    parameters, ``use_sim_time`` (fleet_sim: never, it is the clock) and ``namespace``
    (with ``/clock`` remapped into it). ``output_dir`` None is ``runs/<scenario name>-<time>``
    and ``record`` True is ``<output_dir>/bag``, as in ``pe-ros launch``; None or False
    records nothing. Both are made absolute, so nodes started from another folder agree on
    them. Raises ScenarioError for a bad scenario."""
    scenario_file = resolve(scenario_name).resolve()
    scenario = load(str(scenario_file))
    if output_dir is None:
        from .cli.skeleton import timestamped

        output_dir = timestamped(scenario.name)
    out = Path(output_dir).absolute()
    bag = None if record is None or record is False else \
        out / "bag" if record is True else Path(record).absolute()
    opts = LaunchOptions(output_dir=out, rerun=rerun, markers=markers, record=bag,
                         progress=False, namespace=namespace, use_sim_time=use_sim_time)
    params = node_parameters(scenario_file, scenario, opts)
    ns = opts.namespace.strip("/")
    remap = ((CLOCK, f"/{ns}{CLOCK}"),) if ns else ()
    files = (str(Path(params_file).absolute()),) if params_file else ()
    plan = [NodeLaunch("run_monitor", monitor_parameters(scenario, opts), ns, remap, files)]
    plan += [NodeLaunch(n, dict(params.get(n, {})), ns, remap, files)
             for n in launched_nodes(scenario, opts)]
    return plan


def plan_from_arguments(arguments: Mapping[str, str]) -> list[NodeLaunch]:
    """:func:`launch_plan` from the launch arguments' texts (:data:`LAUNCH_ARGUMENTS`; a missing
    one takes its default): what launch/pe_ros.launch.py starts."""
    args = {a.name: arguments.get(a.name, a.default).strip() for a in LAUNCH_ARGUMENTS}
    record: str | bool | None
    if args["record"].lower() in _FALSE:
        record = None
    elif args["record"].lower() in _TRUE:
        record = True
    else:
        record = args["record"]
    return launch_plan(args["scenario"], output_dir=args["output_dir"] or None,
                       rerun=parse_bool(args["rerun"], "rerun"), record=record,
                       markers=parse_bool(args["markers"], "markers"),
                       use_sim_time=parse_bool(args["use_sim_time"], "use_sim_time"),
                       namespace=args["namespace"], params_file=args["params_file"] or None)
