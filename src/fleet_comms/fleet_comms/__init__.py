"""The acoustic link between the vehicles and the topside supervisor. ROS-free.

``fleet_comms.channel``: the TDMA schedule and the channel model (frame time, propagation delay,
range-dependent seeded loss, deliveries at integer-nanosecond instants);
``fleet_comms.frames``: the fixed-point frames it carries (vehicle state reports up, plans of mu down).
"""
