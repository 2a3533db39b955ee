"""Start a whole pe_ros system for one scenario and wait for the run to end.

By default each node runs as its own process (``python -m pe_ros.nodes.<node> --ros-args
...``), exactly what ``ros2 run pe_ros <node>`` would start; ``in_process=True`` puts them
all in this process on one executor. The launcher itself hosts the ``run_monitor`` node
(summary.json) and a progress bar on simulation time, and stops every node when the run
ends, on Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .core.sim.scenario import Scenario
from .nodes.registry import DRAINING_NODES, LAUNCH_ORDER, module_of, node_class, ros_arguments
from .scenario_file import ScenarioError, load, resolve


@dataclass(frozen=True)
class LaunchOptions:
    """How :func:`launch` runs a scenario; the command line's options (``pe-ros launch``).

    * ``output_dir``: where summary.json, ``<scenario>.rrd`` and ``logs/<node>.log`` go.
    * ``in_process``: every node on one executor in this process, not one process each.
    * ``markers``: start rviz_markers (``/pe/markers`` for RViz / Foxglove);
    * ``rerun``: start rerun_bridge; ``spawn_viewer`` / ``serve_viewer``: open the native
      viewer / serve a web viewer on ``bind_address``:``web_port`` (gRPC on ``grpc_port``).
    * ``real_time_factor``: sim s per wall s, 0 = as fast as possible, None = the scenario's.
    * ``wall_timeout``: wall-clock limit of the run [s]; ``progress``: bar on stderr;
      ``log_level``: ROS log level of the nodes.
    * ``record``: bag folder, None = do not record; ``extra``: node -> parameter overrides.
    * ``namespace``: every node (and the hosted monitor) under ``/namespace``, ``/clock``
      remapped to ``/namespace/clock`` (:func:`namespace_arguments`); "" = the default ``/``.
    * ``use_sim_time``: every node but fleet_sim takes its time from ``/clock``.
    * ``params_file``: a ROS parameter file (``--params-file``) for every node; the run's own
      parameters (scenario, listeners, paths) still win.
    """

    output_dir: Path
    in_process: bool = False
    rerun: bool = True
    markers: bool = True
    spawn_viewer: bool = False
    serve_viewer: bool = False
    bind_address: str = "127.0.0.1"
    web_port: int = 9090
    grpc_port: int = 9876
    real_time_factor: float | None = None
    wall_timeout: float = 600.0
    progress: bool = True
    log_level: str = "info"
    record: Path | None = None         # bag folder; None = do not record
    extra: dict[str, dict[str, Any]] = field(default_factory=dict)
    namespace: str = ""
    use_sim_time: bool = False
    params_file: Path | None = None

    def __post_init__(self) -> None:
        ns = self.namespace.strip("/")
        if ns and not all(part.replace("_", "a").isalnum() and not part[0].isdigit()
                          for part in ns.split("/")):
            raise ValueError(f"namespace {self.namespace!r}: expected names of letters, digits "
                             "and _ separated by /, not starting with a digit")


@dataclass(frozen=True)
class LaunchResult:
    """How a launch ended: ``returncode`` 0 when the run finished and its summary was written, else
    1 (also for a run that ended ``stalled``: a commander went silent); ``summary_path`` and
    ``rrd_path`` (None when not written); ``message``: one line for the user."""

    returncode: int
    summary_path: Path | None
    rrd_path: Path | None
    message: str


def namespace_arguments(namespace: str) -> list[str]:
    """ROS arguments (after ``--ros-args``) that put a node under ``/namespace``: ``__ns`` and
    ``/clock`` (ROS time's absolute topic) remapped into it; none for the default namespace."""
    ns = namespace.strip("/")
    return ["-r", f"__ns:=/{ns}", "-r", f"/clock:=/{ns}/clock"] if ns else []


def sim_time_parameter(node: str, use_sim_time: bool) -> bool:
    """``use_sim_time`` of ``node`` in a run: fleet_sim makes /clock and keeps the wall clock
    (its pacing timers would wait for its own clock), every other node follows the run's."""
    return False if node == "fleet_sim" else use_sim_time


def launched_nodes(scenario: Scenario, opts: LaunchOptions) -> list[str]:
    """The nodes a launch starts, in start order (it hosts ``run_monitor`` itself)."""
    optional = {"recorder": opts.record is not None, "rerun_bridge": opts.rerun,
                "rviz_markers": opts.markers,
                "gtddp_controller": scenario.controller.kind == "gtddp"}
    return [n for n in LAUNCH_ORDER if optional.get(n, True)]


def node_parameters(scenario_file: Path, scenario: Scenario, opts: LaunchOptions
                    ) -> dict[str, dict[str, Any]]:
    """ROS parameters of each node a launch may start (node -> name -> value), ``opts.extra``
    merged in: the scenario file, the bridge's .rrd and viewer settings, the recorder's bag folder,
    and the listeners (by node name) that fleet_sim waits for before step 0."""
    common = {"scenario": str(scenario_file)}
    rrd = opts.output_dir / f"{scenario.name}.rrd"
    nodes = launched_nodes(scenario, opts)
    # every node started listens to the fleet state; the bridge and recorder also keep the
    # assignments; the monitor hosted here listens to both
    state_listeners = ["run_monitor", *(n for n in nodes if n != "fleet_sim")]
    assignment_listeners = ["run_monitor", *(n for n in nodes
                                             if n in ("rerun_bridge", "recorder"))]
    params: dict[str, dict[str, Any]] = {
        "flow_field_server": dict(common),
        "planner": dict(common),
        "gtddp_controller": dict(common),
        "recorder": {"output": str(opts.record)},
        # fleet_sim starts when every node that listens has subscribed, named, so that an
        # outside listener cannot stand in for one that is late (e.g. the bridge, which
        # subscribes to the fleet state once it has the flow grid)
        "fleet_sim": dict(common, wait_for_nodes=state_listeners,
                          wait_for_subscribers=len(state_listeners),
                          wait_for_assignment_nodes=assignment_listeners,
                          wait_for_assignment_subscribers=len(assignment_listeners)),
        "rerun_bridge": {"rrd_path": str(rrd), "spawn": opts.spawn_viewer,
                         "serve": opts.serve_viewer, "bind_address": opts.bind_address,
                         "web_port": opts.web_port, "grpc_port": opts.grpc_port,
                         # one recording per run (the output folder is per run): two runs
                         # opened in one viewer stay apart instead of merging
                         "recording_id": f"{scenario.name}-{opts.output_dir.name}"},
    }
    if opts.real_time_factor is not None:
        params["fleet_sim"]["real_time_factor"] = float(opts.real_time_factor)
    for node in nodes:
        params.setdefault(node, {})["use_sim_time"] = sim_time_parameter(node, opts.use_sim_time)
    for node, extra in opts.extra.items():
        params.setdefault(node, {}).update(extra)
    return params


def refuse_diffusion(scenario: Scenario, opts: LaunchOptions) -> None:
    """Before any node starts: :class:`ScenarioError` on ``flow.diffusion`` if the planner's
    mode (``opts.extra["planner"]["mode"]`` or the scenario's) cannot use the scenario's
    stochastic flow (:func:`~pe_ros.core.stochastic.stochastic_planner.diffusion_refusal`)."""
    from .core.stochastic.stochastic_planner import diffusion_refusal

    mode = str(opts.extra.get("planner", {}).get("mode") or "") or None
    refusal = diffusion_refusal(scenario, mode)
    if refusal:
        raise ScenarioError(scenario.source, "flow.diffusion", refusal)


def launch(scenario_name: str, opts: LaunchOptions) -> LaunchResult:
    """Run ``scenario_name`` (bundled name or YAML path) with every node of :func:`launched_nodes`
    until the run ends, a node exits, ``opts.wall_timeout`` passes or Ctrl-C / SIGTERM comes; then
    stop the nodes (fleet_sim first, recorder and bridge last). Raises :class:`ScenarioError` for a
    bad scenario."""
    scenario_file = resolve(scenario_name).resolve()
    scenario = load(str(scenario_file))
    refuse_diffusion(scenario, opts)
    opts.output_dir.mkdir(parents=True, exist_ok=True)
    params = node_parameters(scenario_file, scenario, opts)
    nodes = launched_nodes(scenario, opts)
    from .nodes.common import stop_on_signals

    # Ctrl-C / SIGTERM end the monitor loop; the nodes are then stopped in order
    with stop_on_signals() as stop:
        if opts.in_process:
            return _launch_in_process(scenario, nodes, params, opts, stop)
        return _launch_processes(scenario, nodes, params, opts, stop)


def _progress(scenario: Scenario, enabled: bool):  # type: ignore[no-untyped-def]
    from tqdm import tqdm

    return tqdm(total=round(scenario.simulation.t_max, 3), unit="sim s", disable=not enabled,
                mininterval=0.25,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}]",
                desc=scenario.name, file=sys.stderr)


def _monitor_and_wait(scenario: Scenario, opts: LaunchOptions, executor, monitor,
                      alive, stop) -> str:  # type: ignore[no-untyped-def]
    """Spin the monitor until the run ends or ``stop`` (a signal) is set; returns why."""
    bar = _progress(scenario, opts.progress)
    deadline = time.monotonic() + opts.wall_timeout
    reason = "finished"
    try:
        while not monitor.finished:
            if stop:
                reason = "interrupted"
                break
            executor.spin_once(timeout_sec=0.05)
            now_t = min(round(monitor.last_time, 3), bar.total)
            if now_t > bar.n:
                bar.update(now_t - bar.n)
            if time.monotonic() > deadline:
                reason = f"wall-clock timeout after {opts.wall_timeout:.0f} s"
                break
            dead = alive()
            if dead:
                reason = f"node {dead} exited early"
                break
    except KeyboardInterrupt:
        reason = "interrupted"
    finally:
        bar.close()
    return reason


def _make_monitor(scenario: Scenario, opts: LaunchOptions):  # type: ignore[no-untyped-def]
    import rclpy.logging
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.parameter import Parameter

    from .nodes.common import quiet_failed_node, ros_start_error
    from .nodes.run_monitor import RunMonitor

    try:
        with quiet_failed_node():
            node = RunMonitor(parameter_overrides=[
                Parameter("output_dir", value=str(opts.output_dir)),
                Parameter("scenario", value=scenario.name),
                Parameter("use_sim_time", value=opts.use_sim_time),
            ], **namespace_kwargs(opts.namespace))
    except _rclpy.RCLError as exc:   # SROS2 without security libraries: one line, exit 2
        rclpy.try_shutdown()
        raise ros_start_error(exc) from None
    level = getattr(rclpy.logging.LoggingSeverity, opts.log_level.upper(),
                    rclpy.logging.LoggingSeverity.WARN)
    node.get_logger().set_level(level)
    return node


def namespace_kwargs(namespace: str) -> dict[str, Any]:
    """Node constructor arguments for a node in this process under ``/namespace`` (as
    :func:`namespace_arguments` on a command line)."""
    ns = namespace.strip("/")
    return {"namespace": f"/{ns}", "cli_args": ["--ros-args", *namespace_arguments(ns)]} \
        if ns else {}


def _params_file_arguments(opts: LaunchOptions) -> list[str]:
    return [] if opts.params_file is None else ["--params-file", str(opts.params_file)]


def _launch_processes(scenario: Scenario, nodes: list[str], params: dict[str, dict[str, Any]],
                      opts: LaunchOptions, stop) -> LaunchResult:  # type: ignore[no-untyped-def]
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from .nodes.common import init_ros

    log_dir = opts.output_dir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    procs: dict[str, subprocess.Popen] = {}
    init_ros([])
    executor = SingleThreadedExecutor()
    monitor = _make_monitor(scenario, opts)
    executor.add_node(monitor)
    try:
        for name in nodes:
            cmd = [sys.executable, "-m", module_of(name),
                   *ros_arguments(params.get(name, {}), log_level=opts.log_level),
                   *namespace_arguments(opts.namespace), *_params_file_arguments(opts)]
            log = (log_dir / f"{name}.log").open("w")
            procs[name] = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                           env=dict(os.environ), start_new_session=True)

        def alive() -> str | None:
            for n, p in procs.items():
                if p.poll() is not None:
                    return n
            return None

        reason = _monitor_and_wait(scenario, opts, executor, monitor, alive, stop)
    finally:
        # the simulation first (no new state; it waits until its listeners have
        # acknowledged what it sent), then the other publishers, the listeners that keep
        # everything (they drain their queues) last
        first = {n: p for n, p in procs.items() if n == "fleet_sim"}
        last = {n: p for n, p in procs.items() if n in DRAINING_NODES}
        _stop_processes(first)
        _stop_processes({n: p for n, p in procs.items() if n not in first and n not in last})
        _stop_processes(last)
        monitor.destroy_node()
        executor.shutdown()            # before the context goes (see common.run_node)
        rclpy.try_shutdown()
    return _result(scenario, opts, monitor, reason)


def _stop_processes(procs: dict[str, subprocess.Popen]) -> None:
    """SIGINT each, then wait (10 s in all) and kill what is still running."""
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    end = time.monotonic() + 10.0
    for p in procs.values():
        try:
            p.wait(timeout=max(0.1, end - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _launch_in_process(scenario: Scenario, nodes: list[str], params: dict[str, dict[str, Any]],
                       opts: LaunchOptions, stop) -> LaunchResult:  # type: ignore[no-untyped-def]
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from .nodes.common import drain, init_ros

    init_ros([])
    executor = SingleThreadedExecutor()
    monitor = _make_monitor(scenario, opts)
    executor.add_node(monitor)
    created = []
    try:
        for name in nodes:
            kwargs = namespace_kwargs(opts.namespace)
            if opts.params_file is not None:
                kwargs["cli_args"] = [*kwargs.get("cli_args", ["--ros-args"]),
                                      *_params_file_arguments(opts)]
            node = node_class(name)(parameter_overrides=[
                Parameter(k, value=v) for k, v in params.get(name, {}).items()], **kwargs)
            executor.add_node(node)
            created.append(node)
        reason = _monitor_and_wait(scenario, opts, executor, monitor, lambda: None, stop)
        if any(getattr(n, "drain_on_stop", False) for n in created):
            drain(executor, monitor, *created)   # what the recorder / bridge still get
    finally:
        for node in created:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        monitor.destroy_node()
        executor.shutdown()            # before the context goes (see common.run_node)
        rclpy.try_shutdown()
    return _result(scenario, opts, monitor, reason)


def _result(scenario: Scenario, opts: LaunchOptions, monitor, reason: str) -> LaunchResult:  # type: ignore[no-untyped-def]
    rrd = opts.output_dir / f"{scenario.name}.rrd"
    summary = monitor.summary_path
    if reason == "finished" and (monitor.status or "").startswith("stalled"):
        # the run ended because a commander went silent (fleet_sim's stall_timeout)
        reason = f"run {monitor.status}; summary: {summary}"
        return LaunchResult(1, summary, rrd if opts.rerun and rrd.exists() else None, reason)
    ok = reason == "finished" and summary is not None
    msg = (f"run finished; summary: {summary}" if ok else f"run stopped: {reason}")
    return LaunchResult(0 if ok else 1, summary, rrd if opts.rerun and rrd.exists() else None,
                        msg)
