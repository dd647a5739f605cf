# One tracked obstacle: a vertical cylinder with a constant-velocity motion model.
# The simulator publishes the scenario's obstacles this way; on a real fleet a sonar
# tracker would. All positions and velocities are in header.frame_id (world_ned).

std_msgs/Header header           # stamp of the estimate; frame_id "world_ned"
string id                        # unique, stable track id (e.g. "rock", "ship1")
geometry_msgs/Point position_ned      # [m] a point on the cylinder axis at time header.stamp
geometry_msgs/Vector3 velocity_ned    # [m/s] constant-velocity model; zeros for a static obstacle
float64 radius_m                 # [m] physical radius of the cylinder
float64 avoidance_radius_m       # [m] r_o of the paper, eq. (40): radius to keep clear of (>= radius_m)
