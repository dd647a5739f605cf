# One vehicle's plan of hand accelerations mu: one per control step from header.stamp.
std_msgs/Header header                  # frame_id "world_ned"; stamp = plan start
string vehicle
uint16 plan_id
builtin_interfaces/Time request_stamp   # the PlanRequest this answers
builtin_interfaces/Duration step        # the control step (mu k is played in [start + k step, start + (k+1) step))
geometry_msgs/Vector3[] mu_ned          # [m/s^2], already as the frame carries them (fleet_comms.frames.quantize_mu)
