"""ROS 2 launch file of a pe_ros run (needs a ROS 2 distribution: ``launch`` has no wheel).

    ros2 launch pe_ros pe_ros.launch.py scenario:=demo rerun:=false record:=true

Arguments (``ros2 launch pe_ros pe_ros.launch.py --show-args``): ``scenario``, ``use_sim_time``,
``rerun``, ``markers``, ``record``, ``namespace``, ``params_file``, ``output_dir``. The nodes and
their parameters are those of ``pe-ros launch`` (pe_ros.launch_description.plan_from_arguments
computes them with the same functions);
fleet_sim waits for every listener by name, so none misses step 0. The launch ends when
run_monitor exits, i.e. when the run has finished and summary.json is written.
"""

# ruff takes the ROS `launch` package for this folder (launch/), hence the noqa
from launch import LaunchDescription  # noqa: I001
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from pe_ros.launch_description import LAUNCH_ARGUMENTS, plan_from_arguments


def _start_nodes(context):
    texts = {a.name: LaunchConfiguration(a.name).perform(context) for a in LAUNCH_ARGUMENTS}
    actions = []
    for planned in plan_from_arguments(texts):
        node = Node(package="pe_ros", executable=planned.name, name=planned.name,
                    namespace=planned.namespace, remappings=list(planned.remappings),
                    parameters=[*planned.parameter_files, planned.parameters],
                    output="screen")
        actions.append(node)
        if planned.name == "run_monitor":
            actions.append(RegisterEventHandler(OnProcessExit(
                target_action=node,
                on_exit=[EmitEvent(event=Shutdown(reason="run_monitor exited: run ended"))])))
    return actions


def generate_launch_description():
    """The arguments of pe_ros.launch_description.LAUNCH_ARGUMENTS, then the planned nodes."""
    return LaunchDescription(
        [DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
         for a in LAUNCH_ARGUMENTS]
        + [OpaqueFunction(function=_start_nodes)])
