# A vehicle's state report as the topside received it over the acoustic link (decoded from its
# fixed-point frame: fleet_comms.frames). What the vehicle's own navigation knew, not the truth.
std_msgs/Header header                  # frame_id "world_ned"; stamp = when the vehicle measured it
string vehicle
builtin_interfaces/Time delivered       # when the frame reached the topside modem
geometry_msgs/Pose pose                 # body origin and attitude in world_ned
geometry_msgs/Twist twist               # ground-referenced velocity and rates, body frame (FRD)
uint16 plan_id                          # the plan the vehicle was playing (0: none)
