"""launch/*.launch.py: what can be checked without the ROS ``launch`` package (no wheel).

The launch file is parsed, not run: it must take its arguments and nodes from
pe_ros.launch_description, whose plan is checked here against ``pe-ros launch``
(pe_ros.launch) and against the nodes themselves. Running it needs a ROS 2 distribution
(docs/ros_distribution.md).
"""

from __future__ import annotations

import ast
import runpy
from importlib.metadata import distribution
from pathlib import Path

import pytest

from pe_ros import launch as pe_launch
from pe_ros.launch_description import (
    LAUNCH_ARGUMENTS,
    launch_plan,
    monitor_parameters,
    plan_from_arguments,
)
from pe_ros.scenario_file import load, resolve

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_FILES = sorted((ROOT / "launch").glob("*.launch.py"))


def _console_scripts() -> set[str]:
    """The console scripts of the installed pe_ros (its metadata, written from setup.py)."""
    return {ep.name for ep in distribution("pe_ros").entry_points
            if ep.group == "console_scripts"}


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and ((isinstance(n.func, ast.Name) and n.func.id == name)
                 or (isinstance(n.func, ast.Attribute) and n.func.attr == name))]


def test_there_is_a_launch_file() -> None:
    assert [p.name for p in LAUNCH_FILES] == ["pe_ros.launch.py"]


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_file_takes_nodes_and_arguments_from_the_shared_plan(path: Path) -> None:
    """The launch file parses; ``generate_launch_description`` exists; it declares the
    arguments of LAUNCH_ARGUMENTS and starts only the nodes of plan_from_arguments, as
    ``Node(package="pe_ros", executable=<planned>.name, namespace=<planned>.namespace,
    remappings=..., parameters=[*<planned>.parameter_files, <planned>.parameters])``.
    Catches a launch file that hard-codes node names or parameters (and so drifts from
    ``pe-ros launch``), names another package, or forgets the parameters."""
    tree = ast.parse(path.read_text(), str(path))
    functions = {f.name for f in tree.body if isinstance(f, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    imported = {(n.module, a.name) for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)
                for a in n.names}
    assert {("pe_ros.launch_description", "LAUNCH_ARGUMENTS"),
            ("pe_ros.launch_description", "plan_from_arguments")} <= imported
    (declare,) = _calls(tree, "DeclareLaunchArgument")
    comps = [n for n in ast.walk(tree) if isinstance(n, ast.ListComp)
             and n.elt is declare]
    assert comps and ast.unparse(comps[0].generators[0].iter) == "LAUNCH_ARGUMENTS"
    (plan_call,) = _calls(tree, "plan_from_arguments")
    loops = [n for n in ast.walk(tree) if isinstance(n, ast.For) and n.iter is plan_call]
    assert len(loops) == 1
    planned = ast.unparse(loops[0].target)
    nodes = _calls(tree, "Node")
    assert len(nodes) == 1 and nodes[0] in list(ast.walk(loops[0]))
    kw = {k.arg: ast.unparse(k.value) for k in nodes[0].keywords}
    assert kw["package"] == "'pe_ros'"
    assert kw["executable"] == f"{planned}.name" and kw["name"] == f"{planned}.name"
    # the parameter files first: the run's own parameters must win
    assert kw["parameters"] == f"[*{planned}.parameter_files, {planned}.parameters]"
    assert kw["namespace"] == f"{planned}.namespace"
    assert kw["remappings"] == f"list({planned}.remappings)"


def test_launch_arguments_are_the_issues_four_and_parse() -> None:
    """``scenario``, ``use_sim_time``, ``rerun`` and ``record`` (issue 16) are declared, and
    the defaults alone give a plan (a default that is not a bundled scenario would fail)."""
    names = [a.name for a in LAUNCH_ARGUMENTS]
    assert len(names) == len(set(names))
    assert {"scenario", "use_sim_time", "rerun", "record"} <= set(names)
    plan = plan_from_arguments({"output_dir": "/tmp/pe_ros-plan"})
    assert [n.name for n in plan][0] == "run_monitor"


def _cases() -> list[tuple[str, bool, bool]]:
    """The node set depends on the controller (gtddp adds gtddp_controller) and the options:
    both option sets (bridge without bag, bag without bridge) for a scenario of each kind, and
    one 3D scenario (loading a scenario takes up to a few seconds, so not all of them)."""
    cases = [(name, rerun, not rerun) for name in ("demo", "gtddp_pursuit")
             for rerun in (True, False)]
    return [*cases, ("chapter5_hurricane_live", True, True)]


@pytest.mark.parametrize("scenario,rerun,record", _cases())
def test_plan_is_what_pe_ros_launch_starts(scenario: str, rerun: bool, record: bool,
                                          tmp_path: Path) -> None:
    """For each case: the plan starts run_monitor and then exactly the nodes of
    ``pe-ros launch`` (pe_ros.launch.launched_nodes) in its order, each with ``pe-ros
    launch``'s parameters plus ``use_sim_time``; every node is a console script of setup.py;
    fleet_sim waits for exactly the other nodes the plan starts (so none misses step 0 and
    fleet_sim does not wait for one that never comes); ``record`` true is ``<output>/bag`` as
    ``pe-ros launch --record``. Catches the launch file's options mapped wrongly (rerun or
    record ignored, relative paths), a node the launch file starts that fleet_sim does not wait
    for, or a node name that is no executable."""
    out = tmp_path / "out"
    plan = plan_from_arguments({"scenario": scenario, "output_dir": str(out),
                                "rerun": str(rerun).lower(), "record": str(record).lower(),
                                "markers": str(not record).lower(),
                                "use_sim_time": "true"})
    file = resolve(scenario).resolve()
    sc = load(str(file))
    opts = pe_launch.LaunchOptions(output_dir=out, rerun=rerun, markers=not record,
                                   record=out / "bag" if record else None, use_sim_time=True)
    expected_nodes = pe_launch.launched_nodes(sc, opts)
    expected = pe_launch.node_parameters(file, sc, opts)
    names = [n.name for n in plan]
    assert names == ["run_monitor", *expected_nodes]
    assert set(names) <= _console_scripts()
    assert ("rerun_bridge" in names) == rerun and ("recorder" in names) == record
    assert ("rviz_markers" in names) == (not record)
    assert ("gtddp_controller" in names) == (scenario == "gtddp_pursuit")
    for node in plan[1:]:     # fleet_sim makes /clock: it keeps the wall clock
        assert node.parameters == expected[node.name]
        assert node.parameters["use_sim_time"] == (node.name != "fleet_sim")
        assert node.namespace == "" and node.remappings == ()
    assert plan[0].parameters == {**monitor_parameters(sc, opts), "use_sim_time": True}
    fleet = next(n for n in plan if n.name == "fleet_sim").parameters
    listeners = set(names) - {"fleet_sim"}
    assert set(fleet["wait_for_nodes"]) == listeners
    assert fleet["wait_for_subscribers"] == len(listeners)
    assert set(fleet["wait_for_assignment_nodes"]) <= listeners
    if record:
        assert next(n for n in plan if n.name == "recorder").parameters["output"] == \
            str(out / "bag")


def test_relative_paths_become_absolute(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``ros2 launch`` may start nodes in another folder than the one the arguments were meant
    for: output_dir and record are made absolute against the launching folder."""
    monkeypatch.chdir(tmp_path)
    plan = {n.name: n.parameters
            for n in launch_plan("demo", output_dir="out", record="bags/run1")}
    assert plan["run_monitor"]["output_dir"] == str(tmp_path / "out")
    assert plan["recorder"]["output"] == str(tmp_path / "bags" / "run1")


@pytest.mark.parametrize("arg", ["rerun", "use_sim_time"])
def test_a_bad_boolean_names_the_argument(arg: str) -> None:
    with pytest.raises(ValueError, match=f"launch argument {arg}: expected true or false"):
        plan_from_arguments({"output_dir": "/tmp/x", arg: "maybe"})


def test_run_monitor_gets_what_pe_ros_launch_gives_it(tmp_path: Path) -> None:
    """``pe-ros launch`` hosts run_monitor itself (pe_ros.launch._make_monitor); the launch
    file starts it as a node with monitor_parameters. Read back from real nodes: the hosted
    monitor's parameters equal the plan's, and a RunMonitor built from the plan declares every
    planned parameter (an undeclared override would be dropped silently by rclpy). Catches the
    two launchers' monitor settings drifting apart."""
    import rclpy
    from rclpy.parameter import Parameter

    from pe_ros.nodes.run_monitor import RunMonitor

    sc = load(str(resolve("demo")))
    opts = pe_launch.LaunchOptions(output_dir=tmp_path, progress=False)
    planned = {n.name: n.parameters for n in launch_plan("demo", output_dir=tmp_path)}
    started = not rclpy.ok()
    if started:
        rclpy.init()
    try:
        hosted = pe_launch._make_monitor(sc, opts)
        got = {k: hosted.get_parameter(k).value for k in monitor_parameters(sc, opts)}
        hosted.destroy_node()
        assert got == monitor_parameters(sc, opts)
        params = planned["run_monitor"]
        node = RunMonitor(parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
        try:
            assert {k: node.get_parameter(k).value for k in params if node.has_parameter(k)} \
                == params
        finally:
            node.destroy_node()
    finally:
        if started:
            rclpy.try_shutdown()


def test_setup_installs_launch_files_and_config() -> None:
    """setup.py's data_files put every launch file under share/pe_ros/launch, every config file
    under share/pe_ros/config/..., package.xml and the ament index marker where colcon's
    ament_python and ``ros2 launch pe_ros ...`` look (the colcon build in
    tests/test_ros_package.py checks the installed result)."""
    setup = runpy.run_path(str(ROOT / "setup.py"), run_name="pe_ros_setup")
    installed = {(dest, src) for dest, files in setup["data_files"]() for src in files}
    assert ("share/ament_index/resource_index/packages", "resource/pe_ros") in installed
    assert ("share/pe_ros", "package.xml") in installed
    for f in LAUNCH_FILES:
        assert ("share/pe_ros/launch", f"launch/{f.name}") in installed
    for f in (ROOT / "config").rglob("*"):
        if f.is_file():
            rel = f.relative_to(ROOT)
            assert (f"share/pe_ros/{rel.parent}", str(rel)) in installed


def test_each_run_is_its_own_rerun_recording(tmp_path: Path) -> None:
    """Two runs of one scenario get different Rerun recording ids (issue 16: both were the
    scenario's name, so two .rrd files opened in one viewer merged into one recording)."""
    file = resolve("demo").resolve()
    sc = load(str(file))
    ids = {pe_launch.node_parameters(file, sc, pe_launch.LaunchOptions(output_dir=tmp_path / d)
                                     )["rerun_bridge"]["recording_id"] for d in ("a", "b")}
    assert len(ids) == 2


def test_namespace_moves_every_node_and_the_clock(tmp_path: Path) -> None:
    """Both launchers put a run under ``namespace``: the launch file's nodes get it and the
    /clock remap, ``pe-ros launch``'s processes the same ROS arguments, nodes in its process
    the same constructor arguments. Catches a launcher that namespaces the nodes but leaves
    /clock shared (two runs' sim clocks would mix) or forgets the hosted monitor."""
    params = tmp_path / "p.yaml"
    plan = plan_from_arguments({"scenario": "demo", "output_dir": str(tmp_path),
                                "namespace": "run2", "params_file": str(params)})
    assert {(n.namespace, n.remappings, n.parameter_files) for n in plan} == {
        ("run2", (("/clock", "/run2/clock"),), (str(params),))}
    assert pe_launch.namespace_arguments("/run2/") == [
        "-r", "__ns:=/run2", "-r", "/clock:=/run2/clock"]
    assert pe_launch.namespace_arguments("") == []
    assert pe_launch.namespace_kwargs("run2") == {
        "namespace": "/run2", "cli_args": ["--ros-args", "-r", "__ns:=/run2",
                                           "-r", "/clock:=/run2/clock"]}
    with pytest.raises(ValueError, match="namespace"):
        pe_launch.LaunchOptions(output_dir=tmp_path, namespace="run 2")
