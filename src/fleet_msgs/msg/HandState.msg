# The hand point of one vehicle (paper eq. (16)) and what its controller commands.
std_msgs/Header header                  # frame_id "world_ned"; stamp = state stamp
geometry_msgs/Point position_ned        # x1 = eta + R L [m]
geometry_msgs/Vector3 velocity_ned      # ground-referenced hand velocity dx1/dt [m/s]
geometry_msgs/Vector3 velocity_water_ned  # x2 = R (nu_r + omega x L), relative to water [m/s]
geometry_msgs/Vector3 accel_cmd_ned     # mu being tracked [m/s^2]
float64 thrust_n                        # commanded thrust after clipping [N]
float64 pitch_moment_nm                 # commanded pitch moment after clipping [N m]
float64 yaw_moment_nm                   # commanded yaw moment after clipping [N m]
bool[3] saturated                       # thrust, pitch, yaw clipped this update
bool failsafe                           # true while the failsafe output is commanded
