# Velocity commands for many vehicles at once: the fleet-wide form of /<id>/cmd_vel (u
# relative to the flow [m/s], as geometry_msgs/Twist.linear there). The planner publishes one
# per fleet state; fleet_sim takes it from the vehicles' assigned commanders only.
# header.stamp = stamp of the fleet state answered.
std_msgs/Header header
uint64 step                         # step of the fleet state answered
uint8 dimension                     # 2 or 3: components per vehicle in velocities
string[] ids                        # the commanded vehicles
float64[] velocities                # row-major (len(ids), dimension): ids[k]'s u at [k*dim, (k+1)*dim)
