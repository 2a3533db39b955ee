"""Topic and service names of pe_ros. No ROS imports: bag tools use them too.

The constants are the names as they appear in the default namespace ``/`` (in bags, in the
README, in ``ros2 topic list``). Nodes create their endpoints under :func:`relative` names
(``pe/fleet/state``, ``p1/cmd_vel``), so ``--ros-args -r __ns:=/run2`` moves a whole run to
``/run2/pe/fleet/state``, ``/run2/p1/cmd_vel`` and two runs share a ROS domain without seeing
each other; ``/clock`` stays absolute as ROS time expects (remap it per run:
``-r /clock:=/run2/clock``; ``pe-ros launch --namespace`` does). :func:`in_namespace` and
:func:`strip_namespace` convert between a run's namespace and these names.
"""

FLEET_STATE = "/pe/fleet/state"
FLEET_COMMAND = "/pe/fleet/command"
CAPTURES = "/pe/captures"
RUN_STATUS = "/pe/run/status"
ASSIGNMENTS = "/pe/assignments"
ENCOUNTERS = "/pe/encounters"
FLOW_GRID = "/pe/flow/grid"
ZVD_CELLS = "/pe/zvd/cells"
REACHABILITY_PLAN = "/pe/reachability/plan"
FLOW_QUERY = "/pe/flow/query"
CLOCK = "/clock"
#: tf2's transforms (tf2_msgs/TFMessage); relative in the nodes like the others, so a
#: namespaced run has its own ``/<ns>/tf`` (navigation2's multi-robot convention)
TF = "/tf"


def cmd_vel_topic(vehicle_id: str) -> str:
    """``/<id>/cmd_vel``: the vehicle's velocity command (geometry_msgs/Twist, relative to the flow
    [m/s]) that fleet_sim takes."""
    return f"/{vehicle_id}/cmd_vel"


def odom_topic(vehicle_id: str) -> str:
    """``/<id>/odom``: the vehicle's odometry (nav_msgs/Odometry) that fleet_sim publishes."""
    return f"/{vehicle_id}/odom"


def flow_topic(vehicle_id: str) -> str:
    """``/<id>/flow``: the flow felt by the vehicle (geometry_msgs/TwistStamped [m/s]) that
    flow_field_server publishes."""
    return f"/{vehicle_id}/flow"


def relative(name: str) -> str:
    """The name a node uses for ``name``: without the leading ``/`` (resolved in the node's
    namespace), except ``/clock``, which ROS time subscribes to by its absolute name."""
    return name if name == CLOCK else name.lstrip("/")


def in_namespace(name: str, namespace: str) -> str:
    """``name`` (a constant of this module) as resolved by a node in ``namespace``."""
    rel = relative(name)
    if rel.startswith("/"):
        return rel
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{rel}"


def strip_namespace(resolved: str, namespace: str) -> str | None:
    """The default-namespace name of ``resolved`` (a topic of a run in ``namespace``), or None
    when the topic is not in that namespace."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    if not ns:
        return resolved
    return resolved[len(ns):] if resolved.startswith(ns + "/") else None
