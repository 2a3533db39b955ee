"""Topic and service names of pe_ros (absolute). No ROS imports: bag tools use them too."""

FLEET_STATE = "/pe/fleet/state"
CAPTURES = "/pe/captures"
RUN_STATUS = "/pe/run/status"
ASSIGNMENTS = "/pe/assignments"
ENCOUNTERS = "/pe/encounters"
FLOW_GRID = "/pe/flow/grid"
ZVD_CELLS = "/pe/zvd/cells"
REACHABILITY_PLAN = "/pe/reachability/plan"
FLOW_QUERY = "/pe/flow/query"
CLOCK = "/clock"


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
